// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_localization: per-scan scan-to-map positioning time and error, ndtkit's D2D and
// P2D against PCL's NormalDistributionsTransform, on the same map data and the same scans, in
// one process. The map comes from the posed scans of one sequence (drive 1); the scans of
// another (drive 2, or the same sequence's other scans) are registered from their true pose
// perturbed by 0.3 m and 1 deg, after deskewing with the true motion (the same input for all).
//   ndtkit_bench_localization --map-sequence DIR --sequence DIR [--map-frames 0:]
//       [--frames 0::10] [--threads N] [--json]
// Times include source preparation for ndtkit (voxel filter / source NDT) and only align() for
// PCL, which is given ndtkit's 0.1 m voxel-filtered points.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/ndt.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/map/build.hpp"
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
  std::vector<double> ms, err_m, err_deg;
  nlohmann::json summary() const {
    const auto q = [](const std::vector<double>& v, double p) { return eval::percentile(v, p); };
    return {{"method", method},      {"scans", ms.size()},          {"median_ms", q(ms, 0.5)},
            {"p95_ms", q(ms, 0.95)}, {"max_err_m", q(err_m, 1.0)},  {"median_err_m", q(err_m, 0.5)},
            {"max_err_deg", q(err_deg, 1.0)}};
  }
  void add(double t, const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
    ms.push_back(t);
    const Eigen::Isometry3d e = gt.inverse() * est;
    err_m.push_back(e.translation().norm());
    err_deg.push_back(lie::deg(lie::rotation_angle(e.linear())));
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string map_seq_dir, seq_dir, map_frames = "0:", frames = "0::10";
  int threads = 2;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--map-sequence" && has) map_seq_dir = argv[++i];
    else if (a == "--sequence" && has) seq_dir = argv[++i];
    else if (a == "--map-frames" && has) map_frames = argv[++i];
    else if (a == "--frames" && has) frames = argv[++i];
    else if (a == "--threads" && has) threads = std::atoi(argv[++i]);
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr,
                   "usage: %s --map-sequence DIR --sequence DIR [--map-frames A:B[:S]] "
                   "[--frames A:B[:S]] [--threads N] [--json]\n", argv[0]);
      return 2;
    }
  }
  if (map_seq_dir.empty() || seq_dir.empty()) {
    std::fprintf(stderr, "%s: --map-sequence and --sequence are required\n", argv[0]);
    return 2;
  }
  try {
    const io::KittiSequence mseq(map_seq_dir), seq(seq_dir);
    const auto mframes = io::parse_frame_range(map_frames, mseq.size());
    // The same map data for both: ndtkit's 1 m NDT map, and its points (0.1 m voxels) for PCL.
    const map::NdtMap m = map::build_ndt_map(mseq, mframes, map::NdtMapConfig{}, 0.5, threads);
    const NdtTarget target = make_target(m);
    auto pcl_map = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    {
      PointCloud all;
      for (const auto f : mframes) {
        const PointCloud c = voxel_downsample(map::load_map_scan(mseq, f, {}), 0.1);
        for (std::size_t i = 0; i < c.size(); ++i) all.push_back_from(c, i);
      }
      for (const auto& p : voxel_downsample(all, 0.1).xyz) pcl_map->push_back({p.x(), p.y(), p.z()});
    }
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(1.0);
    ndt.setStepSize(0.1);
    ndt.setTransformationEpsilon(1e-4);  // PCL 1.13 compares it with the squared step: 1 cm
    ndt.setMaximumIterations(35);
    ndt.setInputTarget(pcl_map);
    RegistrationSettings s;
    s.num_threads = threads;
    Series d2d{"ndtkit_d2d_2m"}, p2d{"ndtkit_p2d"}, pcl{"pcl_ndt_1m"};
    const SourceConfig sc;
    for (const auto f : io::parse_frame_range(frames, seq.size())) {
      PointCloud scan = seq.scan(f);
      std::vector<std::uint8_t> keep(scan.size(), 1);
      if (scan.has_labels())
        for (std::size_t i = 0; i < scan.size(); ++i)
          keep[i] = !map::is_transient_class(Label::semantic(scan.label[i]));
      scan = select(scan, keep);
      const Eigen::Isometry3d gt = seq.T_lidar0_lidar(f);
      if (scan.has_time() && f + 1 < seq.size()) {
        scan = deskewed(scan, gt.inverse() * seq.T_lidar0_lidar(f + 1), 0.1);
      }
      const Eigen::Isometry3d init =
          gt * lie::pose_from_xyzrpy(0.25, -0.15, 0.05, 0.0, 0.0, lie::rad(1.0));
      auto t0 = Clock::now();
      const auto cells = prepare_d2d_source(scan, sc, map::NdtMapConfig{});
      const auto rd = align_d2d(target, cells, init, s);
      d2d.add(ms_since(t0), rd.T_target_source, gt);
      t0 = Clock::now();
      const auto pts = prepare_p2d_source(scan, sc);
      const auto rp = align_p2d(target, pts, init, s);
      p2d.add(ms_since(t0), rp.T_target_source, gt);
      auto src = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      for (const auto& p : pts) src->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
      ndt.setInputSource(src);
      pcl::PointCloud<pcl::PointXYZ> aligned;
      t0 = Clock::now();
      ndt.align(aligned, init.matrix().cast<float>());
      pcl.add(ms_since(t0), Eigen::Isometry3d(ndt.getFinalTransformation().cast<double>()), gt);
    }
    nlohmann::json rows = nlohmann::json::array();
    const double pcl_median = pcl.summary()["median_ms"].get<double>();
    FILE* table = json ? stderr : stdout;
    std::fprintf(table, "map %zu cells (PCL: %zu points); %zu scans; %d threads for ndtkit, PCL single\n",
                 target.size(), pcl_map->size(), d2d.ms.size(), threads);
    std::fprintf(table, "%-16s %10s %10s %12s %12s %14s\n", "method", "median_ms", "p95_ms",
                 "max_err_m", "max_err_deg", "pcl_median/ours");
    for (const Series* r : {&d2d, &p2d, &pcl}) {
      nlohmann::json j = r->summary();
      j["pcl_speedup"] = pcl_median / j["median_ms"].get<double>();
      std::fprintf(table, "%-16s %10.2f %10.2f %12.3f %12.3f %14.1f\n", r->method.c_str(),
                   j["median_ms"].get<double>(), j["p95_ms"].get<double>(),
                   j["max_err_m"].get<double>(), j["max_err_deg"].get<double>(),
                   j["pcl_speedup"].get<double>());
      rows.push_back(j);
    }
    if (json) {
      std::cout << nlohmann::json{{"map_sequence", map_seq_dir}, {"sequence", seq_dir},
                                  {"threads", threads}, {"rows", rows}}
                       .dump(2)
                << "\n";
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
