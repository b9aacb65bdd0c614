// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_pipeline: what each stage before a registration costs, in ns per input point, on
// a 128-beam scan (simulated on demand, VLS-128 suburban) and on a KITTI scan, at 1 and 2
// threads; PCL's VoxelGrid, the peer of the 0.1 m averaging filter, on the same points.
//   ndtkit_bench_pipeline [--data ../shared/data] [--repeat 15] [--json]
// Then the localizer's whole step (`ndtkit localize`'s D2D 2 m path), median and p95 per scan at
// 1 and 2 threads: the suburban June drive (first 3 s) on a 1 m map of February's first 5 s, and
// KITTI's odd scans on a 1 m map of its even scans, each from its reference start.
// The KITTI scan is skipped, with a message, when the data folder lacks kitti00_first16.
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/filters/weather.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/tracking/preprocess.hpp"

using namespace ndtkit;

namespace {

/// Median wall time of `fn` over `repeat` runs (after one warm-up), ms.
double median_ms(int repeat, const std::function<void()>& fn) {
  fn();
  std::vector<double> ms;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  return ms[ms.size() / 2];
}

/// Every stage on one scan; one JSON row per stage and thread count.
nlohmann::json stages(const std::string& name, const PointCloud& scan, int repeat) {
  nlohmann::json rows = nlohmann::json::array();
  const double n = static_cast<double>(scan.size());
  const Eigen::Isometry3d sweep = lie::pose_from_xyzrpy(1.0, 0.02, 0.0, 0.0, 0.0, 0.01);
  const auto row = [&](const std::string& stage, int threads, double ms) {
    rows.push_back({{"scan", name},
                    {"points", scan.size()},
                    {"stage", stage},
                    {"threads", threads},
                    {"ms", ms},
                    {"ns_per_point", 1e6 * ms / n}});
    std::fprintf(stderr, "%-8s %-34s %d thr %8.3f ms %8.1f ns/point\n", name.c_str(), stage.c_str(),
                 threads, ms, 1e6 * ms / n);
  };
  for (const int t : {1, 2}) {
    PointCloud copy;
    row("copy", t, median_ms(repeat, [&] { copy = scan; }));
    row("class filter (without_transient)", t,
        median_ms(repeat, [&] { copy = map::without_transient(scan); }));
    row("deskew in place (its copy subtracted)", t, median_ms(repeat, [&] {
                                                      copy = scan;
                                                      deskew(copy, sweep, 0.1, t);
                                                    }) - median_ms(repeat, [&] { copy = scan; }));
    row("range gate (range_filtered)", t,
        median_ms(repeat, [&] { copy = registration::range_filtered(scan, 0.5); }));
    row("DROR", t, median_ms(repeat, [&] { copy = filters::dror_filter(scan, {}, nullptr, t); }));
    row("voxel filter 0.1 m (P2D source)", t,
        median_ms(repeat, [&] { copy = voxel_downsample(scan, 0.1); }));
    registration::SourceConfig sc;  // 2 m cells
    std::vector<registration::Gaussian> cells;
    row("source NDT 2 m (D2D source)", t, median_ms(repeat, [&] {
          cells = registration::prepare_d2d_source(scan, sc, map::NdtMapConfig{}, t);
        }));
    tracking::PreprocessConfig pc;  // the localizer's: classes out, deskew
    PointCloud work;
    row("localizer preprocessing", t,
        median_ms(repeat, [&] { tracking::preprocess_scan(scan, pc, sweep, t, work); }));
  }
  // The peer: PCL's VoxelGrid (centroid per 0.1 m voxel) on the same points, one thread.
  auto in = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : scan.xyz) in->push_back({p.x(), p.y(), p.z()});
  pcl::PointCloud<pcl::PointXYZ> out;
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setLeafSize(0.1f, 0.1f, 0.1f);
  vg.setInputCloud(in);
  row("PCL VoxelGrid 0.1 m", 1, median_ms(repeat, [&] { vg.filter(out); }));
  return rows;
}

/// The localizer stepped over `frames` of `drive` (preloaded) on `map` from the reference start,
/// at 1 and 2 threads: median and p95 step time of the scans after the first, and the speed-up.
nlohmann::json localizer_steps(const std::string& name, const registration::NdtTarget& map,
                               const io::ScanSource& drive, const std::vector<std::size_t>& frames,
                               int repeat) {
  std::vector<PointCloud> scans;
  for (const std::size_t f : frames) scans.push_back(drive.scan(f));
  nlohmann::json rows = nlohmann::json::array();
  double median_1 = 0.0;
  for (const int t : {1, 2}) {
    registration::RegistrationSettings rs;
    rs.num_threads = t;
    std::vector<double> ms;  // every tracked scan of every repetition
    for (int rep = 0; rep < std::max(1, repeat / 5); ++rep) {
      localization::Localizer loc(map, {}, rs, {}, {});
      const Eigen::Isometry3d T0 = drive.T_lidar0_lidar(frames[0]);
      loc.reset(T0, drive.stamp(frames[0]), T0.inverse() * drive.T_lidar0_lidar(frames[1]),
                drive.stamp(frames[1]) - drive.stamp(frames[0]));
      for (std::size_t i = 0; i < scans.size(); ++i) {
        const localization::ScanEstimate e = loc.step(scans[i], drive.stamp(frames[i]));
        if (i > 0) ms.push_back(e.time_ms);
      }
    }
    const double median = eval::percentile(ms, 0.5), p95 = eval::percentile(ms, 0.95);
    if (t == 1) median_1 = median;
    rows.push_back({{"scan", name},
                    {"stage", "localizer step (D2D 2 m)"},
                    {"threads", t},
                    {"scans", ms.size()},
                    {"median_ms", median},
                    {"p95_ms", p95},
                    {"speedup", median_1 / median}});
    std::fprintf(stderr,
                 "%-8s localizer step D2D 2 m   %d thr median %7.2f ms p95 %7.2f ms (x%.2f)\n",
                 name.c_str(), t, median, p95, median_1 / median);
  }
  return rows;
}

/// A 1 m NDT target of `frames` of `drive` at its reference poses.
registration::NdtTarget map_of(const io::ScanSource& drive,
                               const std::vector<std::size_t>& frames) {
  return registration::make_target(
      map::build_ndt_map(drive, frames, map::NdtMapConfig{}, {.min_range_m = 0.5}, 2));
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data";
  int repeat = 15;
  bool json = false;
  CLI::App app("ndtkit_bench_pipeline: ns per point of each preprocessing stage");
  app.add_option("--data", data, "the data folder (kitti00_first16)");
  app.add_option("--repeat", repeat, "timed runs per stage (the median is reported)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  ndtkit::retain_freed_memory();  // as the ndtkit program does
  try {
    nlohmann::json rows = nlohmann::json::array();
    sim::Scenario sc = sim::load_scenario(NDTKIT_SCENARIO_DIR "/suburban.yaml");
    sc.drives[0].duration_s = 5.0;
    sc.drives[1].duration_s = 3.0;
    const sim::SimulatedDrive feb(sc, 0), drive(sc, 1);
    for (auto& r : stages("vls128", drive.scan(10), repeat)) rows.push_back(r);
    for (auto& r : localizer_steps("vls128", map_of(feb, io::parse_frame_range("0:", feb.size())),
                                   drive, io::parse_frame_range("0:", drive.size()), repeat)) {
      rows.push_back(r);
    }
    const std::filesystem::path kitti = std::filesystem::path(data) / "kitti00_first16";
    if (std::filesystem::is_directory(kitti)) {
      const io::KittiSequence seq(kitti);
      for (auto& r : stages("kitti", seq.scan(0), repeat)) rows.push_back(r);
      for (auto& r :
           localizer_steps("kitti", map_of(seq, io::parse_frame_range("0::2", seq.size())), seq,
                           io::parse_frame_range("1::2", seq.size()), repeat)) {
        rows.push_back(r);
      }
    } else {
      std::fprintf(stderr, "%s not found: the KITTI scan is skipped\n", kitti.string().c_str());
    }
    if (json) std::cout << nlohmann::json{{"repeat", repeat}, {"rows", rows}}.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
