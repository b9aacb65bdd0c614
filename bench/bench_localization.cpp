// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_localization: per-scan scan-to-map positioning time and error, ndtkit's D2D and
// P2D against PCL's NormalDistributionsTransform, on the same map data and the same scans, in
// one process. The map comes from the posed scans of one sequence (drive 1); the scans of
// another (drive 2, or the same sequence's other scans) are registered from their true pose
// perturbed by 0.3 m and 1 deg, after deskewing with the true motion (the same input for all).
//   ndtkit_bench_localization --map-sequence DIR --sequence DIR [--map-frames 0:]
//       [--frames 0::10] [--threads N] [--json]
// Times include source preparation for ndtkit (voxel filter / source NDT) and only align() for
// PCL, which is given ndtkit's 0.1 m voxel-filtered points. Row ndtkit_start_d2d_2m is the
// Localizer's first scan after a start from the same pose (two starts, docs/registration.md):
// the whole step on the raw scan, with its own deskew and dynamic-class filter. Row
// ndtkit_d2d_4m_2m is one registration coarse to fine (align_d2d_coarse_to_fine): 4 m source
// cells, then 2 m combined softly, as the Localizer's fine fits combine them.
//
// --track [--init-perturb "x y z roll pitch yaw"]: the positioning experiment's setting instead
// (KITTI: no worse than PCL against the ground truth). The scans are tracked in order
// from the first true pose perturbed (default 1 m, 5 deg), each predicted by constant velocity
// from the last two estimates (the first motion from the truth, as `ndtkit localize --init gt`
// does): ndtkit's Localizer (D2D 1/2/4 m source cells and P2D, the `ndtkit localize` path) and
// PCL's NDT in the same loop. Rows add ate_pos_m / ate_rot_deg against the sequence's poses,
// the per-scan errors (err_m, err_deg, err_xyz_m in the true lidar frame), first_ms (the start)
// and p95_tracking_ms (the scans after it).
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/ndt.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"

using namespace ndtkit;
using namespace ndtkit::registration;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Series {
  std::string method;
  std::vector<double> ms{}, err_m{}, err_deg{};
  std::vector<std::array<double, 3>> err_xyz{};  ///< in the true lidar frame, m
  /// `tracking`: also first_ms (the start's correction) and p95_tracking_ms (the scans after it),
  /// as `ndtkit localize` reports them.
  nlohmann::json summary(bool tracking) const {
    const auto q = [](const std::vector<double>& v, double p) { return eval::percentile(v, p); };
    const auto rms = [](const std::vector<double>& v) {
      double s = 0.0;
      for (const double x : v) s += x * x;
      return v.empty() ? 0.0 : std::sqrt(s / double(v.size()));
    };
    nlohmann::json j = {{"method", method},
                        {"scans", ms.size()},
                        {"median_ms", q(ms, 0.5)},
                        {"p95_ms", q(ms, 0.95)},
                        {"max_err_m", q(err_m, 1.0)},
                        {"median_err_m", q(err_m, 0.5)},
                        {"max_err_deg", q(err_deg, 1.0)},
                        {"ate_pos_m", rms(err_m)},
                        {"ate_rot_deg", rms(err_deg)}};
    if (tracking && ms.size() > 1) {
      j["first_ms"] = ms.front();
      j["p95_tracking_ms"] = q(std::vector<double>(ms.begin() + 1, ms.end()), 0.95);
    }
    return j;
  }
  void add(double t, const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
    ms.push_back(t);
    const Eigen::Isometry3d e = gt.inverse() * est;
    err_m.push_back(e.translation().norm());
    err_xyz.push_back({e.translation().x(), e.translation().y(), e.translation().z()});
    err_deg.push_back(lie::deg(lie::rotation_angle(e.linear())));
  }
};

/// The single-registration mode's start: each scan's true pose perturbed by this (m, deg).
constexpr const char* kSinglePerturb = "0.25 -0.15 0.05 0 0 1";

Eigen::Isometry3d parse_pose(const std::string& text) {
  std::istringstream in(text);
  double v[6];
  for (double& x : v)
    if (!(in >> x))
      throw std::invalid_argument("--init-perturb: expected \"x y z roll pitch yaw\" (m, deg)");
  return lie::pose_from_xyzrpy(v[0], v[1], v[2], lie::rad(v[3]), lie::rad(v[4]), lie::rad(v[5]));
}

/// --track: ndtkit's Localizer and PCL's NDT tracking the same scans from the same start.
std::vector<Series> track(const NdtTarget& target,
                          pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ>& ndt,
                          const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                          const Eigen::Isometry3d& perturb, const RegistrationSettings& rs) {
  const Eigen::Isometry3d T0 = seq.T_lidar0_lidar(frames.front()) * perturb;
  const Eigen::Isometry3d motion0 =
      seq.T_lidar0_lidar(frames[0]).inverse() * seq.T_lidar0_lidar(frames[1]);
  const auto stamp = [&](std::size_t f) { return seq.stamp(f); };
  std::vector<Series> out;
  for (const double cell : {1.0, 2.0, 4.0, 0.0}) {  // 0: P2D
    localization::LocalizerConfig lc;
    lc.method = cell > 0.0 ? registration::Method::d2d : registration::Method::p2d;
    SourceConfig sc;
    if (cell > 0.0) sc.cell_size_m = cell;
    localization::Localizer loc(target, lc, rs, sc, map::NdtMapConfig{});
    loc.reset(T0, stamp(frames[0]), motion0, stamp(frames[1]) - stamp(frames[0]));
    Series s{cell > 0.0 ? "ndtkit_d2d_" + std::to_string(int(cell)) + "m" : "ndtkit_p2d"};
    for (const auto f : frames) {
      const auto est = loc.step(seq.scan(f), stamp(f));
      s.add(est.time_ms, est.T_map_lidar, seq.T_lidar0_lidar(f));
    }
    out.push_back(s);
  }
  Series p{"pcl_ndt_1m"};
  Eigen::Isometry3d T = T0, motion = motion0, prev = T0 * motion0.inverse();
  for (const auto f : frames) {
    const Eigen::Isometry3d guess = f == frames.front() ? T0 : prev * motion;
    const auto pts = prepare_p2d_source(map::without_transient(seq.scan(f)), SourceConfig{});
    auto src = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& q : pts)
      src->push_back(pcl::PointXYZ(float(q.x()), float(q.y()), float(q.z())));
    ndt.setInputSource(src);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    const auto t0 = Clock::now();
    ndt.align(aligned, guess.matrix().cast<float>());
    T = Eigen::Isometry3d(ndt.getFinalTransformation().cast<double>());
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
    p.add(ms_since(t0), T, seq.T_lidar0_lidar(f));
    if (f != frames.front()) motion = prev.inverse() * T;
    prev = T;
  }
  out.push_back(p);
  return out;
}

/// Single mode: every scan registered on its own from its true pose perturbed by kSinglePerturb,
/// by ndtkit's paths and PCL's NDT.
std::vector<Series> single(const NdtTarget& target,
                           pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ>& ndt,
                           const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                           const RegistrationSettings& s) {
  Series d2d{"ndtkit_d2d_2m"}, p2d{"ndtkit_p2d"}, start{"ndtkit_start_d2d_2m"},
      c2f{"ndtkit_d2d_4m_2m"}, pcl{"pcl_ndt_1m"};
  RegistrationSettings soft = s;  // the fine stage combines terms as the Localizer's fine fits
  soft.d2d_match = D2dMatch::soft;
  const SourceConfig sc;
  const Eigen::Isometry3d single_perturb = parse_pose(kSinglePerturb);
  for (const auto f : frames) {
    PointCloud scan = map::without_transient(seq.scan(f));
    const Eigen::Isometry3d gt = seq.T_lidar0_lidar(f);
    if (scan.has_time() && f + 1 < seq.size()) {
      deskew(scan, gt.inverse() * seq.T_lidar0_lidar(f + 1), 0.1);
    }
    const Eigen::Isometry3d init = gt * single_perturb;
    auto t0 = Clock::now();
    const auto cells = prepare_d2d_source(scan, sc, map::NdtMapConfig{}, s.num_threads);
    const auto rd = align_d2d(target, cells, init, s);
    d2d.add(ms_since(t0), rd.T_target_source, gt);
    t0 = Clock::now();  // 4 m source cells summed, then 2 m soft, from the same start
    const auto rc =
        align_d2d_coarse_to_fine(target, scan, sc, map::NdtMapConfig{}, init, soft, 4.0);
    c2f.add(ms_since(t0), rc.T_target_source, gt);
    {  // the Localizer's first scan from the same start (align_first), on the raw scan
      localization::Localizer loc(target, {}, s, sc, map::NdtMapConfig{});
      const std::size_t g = f + 1 < seq.size() ? f + 1 : f;
      loc.reset(init, 0.0, gt.inverse() * seq.T_lidar0_lidar(g), 0.1);
      const auto est = loc.step(seq.scan(f), 0.0);
      start.add(est.time_ms, est.T_map_lidar, gt);
    }
    t0 = Clock::now();
    const auto pts = prepare_p2d_source(scan, sc);
    const auto rp = align_p2d(target, pts, init, s);
    p2d.add(ms_since(t0), rp.T_target_source, gt);
    auto src = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : pts)
      src->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
    ndt.setInputSource(src);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    t0 = Clock::now();
    ndt.align(aligned, init.matrix().cast<float>());
    pcl.add(ms_since(t0), Eigen::Isometry3d(ndt.getFinalTransformation().cast<double>()), gt);
  }
  return {d2d, p2d, start, c2f, pcl};
}

}  // namespace

int main(int argc, char** argv) {
  ndtkit::retain_freed_memory();  // as the ndtkit program does
  std::string map_seq_dir, seq_dir, map_frames = "0:", frames = "0::10",
                                    init_perturb = "1 0 0 0 0 5";
  std::string poses_file;
  int threads = 2;
  double sample_voxel_m = map::NdtMapConfig{}.sample_voxel_m;
  bool json = false, tracking = false, same_map_points = false;
  CLI::App app("ndtkit_bench_localization: scan-to-map registration against PCL's NDT");
  app.add_option("--map-sequence", map_seq_dir, "sequence whose scans build the map")->required();
  app.add_option("--sequence", seq_dir, "sequence whose scans are localised")->required();
  app.add_option("--map-frames", map_frames, "map scans, A:B[:STEP]");
  app.add_option("--frames", frames, "localised scans, A:B[:STEP]");
  app.add_option("--threads", threads, "threads")->check(CLI::PositiveNumber);
  app.add_flag("--track", tracking, "localise scan after scan as ndtkit localize does");
  app.add_option("--init-perturb", init_perturb,
                 "--track: first-scan perturbation \"x y z roll pitch yaw\" (m, deg)");
  app.add_flag("--same-map-points", same_map_points, "ndtkit's map from the points PCL gets");
  app.add_option("--sample-voxel", sample_voxel_m, "map sampling voxel, m")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--poses", poses_file,
                 "TUM lidar poses of every scan (--map-sequence and --sequence the same directory; "
                 "e.g. an experiment's "
                 "reference/lidar_odometry.tum), used for the map and the errors instead of their "
                 "poses.txt");
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    std::shared_ptr<const io::ScanSource> mseq_in = io::open_scan_source(map_seq_dir),
                                          seq_in = io::open_scan_source(seq_dir);
    if (!poses_file.empty()) {
      // One trajectory holds one sequence's poses: with two directories it would misplace one.
      std::error_code ec;
      if (!std::filesystem::equivalent(map_seq_dir, seq_dir, ec))
        throw std::runtime_error("--poses " + poses_file +
                                 ": needs --map-sequence and --sequence "
                                 "to be the same directory (got " +
                                 map_seq_dir + " and " + seq_dir + ")");
      const io::Trajectory ref = io::read_tum(poses_file);
      mseq_in = std::make_shared<io::WithPoses>(mseq_in, ref.poses, poses_file);
      seq_in = std::make_shared<io::WithPoses>(seq_in, ref.poses, poses_file);
    }
    const io::ScanSource &mseq = *mseq_in, &seq = *seq_in;
    const auto mframes = io::parse_frame_range(map_frames, mseq.size());
    // The same map data for both: ndtkit's 1 m NDT map, and its points (0.1 m voxels) for PCL.
    map::NdtMapConfig mc;
    mc.sample_voxel_m = sample_voxel_m;  // --sample-voxel: one map sample per voxel (0 = off)
    mc.validate();
    const map::NdtMap m = map::build_ndt_map(mseq, mframes, mc, {.min_range_m = 0.5}, threads);
    const NdtTarget target = make_target(m);
    auto pcl_map = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    {
      PointCloud all;
      for (const auto f : mframes) {
        const PointCloud c = voxel_downsample(map::load_map_scan(mseq, f, {}), 0.1);
        for (std::size_t i = 0; i < c.size(); ++i) all.push_back_from(c, i);
      }
      for (const auto& p : voxel_downsample(all, 0.1).xyz)
        pcl_map->push_back({p.x(), p.y(), p.z()});
    }
    // --same-map-points: ndtkit's target from the points PCL gets (0.1 m voxels of all map scans
    // together) instead of every point of the map scans. On maps whose poses disagree with the
    // scans (KITTI's poses.txt) the two weight the scans' offset copies of a surface differently.
    std::optional<NdtTarget> dense;
    if (same_map_points) {
      map::NdtMap dm(map::NdtMapConfig{}, "map");
      for (const auto& p : *pcl_map) dm.insert_point(Eigen::Vector3d(p.x, p.y, p.z), 0.0);
      dense.emplace(make_target(dm));
    }
    const NdtTarget& target_used = dense ? *dense : target;
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(1.0);
    ndt.setStepSize(0.1);
    ndt.setTransformationEpsilon(1e-4);  // PCL 1.13 compares it with the squared step: 1 cm
    ndt.setMaximumIterations(35);
    ndt.setInputTarget(pcl_map);
    RegistrationSettings s;
    s.num_threads = threads;
    // The targets' neighbour indexes are built when a map is loaded (as `ndtkit localize` does),
    // like PCL's voxel grid in setInputTarget(): outside the timed calls for both.
    target_used.neighbours(s.d2d_neighbourhood);
    target_used.neighbours(s.neighbourhood);
    std::vector<Series> series;
    const auto fr = io::parse_frame_range(frames, seq.size());
    if (tracking) {
      if (fr.size() < 2) throw std::invalid_argument("--track needs at least two frames");
      series = track(target_used, ndt, seq, fr, parse_pose(init_perturb), s);
    } else {
      series = single(target_used, ndt, seq, fr, s);
    }
    const Series& pcl = series.back();  // PCL's row is the last in both modes
    nlohmann::json rows = nlohmann::json::array();
    const double pcl_median = pcl.summary(tracking)["median_ms"].get<double>();
    FILE* table = json ? stderr : stdout;
    std::fprintf(
        table,
        "map %zu cells (PCL: %zu points); %zu scans; %d threads for ndtkit, PCL single; %s\n",
        target_used.size(), pcl_map->size(), pcl.ms.size(), threads,
        tracking ? ("tracked from a start perturbed by \"" + init_perturb + "\"").c_str()
                 : "each scan from its true pose perturbed by 0.3 m / 1 deg");
    std::fprintf(table, "%-20s %10s %10s %12s %12s %10s %12s %14s\n", "method", "median_ms",
                 "p95_ms", "max_err_m", "max_err_deg", "ate_m", "ate_deg", "pcl_median/ours");
    for (const Series& r : series) {
      nlohmann::json j = r.summary(tracking);
      j["pcl_speedup"] = pcl_median / j["median_ms"].get<double>();
      std::fprintf(table, "%-20s %10.2f %10.2f %12.3f %12.3f %10.3f %12.3f %14.1f\n",
                   r.method.c_str(), j["median_ms"].get<double>(), j["p95_ms"].get<double>(),
                   j["max_err_m"].get<double>(), j["max_err_deg"].get<double>(),
                   j["ate_pos_m"].get<double>(), j["ate_rot_deg"].get<double>(),
                   j["pcl_speedup"].get<double>());
      j["err_m"] = r.err_m;
      j["err_deg"] = r.err_deg;
      j["err_xyz_m"] = r.err_xyz;
      rows.push_back(j);
    }
    if (json) {
      std::cout << nlohmann::json{{"map_sequence", map_seq_dir},
                                  {"sequence", seq_dir},
                                  {"threads", threads},
                                  {"mode", tracking ? "track" : "single"},
                                  {"init_perturb", tracking ? init_perturb : kSinglePerturb},
                                  {"sample_voxel_m", sample_voxel_m},
                                  {"rows", rows}}
                       .dump(2)
                << "\n";
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
