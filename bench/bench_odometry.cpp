// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_odometry: time per scan of the KISS-ICP-style odometry (odometry/kiss_icp.hpp) at
// 1 and 2 threads on scans held in memory (file reading excluded), and its end-to-end accuracy:
// the last scan's pose against a direct registration of the last scan to the first by PCL's GICP
// (the peer, started from the ground truth), run in the same process.
//   ndtkit_bench_odometry --sequence DIR [--repeat N] [--json]
#include <fmt/format.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>

#include "ndtkit/config/config.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/odometry/kiss_icp.hpp"

using namespace ndtkit;

namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : pts) out->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ndtkit_bench_odometry");
  std::string sequence;
  int repeat = 3;
  bool json = false;
  app.add_option("--sequence", sequence, "sequence folder")->required();
  app.add_option("--repeat", repeat, "runs per thread count (the median scan time over all)")
      ->check(CLI::PositiveNumber);
  double vcorr = 0.0;
  app.add_option("--vertical-correction", vcorr, "odometry.vertical_correction_deg for every run, deg");
  std::string config_path;
  app.add_option("--config", config_path,
                 "YAML configuration: its odometry: section for every run");
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    const odometry::KissIcpConfig base = config_path.empty()
                                             ? odometry::KissIcpConfig{}
                                             : config::load_config(config_path).georef.odometry;
    const io::KittiSequence seq(sequence);
    std::vector<PointCloud> scans;
    std::size_t points = 0;
    for (std::size_t k = 0; k < seq.size(); ++k) {
      scans.push_back(seq.scan(k));
      points += scans.back().size();
    }
    nlohmann::json rows = nlohmann::json::array();
    Eigen::Isometry3d last = Eigen::Isometry3d::Identity();
    for (const int threads : {1, 2}) {
      std::vector<double> total, pre, reg;
      for (int r = 0; r < repeat; ++r) {
        odometry::KissIcpConfig cfg = base;
        cfg.num_threads = threads;
        if (vcorr != 0.0) cfg.vertical_correction_deg = vcorr;
        odometry::KissIcp odo(cfg);
        for (const auto& s : scans) {
          const auto f = odo.register_frame(s);
          total.push_back(f.time_ms);
          pre.push_back(f.preprocess_ms);
          reg.push_back(f.registration_ms);
        }
        last = odo.poses().back();
      }
      rows.push_back({{"threads", threads}, {"median_ms", eval::percentile(total, 0.5)}, {"p95_ms", eval::percentile(total, 0.95)},
                      {"preprocess_median_ms", eval::percentile(pre, 0.5)}, {"registration_median_ms", eval::percentile(reg, 0.5)}});
    }
    // The peer: PCL GICP of the last scan directly to the first, from the sequence's ground truth
    // (from identity GICP stops in a local minimum 11 m short).
    odometry::KissIcpConfig dc;  // the direct references keep the defaults
    dc.vertical_correction_deg = vcorr;
    dc.max_iterations = 200;
    dc.num_threads = 2;
    const auto t0 = std::chrono::steady_clock::now();
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
    gicp.setInputSource(to_pcl(odometry::preprocess(scans.back(), dc, {I, {}, 0.0}, 0.25)));
    gicp.setInputTarget(to_pcl(odometry::preprocess(scans.front(), dc, {I, {}, 0.0}, 0.25)));
    gicp.setMaxCorrespondenceDistance(2.0);
    gicp.setMaximumIterations(100);
    gicp.setTransformationEpsilon(1e-8);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    Eigen::Matrix4f guess = Eigen::Matrix4f::Identity();
    if (seq.has_poses()) guess = seq.T_lidar0_lidar(seq.size() - 1).matrix().cast<float>();
    gicp.align(aligned, guess);
    const double gicp_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    Eigen::Isometry3d direct(gicp.getFinalTransformation().cast<double>());
    const Eigen::Isometry3d diff = direct.inverse() * last;
    // A second direct reference: robust point-to-point ICP of the dense scans (0.2 m source,
    // 0.3 m voxels of up to 50 points), thresholds 0.5, 0.2 then 0.1 m, from the GICP result.
    odometry::VoxelHashMap dense(0.3, 50);
    dense.add(odometry::preprocess(scans.front(), dc, {}, 0.05));
    const auto src = odometry::preprocess(scans.back(), dc, {}, 0.2);
    Eigen::Isometry3d icp = direct;
    for (const double sigma : {0.5, 0.2, 0.1}) icp = odometry::align_points(src, dense, icp, sigma, dc).T;
    const Eigen::Isometry3d diff_icp = icp.inverse() * last;
    const Eigen::Isometry3d refs = icp.inverse() * direct;
    const nlohmann::json j{{"sequence", sequence}, {"scans", scans.size()},
                           {"mean_points_per_scan", points / std::max<std::size_t>(1, scans.size())},
                           {"rows", rows},
                           {"end_travel_m", last.translation().norm()},
                           {"direct_travel_m", direct.translation().norm()},
                           {"T_direct", [&] {
                              nlohmann::json m = nlohmann::json::array();
                              for (int r = 0; r < 4; ++r)
                                for (int c = 0; c < 4; ++c) m.push_back(direct.matrix()(r, c));
                              return m;
                            }()},
                           {"end_vs_direct_m", diff.translation().norm()},
                           {"end_vs_direct_deg", lie::deg(lie::rotation_angle(diff.linear()))},
                           {"pcl_gicp_direct_converged", gicp.hasConverged()},
                           {"direct_icp_travel_m", icp.translation().norm()},
                           {"end_vs_direct_icp_m", diff_icp.translation().norm()},
                           {"end_vs_direct_icp_deg", lie::deg(lie::rotation_angle(diff_icp.linear()))},
                           {"gicp_vs_icp_m", refs.translation().norm()},
                           {"gicp_vs_icp_deg", lie::deg(lie::rotation_angle(refs.linear()))},
                           {"pcl_gicp_direct_ms", gicp_ms}};
    if (json) {
      std::cout << j.dump(2) << "\n";
    } else {
      for (const auto& r : rows)
        std::cout << fmt::format("{} thread(s): median {:.2f} ms, p95 {:.2f} ms per scan\n",
                                 r["threads"].get<int>(), r["median_ms"].get<double>(), r["p95_ms"].get<double>());
      std::cout << fmt::format("end vs direct GICP registration: {:.3f} m, {:.3f} deg\n",
                               j["end_vs_direct_m"].get<double>(), j["end_vs_direct_deg"].get<double>());
    }
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_odometry: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
