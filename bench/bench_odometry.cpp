// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_odometry: time per scan of the KISS-ICP-style odometry (odometry/kiss_icp.hpp) at
// 1 and 2 threads on scans held in memory (file reading excluded), and its end-to-end accuracy:
// the last scan's pose against a direct registration of the last scan to the first by PCL's GICP
// (the peer, started from the ground truth), run in the same process, and how far the last pose
// moves when only the order of each scan's points changes (--orders N).
//   ndtkit_bench_odometry --sequence DIR [--repeat N] [--orders N] [--json]
#include <fmt/format.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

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

/// The scan with its points in a shuffled order (the same points; seeded, deterministic).
PointCloud shuffled(const PointCloud& scan, std::mt19937& rng) {
  std::vector<std::size_t> idx(scan.size());
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  std::shuffle(idx.begin(), idx.end(), rng);
  PointCloud out;
  out.frame = scan.frame;
  out.reserve(scan.size(), scan.has_labels(), scan.has_time(), scan.has_ring());
  for (const std::size_t i : idx) out.push_back_from(scan, i);
  return out;
}

/// How far `T_est` is from `T_ref`, per axis of the reference's frame: translation (m) and
/// rotation vector (deg) of T_ref^-1 T_est.
nlohmann::json per_axis(const Eigen::Isometry3d& T_ref, const Eigen::Isometry3d& T_est) {
  const Eigen::Isometry3d d = T_ref.inverse() * T_est;
  const Eigen::Vector3d t = d.translation(), r = lie::so3_log(d.linear()) * lie::deg(1.0);
  return {{"xyz_m", {t.x(), t.y(), t.z()}}, {"rotvec_deg", {r.x(), r.y(), r.z()}}};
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
  app.add_option("--vertical-correction", vcorr,
                 "odometry.vertical_correction_deg for every run, deg");
  int orders = 0;
  app.add_option("--orders", orders,
                 "extra odometry runs, each on the scans with their points shuffled (seeds 1..N): "
                 "the spread of the last pose against the references")
      ->check(CLI::NonNegativeNumber);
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
      rows.push_back({{"threads", threads},
                      {"median_ms", eval::percentile(total, 0.5)},
                      {"p95_ms", eval::percentile(total, 0.95)},
                      {"preprocess_median_ms", eval::percentile(pre, 0.5)},
                      {"registration_median_ms", eval::percentile(reg, 0.5)}});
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
    gicp.setMaximumIterations(100);
    gicp.setTransformationEpsilon(1e-8);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    Eigen::Matrix4f guess = Eigen::Matrix4f::Identity();
    if (seq.has_poses()) guess = seq.T_lidar0_lidar(seq.size() - 1).matrix().cast<float>();
    // Two stages: 2 m correspondences bring it in from the ground truth's 1.2 m error, then
    // 0.5 m. With 2 m alone it ended 4-5 cm longer than point-to-plane ICP, PCL's NDT and the
    // dense ICP below, whose travel spans 3 cm (docs/BENCHMARK.md).
    for (const double d : {2.0, 0.5}) {
      gicp.setMaxCorrespondenceDistance(d);
      gicp.align(aligned, guess);
      guess = gicp.getFinalTransformation();
    }
    const double gicp_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    Eigen::Isometry3d direct(gicp.getFinalTransformation().cast<double>());
    const Eigen::Isometry3d diff = direct.inverse() * last;
    // A second direct reference: robust point-to-point ICP of the dense scans (0.2 m source,
    // 0.3 m voxels of up to 50 points), thresholds 0.5, 0.2 then 0.1 m, from the GICP result.
    odometry::VoxelHashMap dense(0.3, 50);
    dense.add(odometry::preprocess(scans.front(), dc, {}, 0.05));
    const auto src = odometry::preprocess(scans.back(), dc, {}, 0.2);
    Eigen::Isometry3d icp = direct;
    for (const double sigma : {0.5, 0.2, 0.1})
      icp = odometry::align_points(src, dense, icp, sigma, dc).T;
    const Eigen::Isometry3d diff_icp = icp.inverse() * last;
    const Eigen::Isometry3d refs = icp.inverse() * direct;
    // The same odometry on the same points in other orders: the first point per voxel that
    // both downsamplings keep changes, and so does the last pose.
    nlohmann::json order_rows = nlohmann::json::array();
    double order_max_m = 0.0, order_max_deg = 0.0;
    for (int seed = 1; seed <= orders; ++seed) {
      std::mt19937 rng(static_cast<std::uint32_t>(seed));
      odometry::KissIcpConfig cfg = base;
      cfg.num_threads = 2;
      if (vcorr != 0.0) cfg.vertical_correction_deg = vcorr;
      odometry::KissIcp odo(cfg);
      for (const auto& s : scans) odo.register_frame(shuffled(s, rng));
      const Eigen::Isometry3d e = odo.poses().back();
      const Eigen::Isometry3d d_icp = icp.inverse() * e, d_gicp = direct.inverse() * e,
                              d_base = last.inverse() * e;
      order_max_m = std::max(order_max_m, d_base.translation().norm());
      order_max_deg = std::max(order_max_deg, lie::deg(lie::rotation_angle(d_base.linear())));
      order_rows.push_back(
          {{"seed", seed},
           {"end_travel_m", e.translation().norm()},
           {"end_vs_direct_icp_m", d_icp.translation().norm()},
           {"end_vs_direct_icp_deg", lie::deg(lie::rotation_angle(d_icp.linear()))},
           {"end_vs_direct_icp_axes", per_axis(icp, e)},
           {"end_vs_direct_m", d_gicp.translation().norm()},
           {"end_vs_direct_deg", lie::deg(lie::rotation_angle(d_gicp.linear()))}});
    }
    const nlohmann::json j{
        {"sequence", sequence},
        {"scans", scans.size()},
        {"point_orders", order_rows},
        {"point_order_max_shift_m", order_max_m},
        {"point_order_max_shift_deg", order_max_deg},
        {"mean_points_per_scan", points / std::max<std::size_t>(1, scans.size())},
        {"rows", rows},
        {"end_travel_m", last.translation().norm()},
        {"direct_travel_m", direct.translation().norm()},
        {"T_direct",
         [&] {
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
        {"end_vs_direct_icp_axes", per_axis(icp, last)},
        {"gicp_vs_icp_m", refs.translation().norm()},
        {"gicp_vs_icp_deg", lie::deg(lie::rotation_angle(refs.linear()))},
        {"pcl_gicp_direct_ms", gicp_ms}};
    if (json) {
      std::cout << j.dump(2) << "\n";
    } else {
      for (const auto& r : rows)
        std::cout << fmt::format("{} thread(s): median {:.2f} ms, p95 {:.2f} ms per scan\n",
                                 r["threads"].get<int>(), r["median_ms"].get<double>(),
                                 r["p95_ms"].get<double>());
      std::cout << fmt::format("end vs direct GICP registration: {:.3f} m, {:.3f} deg\n",
                               j["end_vs_direct_m"].get<double>(),
                               j["end_vs_direct_deg"].get<double>());
      std::cout << fmt::format("end vs direct dense ICP: {:.3f} m, {:.3f} deg\n",
                               j["end_vs_direct_icp_m"].get<double>(),
                               j["end_vs_direct_icp_deg"].get<double>());
      if (orders > 0)
        std::cout << fmt::format(
            "{} shuffled point orders move the last pose by up to {:.3f} m, {:.3f} deg\n", orders,
            order_max_m, order_max_deg);
    }
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_odometry: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
