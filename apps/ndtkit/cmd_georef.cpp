// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit odometry`, `ndtkit georef` and `ndtkit entropy` (ROADVIEW D5.7 §3.1, Table 2).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/descriptivity.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/georef/georef.hpp"
#include "ndtkit/georef/gnss_ins.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localmap/local_odometry.hpp"

namespace ndtkit::app {
namespace fs = std::filesystem;
namespace {

io::Trajectory trajectory(const std::vector<double>& stamps,
                          const std::vector<Eigen::Isometry3d>& poses, const std::string& frame,
                          const std::optional<io::Geodetic>& geodetic_origin = std::nullopt) {
  io::Trajectory t;
  t.frame = frame;
  t.geodetic_origin = geodetic_origin;
  t.stamps = stamps;
  t.poses = poses;
  return t;
}

struct CloudScore {
  double entropy = 0.0, mme = 0.0, mpv = 0.0;
  std::size_t points = 0, queries = 0;
};

CloudScore score_cloud(const io::ScanSource& seq, const std::vector<Eigen::Isometry3d>& poses,
                       const georef::CloudConfig& cc, std::size_t max_queries, int threads) {
  const PointCloud cloud = georef::accumulate_cloud(seq, poses, cc, "map", threads);
  std::vector<Eigen::Vector3d> pts(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) pts[i] = cloud.xyz[i].cast<double>();
  eval::EntropyConfig ec;
  ec.max_points = max_queries;
  ec.num_threads = threads;
  eval::MapQualityConfig mq;
  mq.max_points = max_queries;
  mq.num_threads = threads;
  const eval::MapQuality q = eval::map_quality(pts, mq);
  return {eval::point_cloud_entropy(pts, ec), q.mean_map_entropy, q.mean_plane_variance, pts.size(),
          std::min(max_queries, pts.size())};
}

nlohmann::json ate_json(const std::vector<Eigen::Isometry3d>& ref,
                        const std::vector<Eigen::Isometry3d>& est) {
  eval::PosePairs p{ref, est};
  const auto pos = eval::evaluate_positioning(p, Eigen::Isometry3d::Identity(), 1.0);
  nlohmann::json j{{"ate_pos_m", pos.ate_pos_m},
                   {"ate_rot_deg", pos.ate_rot_deg},
                   {"ate_pos_se3_m", nullptr},
                   {"ate_rot_se3_deg", nullptr}};
  if (p.ref.size() >= 3) {  // fewer poses do not determine an alignment: null
    eval::PosePairs a = p;
    eval::align_se3(a);
    const auto al = eval::evaluate_positioning(a, Eigen::Isometry3d::Identity(), 1.0);
    j["ate_pos_se3_m"] = al.ate_pos_m;
    j["ate_rot_se3_deg"] = al.ate_rot_deg;
  }
  return j;
}

// ---------------------------------------------------------------------------------------------
struct OdometryOptions {
  CommonOptions common;
  std::string sequence, output, imu = "auto", report, gnss = "ppk", local_map = "none";
  DriveOption drive;
  bool quiet = false, gnss_named = false;
};

/// D2D odometry on a local NDT map (the local-NDT survey), with the same first motion (GNSS/INS)
/// and gyro rotation prediction as the KISS-ICP path. Fills the poses and one JSON object per scan.
std::vector<Eigen::Isometry3d> run_local_odometry(const io::ScanSource& seq,
                                                  const std::vector<io::ImuSample>& imu,
                                                  const std::vector<io::GnssFix>& gnss,
                                                  localmap::LocalOdometryConfig lc,
                                                  nlohmann::json& per_scan, std::vector<double>& ms,
                                                  const map::Progress& progress) {
  localmap::LocalNdtOdometry odo(lc);
  const std::size_t n = seq.size();
  const auto stamp = [&](std::size_t k) { return seq.stamp(k); };
  std::optional<Eigen::Vector3d> v0;
  if (!gnss.empty() && n > 1) {
    const std::vector<double> first{stamp(0), stamp(1)};
    v0 = georef::initial_velocity_of(georef::gnss_ins_trajectory(first, gnss, imu), first);
  }
  std::vector<Eigen::Isometry3d> poses;
  for (std::size_t k = 0; k < n; ++k) {
    std::optional<Eigen::Isometry3d> prior, sweep;
    Eigen::Isometry3d cv = odo.prediction();
    if (k <= 1 && v0) cv.translation() = *v0 * lc.period_s;
    if (k <= 1 && v0) prior = cv;
    if (!imu.empty() && k > 0) {
      const io::GyroMotion g = io::gyro_motion(imu, stamp(k - 1), stamp(k), lc.period_s);
      prior = g.prev_curr(cv);
      sweep = g.sweep(cv);
    }
    const localmap::LocalOdometryStep st = odo.step(seq.scan(k), prior, sweep);
    poses.push_back(st.T_map_lidar);
    ms.push_back(st.register_ms + st.update_ms);
    per_scan.push_back({{"frame", k},
                        {"iterations", st.registration.iterations},
                        {"correspondences", st.registration.num_correspondences},
                        {"rejected", st.rejected},
                        {"map_cells", st.map_cells},
                        {"memory_bytes", st.memory_bytes},
                        {"time_ms", ms.back()}});
    if (progress) progress(k + 1, n);
  }
  return poses;
}

void run_odometry(const OdometryOptions& o) {
  const config::Config cfg = load(o.common);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence, {}, o.drive);
  const io::ScanSource& seq = *drive;
  odometry::KissIcpConfig oc = cfg.georef.odometry;
  oc.num_threads = cfg.georef.num_threads;
  const auto imu = o.imu == "none" ? std::vector<io::ImuSample>{} : seq.imu();
  if (!imu.empty() && !o.common.json) spdlog::info("gyro-aided ({} IMU samples)", imu.size());
  const auto progress = [&](std::size_t done, std::size_t total) {
    if (!o.quiet && !o.common.json && (done % 100 == 0 || done == total))
      spdlog::info("  scan {}/{}", done, total);
  };
  const auto gnss = sequence_gnss(seq, o.gnss, o.gnss_named);
  std::vector<double> stamps, ms, iters, source;
  std::vector<Eigen::Isometry3d> poses;
  nlohmann::json per_scan = nlohmann::json::array();
  std::vector<odometry::OdometryFrame> frames;
  if (o.local_map != "none") {
    localmap::LocalOdometryConfig lc = config::local_odometry_config(cfg);
    lc.kind = localmap::local_map_kind_from_string(o.local_map);
    lc.period_s = oc.sweep_period_s;
    poses = run_local_odometry(seq, imu, gnss, lc, per_scan, ms, progress);
    for (std::size_t k = 0; k < poses.size(); ++k) stamps.push_back(seq.stamp(k));
  } else {
    frames = georef::run_odometry(seq, imu, gnss, cfg.georef, progress);
  }
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const auto& f = frames[k];
    per_scan.push_back({{"frame", k},
                        {"iterations", f.iterations},
                        {"correspondences", f.correspondences},
                        {"source_points", f.source_points},
                        {"map_points", f.map_points},
                        {"threshold_m", f.threshold_m},
                        {"time_ms", f.time_ms},
                        {"sigma_xyz_m",
                         {std::sqrt(f.covariance(0, 0)), std::sqrt(f.covariance(1, 1)),
                          std::sqrt(f.covariance(2, 2))}}});
    stamps.push_back(seq.stamp(k));
    poses.push_back(f.T_odom_lidar);
    ms.push_back(f.time_ms);
    iters.push_back(f.iterations);
    source.push_back(static_cast<double>(f.source_points));
  }
  io::write_tum(o.output, trajectory(stamps, poses, "lidar0"));
  const Eigen::Isometry3d& last = poses.back();
  nlohmann::json j{
      {"sequence", o.sequence},
      {"output", o.output},
      {"scans", seq.size()},
      {"method", o.local_map == "none" ? std::string("kiss_icp") : "ndt_" + o.local_map},
      {"median_ms", eval::percentile(ms, 0.5)},
      {"p95_ms", eval::percentile(ms, 0.95)},
      {"T_lidar0_last", to_json(last)},
      {"travel_m", last.translation().norm()},
      {"last_yaw_deg", lie::deg(std::atan2(last.linear()(1, 0), last.linear()(0, 0)))}};
  if (frames.empty()) {  // local-map odometry
    for (const auto& p : per_scan) iters.push_back(p["iterations"].get<double>());
    std::size_t peak = 0;
    for (const auto& p : per_scan) peak = std::max(peak, p["memory_bytes"].get<std::size_t>());
    j["peak_memory_bytes"] = peak;
  } else {
    j["median_source_points"] = eval::percentile(source, 0.5);
  }
  j["median_iterations"] = eval::percentile(iters, 0.5);
  if (seq.has_poses()) j["vs_ground_truth"] = ate_json(seq.lidar_poses(), poses);
  if (!o.report.empty()) {
    nlohmann::json r = j;
    r["per_scan"] = per_scan;
    io::write_file_atomic(o.report, r.dump(1) + "\n");
  }
  if (o.common.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    spdlog::info("{} scans, median {:.1f} ms per scan -> {}", seq.size(), eval::percentile(ms, 0.5),
                 o.output);
  }
}

// ---------------------------------------------------------------------------------------------
struct GeorefOptions {
  CommonOptions common;
  std::string sequence, out, gnss = "ppk";
  DriveOption drive;
  bool no_entropy = false, no_cloud = false, gnss_named = false;
  std::size_t entropy_stride = 10, entropy_queries = 200000;
  double entropy_range_m = 30.0, cloud_voxel_m = 0.1;
};

std::string table2(const nlohmann::json& rows) {
  std::string s =
      "| Poses | entropy (Eq. 1) | mean map entropy | mean plane variance (mm²) | ATE pos (m) | "
      "ATE rot (°) |\n"
      "|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    const auto num = [&](const char* k, const char* f, double scale = 1.0) {
      return r.contains(k) && !r[k].is_null()
                 ? fmt::format(fmt::runtime(f), r[k].get<double>() * scale)
                 : std::string("–");
    };
    s += fmt::format("| {} | {} | {} | {} | {} | {} |\n", r["variant"].get<std::string>(),
                     num("entropy", "{:.3f}"), num("mme", "{:.4f}"), num("mpv", "{:.3f}", 1e6),
                     num("ate_pos_m", "{:.3f}"), num("ate_rot_deg", "{:.3f}"));
  }
  return s;
}

void run_georef(const GeorefOptions& o) {
  const config::Config cfg = load(o.common);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence, {}, o.drive);
  const io::ScanSource& seq = *drive;
  const fs::path out(o.out);
  fs::create_directories(out / "variants");
  const auto gnss = sequence_gnss(seq, o.gnss, o.gnss_named);
  const auto imu = seq.imu();
  spdlog::info("georeferencing {} ({} scans, {} GNSS fixes, {} IMU samples)", o.sequence,
               seq.size(), gnss.size(), imu.size());
  auto last = std::chrono::steady_clock::now();
  const auto progress = [&](std::size_t done, std::size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (done == total || now - last > std::chrono::seconds(3)) {
      spdlog::info("  odometry {}/{}", done, total);
      last = now;
    }
  };
  const georef::GeorefResult r = georef::georeference(seq, gnss, imu, cfg.georef, progress);
  std::size_t accepted = 0;
  nlohmann::json loops = nlohmann::json::array();
  for (const auto& l : r.loops) {
    accepted += l.accepted;
    loops.push_back({{"query", l.query},
                     {"match", l.match},
                     {"distance_m", l.distance_m},
                     {"accepted", l.accepted},
                     {"reason", l.reason},
                     {"overlap", l.overlap},
                     {"correction_m", l.correction_m},
                     {"correction_deg", l.correction_deg},
                     {"iterations", l.iterations},
                     {"T_match_query", to_json(l.T_match_query)}});
  }
  spdlog::info("loop closures: {} of {} candidates accepted", accepted, r.loops.size());
  // Fused with GNSS, the poses are in the frame of its fixes: a recording's lies on Earth there.
  const std::optional<io::Geodetic> origin =
      r.frame == "world" ? seq.geodetic_origin() : std::nullopt;
  for (const auto& v : r.variants) {
    io::write_tum(out / "variants" / (v.name + ".tum"),
                  trajectory(r.stamps, v.poses, r.frame, origin));
  }
  const auto& best = r.best();
  io::write_tum(out / "poses.tum", trajectory(r.stamps, best.poses, r.frame, origin));
  io::write_kitti_trajectory(out / "poses_kitti.txt", trajectory(r.stamps, best.poses, r.frame));

  georef::CloudConfig cc;
  cc.scan_stride = o.entropy_stride;
  cc.max_range_m = o.entropy_range_m;
  cc.sweep_period_s = cfg.georef.odometry.sweep_period_s;
  const int threads = cfg.georef.num_threads;
  nlohmann::json rows = nlohmann::json::array();
  const bool truth = seq.has_poses();
  const std::vector<Eigen::Isometry3d> reference =
      truth ? seq.lidar_poses() : std::vector<Eigen::Isometry3d>{};
  std::vector<std::pair<std::string, const std::vector<Eigen::Isometry3d>*>> judged;
  for (const auto& v : r.variants) judged.emplace_back(v.name, &v.poses);
  if (truth) judged.emplace_back("reference (sequence poses)", &reference);
  for (const auto& [name, poses] : judged) {
    nlohmann::json row{{"variant", name}};
    if (truth) row.update(ate_json(reference, *poses));
    if (!o.no_entropy) {
      const CloudScore s = score_cloud(seq, *poses, cc, o.entropy_queries, threads);
      row.update({{"entropy", s.entropy},
                  {"mme", s.mme},
                  {"mpv", s.mpv},
                  {"cloud_points", s.points},
                  {"query_points", s.queries}});
      spdlog::info("  {}: entropy {:.3f}, mme {:.4f}", name, s.entropy, s.mme);
    }
    rows.push_back(row);
  }
  if (!o.no_cloud) {
    georef::CloudConfig full;
    full.scan_stride = 1;
    full.max_range_m = cfg.georef.odometry.max_range_m;
    full.voxel_m = o.cloud_voxel_m;
    full.sweep_period_s = cc.sweep_period_s;
    PointCloud cloud = georef::accumulate_cloud(seq, best.poses, full, r.frame, threads);
    cloud = voxel_downsample(cloud, o.cloud_voxel_m);
    io::write_pcd(out / "cloud.pcd", cloud);
    spdlog::info("accumulated cloud: {} points -> {}", cloud.size(), (out / "cloud.pcd").string());
  }
  std::vector<double> ms;
  for (const auto& f : r.odometry) ms.push_back(f.time_ms);
  nlohmann::json report{{"sequence", o.sequence},
                        {"frame", r.frame},
                        {"scans", seq.size()},
                        {"gnss", o.gnss},
                        {"gnss_fixes", gnss.size()},
                        {"best", best.name},
                        {"odometry_median_ms", eval::percentile(ms, 0.5)},
                        {"odometry_p95_ms", eval::percentile(ms, 0.95)},
                        {"odometry_ms", r.odometry_ms},
                        {"loops_ms", r.loops_ms},
                        {"graph_ms", r.graph_ms},
                        {"loop_candidates", r.loops.size()},
                        {"loops_accepted", accepted},
                        {"entropy_scan_stride", o.entropy_stride},
                        {"entropy_max_range_m", o.entropy_range_m},
                        {"table2", rows}};
  if (origin) report["geodetic_origin"] = geodetic_json(*origin);
  io::write_file_atomic(out / "loops.json", loops.dump(2) + "\n");
  io::write_file_atomic(out / "report.json", report.dump(2) + "\n");
  const std::string t2 = table2(rows);
  io::write_file_atomic(out / "table2.md", "# Table 2: " + o.sequence + "\n\n" + t2);
  if (o.common.json) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::cout << t2;
    spdlog::info("poses -> {}, report -> {}", (out / "poses.tum").string(),
                 (out / "report.json").string());
  }
}

// ---------------------------------------------------------------------------------------------
struct EntropyOptions {
  CommonOptions common;
  std::string sequence;
  PosesOption poses;
  std::size_t stride = 10, queries = 200000;
  double range_m = 30.0;
};

void run_entropy(const EntropyOptions& o) {
  const config::Config cfg = load(o.common);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence, o.poses);
  const io::ScanSource& seq = *drive;
  if (!seq.has_poses()) throw InvalidArgument(o.sequence + ": no poses.txt; pass --poses");
  const std::vector<Eigen::Isometry3d> poses = seq.lidar_poses();
  georef::CloudConfig cc;
  cc.scan_stride = o.stride;
  cc.max_range_m = o.range_m;
  cc.sweep_period_s = cfg.georef.odometry.sweep_period_s;
  const CloudScore s = score_cloud(seq, poses, cc, o.queries, cfg.georef.num_threads);
  const nlohmann::json j{{"sequence", o.sequence},
                         {"poses", o.poses.file.empty() ? "sequence" : o.poses.file},
                         {"entropy", s.entropy},
                         {"mme", s.mme},
                         {"mpv", s.mpv},
                         {"cloud_points", s.points},
                         {"query_points", s.queries},
                         {"scan_stride", o.stride},
                         {"max_range_m", o.range_m}};
  if (o.common.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << fmt::format(
        "entropy {:.4f}  mean map entropy {:.4f}  mean plane variance {:.3f} mm^2 ({} points)\n",
        s.entropy, s.mme, s.mpv * 1e6, s.points);
  }
}

void add_cloud_options(CLI::App* cmd, std::size_t& stride, double& range, std::size_t& queries) {
  cmd->add_option("--scan-stride", stride, "entropy cloud: every N-th scan")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-range", range, "entropy cloud: points within this range, m")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--queries", queries, "entropy: query points (a uniform stride of the cloud)")
      ->check(CLI::PositiveNumber);
}

}  // namespace

void register_georef(CLI::App& app) {
  {
    auto o = std::make_shared<OdometryOptions>();
    auto* cmd = app.add_subcommand("odometry", "KISS-ICP-style lidar odometry of a sequence");
    cmd->add_option("--sequence", o->sequence,
                    "the drive: a KITTI folder, a folder of scan files, a capture or a recording "
                    "(docs/drives.md)")
        ->required();
    add_drive_options(*cmd, o->drive);
    cmd->add_option("-o,--output", o->output, "poses (TUM, frame lidar0)")
        ->required()
        ->check(output_file());
    cmd->add_flag("--quiet", o->quiet, "no progress lines");
    cmd->add_option("--report", o->report, "JSON report with per-scan statistics");
    CLI::Option* gnss =
        cmd->add_option("--gnss", o->gnss,
                        "GNSS side file for the initial velocity: ppk, online or none (at rest)")
            ->check(CLI::IsMember({"ppk", "online", "none"}));
    cmd->add_option("--imu", o->imu, "auto: gyro-aided when the sequence has imu.txt; none")
        ->check(CLI::IsMember({"auto", "none"}));
    cmd->add_option("--local-map", o->local_map,
                    "none: KISS-ICP; sliding_window or keyframes: D2D-NDT on that local NDT map "
                    "(docs/localmap.md)")
        ->check(CLI::IsMember({"none", "sliding_window", "keyframes"}));
    add_common(*cmd, o->common);
    cmd->callback([o, gnss] {
      o->gnss_named = gnss->count() > 0;
      run_odometry(*o);
    });
  }
  {
    auto o = std::make_shared<GeorefOptions>();
    auto* cmd = app.add_subcommand(
        "georef", "georeference a map drive: odometry, loops, GNSS graph, Table 2");
    cmd->add_option("--sequence", o->sequence,
                    "the drive: a KITTI folder, a folder of scan files, a capture or a recording "
                    "(docs/drives.md)")
        ->required();
    add_drive_options(*cmd, o->drive);
    cmd->add_option("-o,--out", o->out, "output folder")->required()->check(output_dir());
    CLI::Option* gnss = cmd->add_option("--gnss", o->gnss, "GNSS side file: ppk, online or none")
                            ->check(CLI::IsMember({"ppk", "online", "none"}));
    cmd->add_flag("--no-entropy", o->no_entropy, "skip Table 2's entropies");
    cmd->add_flag("--no-cloud", o->no_cloud, "do not write OUT/cloud.pcd");
    cmd->add_option("--cloud-voxel", o->cloud_voxel_m, "OUT/cloud.pcd voxel filter, m")
        ->check(CLI::PositiveNumber);
    add_cloud_options(cmd, o->entropy_stride, o->entropy_range_m, o->entropy_queries);
    add_common(*cmd, o->common);
    cmd->callback([o, gnss] {
      o->gnss_named = gnss->count() > 0;
      run_georef(*o);
    });
  }
  {
    auto o = std::make_shared<EntropyOptions>();
    auto* cmd = app.add_subcommand(
        "entropy", "point-cloud entropy (ROADVIEW D5.7 Eq. 1) and mean map entropy of posed scans");
    cmd->add_option("--sequence", o->sequence, "sequence folder")->required();
    cmd->add_option("--poses", o->poses.file,
                    "lidar poses of every scan (default: the sequence's poses.txt)");
    cmd->add_option("--format", o->poses.format, "tum or kitti")
        ->check(CLI::IsMember({"tum", "kitti"}));
    add_cloud_options(cmd, o->stride, o->range_m, o->queries);
    add_common(*cmd, o->common);
    cmd->callback([o] { run_entropy(*o); });
  }
}

}  // namespace ndtkit::app
