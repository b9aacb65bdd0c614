// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit experiment localmap` (the local-NDT survey): odometry over a long simulated drive on
// bounded local NDT maps. The same scans go to D2D-NDT odometry on a sliding window, on keyframe
// submaps and on a growing map (the unbounded reference), and to our KISS-ICP; all drop the
// labelled transient classes, and all get the car's motion over the first two scans from outside
// (a GNSS velocity: the simulated car is already at speed). With --imu gyro (default) the
// simulated gyro gives every variant its rotation prediction, as the georeferencing does. Per
// variant: drift, relative error per 100 m, peak and final local-map memory and the time per scan.
// memory.csv holds the memory of every variant scan by scan; trajectories/ every variant's poses
// (TUM, world frame) and the truth.
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "experiments.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localmap/local_odometry.hpp"
#include "ndtkit/odometry/kiss_icp.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/gnss.hpp"
#include "ndtkit/sim/scenario.hpp"
#include "shared.hpp"

namespace ndtkit::experiments {
using namespace ndtkit::app;  // NOLINT: the shared app helpers
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

struct Variant {
  std::string name;
  std::unique_ptr<localmap::LocalNdtOdometry> ndt;  // null: KISS-ICP
  std::unique_ptr<odometry::KissIcp> icp;
  io::Trajectory est;
  std::vector<double> ms;
  std::vector<std::size_t> memory;
};

/// Heap bytes of KISS-ICP's local map: per voxel a block of max_points float points, its key,
/// count, stamp and about 16 bytes of hash table.
std::size_t kiss_memory(const odometry::KissIcp& icp) {
  const std::size_t per_voxel =
      static_cast<std::size_t>(icp.config().max_points_per_voxel) * sizeof(Eigen::Vector3f) + 8 +
      1 + 4 + 16;
  return icp.local_map().num_voxels() * per_voxel;
}

}  // namespace

Outcome run_localmap(const LocalMapOptions& o) {
  const auto t_all = Clock::now();
  const config::Config cfg = load(o.common);
  const int threads = std::max(1, cfg.registration.num_threads);
  const fs::path out = o.out;
  fs::create_directories(out);
  sim::Scenario sc = sim::load_scenario(o.scenario);
  sc.lidar = sim::LidarModel::by_name(o.lidar);
  sc.lidar.columns = o.columns;
  sc.drives.resize(1);
  sc.drives[0].duration_s = o.duration;
  if (o.clear_weather) sc.drives[0].weather = {};
  sc.validate();
  const sim::DriveSimulator drive(sc, 0);
  // The drive's gyro (sim::simulate_imu: white noise and bias walk of the scenario's ImuSpec).
  const std::vector<io::ImuSample> imu =
      o.imu == "gyro"
          ? sim::simulate_imu(
                sc.imu, o.duration, [&](double t) { return drive.pose(t); }, sc.seed + 17)
          : std::vector<io::ImuSample>{};

  std::vector<Variant> variants;
  const auto add_ndt = [&](const std::string& name, localmap::LocalMapKind kind,
                           std::size_t window) {
    localmap::LocalOdometryConfig c = config::local_odometry_config(cfg);
    c.kind = kind;
    c.window.window_scans = window;
    c.period_s = sc.lidar.period_s();
    c.registration.num_threads = 1;
    Variant v;
    v.name = name;
    v.ndt = std::make_unique<localmap::LocalNdtOdometry>(c);
    variants.push_back(std::move(v));
  };
  add_ndt("ndt_sliding_window", localmap::LocalMapKind::sliding_window,
          cfg.localmap.window.window_scans);
  add_ndt("ndt_keyframes", localmap::LocalMapKind::keyframes, cfg.localmap.window.window_scans);
  add_ndt("ndt_growing", localmap::LocalMapKind::sliding_window, 0);
  {
    odometry::KissIcpConfig kc = cfg.georef.odometry;
    kc.sweep_period_s = sc.lidar.period_s();
    Variant v;
    v.name = "kiss_icp";
    v.icp = std::make_unique<odometry::KissIcp>(kc);
    variants.push_back(std::move(v));
  }

  io::Trajectory truth;
  std::vector<double> travelled{0.0};
  const std::size_t batch = 4 * static_cast<std::size_t>(threads);
  tbb::task_arena arena(threads);
  double sim_s = 0.0;
  for (std::size_t k0 = 0; k0 < drive.size(); k0 += batch) {
    const std::size_t n = std::min(batch, drive.size() - k0);
    std::vector<sim::SimScan> scans(n);
    const auto ts = Clock::now();
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) { scans[i] = drive.scan(k0 + i); });
    });
    sim_s += seconds_since(ts);
    for (std::size_t i = 0; i < n; ++i) {
      sim::SimScan& s = scans[i];
      const double stamp = s.t0;
      if (!truth.poses.empty()) {
        travelled.push_back(
            travelled.back() +
            (s.T_world_lidar.translation() - truth.poses.back().translation()).norm());
      }
      truth.stamps.push_back(stamp);
      truth.poses.push_back(s.T_world_lidar);
      const std::size_t k = k0 + i;
      const double period = sc.lidar.period_s();
      // The first two scans get the true motion (a GNSS velocity: the car is already at speed).
      std::optional<Eigen::Isometry3d> start;
      if (k < 2) start = drive.pose(0.0).inverse() * drive.pose(period);
      const io::GyroMotion gyro =
          imu.empty() ? io::GyroMotion{} : io::gyro_motion(imu, stamp - period, stamp, period);
      // Each variant runs alone, so its timing is not shared with another.
      for (Variant& v : variants) {
        const auto t0 = Clock::now();
        Eigen::Isometry3d T;
        std::size_t mem = 0;
        if (v.ndt) {
          std::optional<Eigen::Isometry3d> prior = start, sweep;
          if (!prior && !imu.empty()) {
            prior = gyro.prev_curr(v.ndt->prediction());
            sweep = gyro.sweep(v.ndt->prediction());  // this sweep's turn
          }
          const localmap::LocalOdometryStep st = v.ndt->step(s.cloud, prior, sweep);
          T = st.T_map_lidar;
          mem = st.memory_bytes;
        } else {
          std::optional<odometry::MotionPrior> mp;
          if (start) {
            mp.emplace();
            mp->T_prev_curr = *start;
            mp->T_start_end = *start;
          } else if (!imu.empty()) {
            mp = odometry::gyro_prior(v.icp->prediction(), gyro.R_prev_curr, gyro.R_sweep);
          }
          T = v.icp->register_frame(s.cloud, mp).T_odom_lidar;
        }
        v.ms.push_back(1e3 * seconds_since(t0));
        if (!v.ndt) mem = kiss_memory(*v.icp);
        v.est.stamps.push_back(stamp);
        v.est.poses.push_back(truth.poses.front() * T);
        v.memory.push_back(mem);
      }
    }
    if ((k0 / batch) % 25 == 0) {
      spdlog::info("[localmap] {}/{} scans, {:.0f} m", k0 + n, drive.size(), travelled.back());
    }
  }

  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream csv;
  csv << "scan,travelled_m";
  for (const Variant& v : variants) csv << "," << v.name << "_bytes";
  csv << "\n";
  for (std::size_t i = 0; i < truth.poses.size(); ++i) {
    csv << i << "," << travelled[i];
    for (const Variant& v : variants) csv << "," << v.memory[i];
    csv << "\n";
  }
  for (const Variant& v : variants) {
    const eval::PosePairs pairs = eval::matched(truth, v.est, 0.01);
    const eval::ErrorStats ape = eval::statistics(eval::ape_translation(pairs));
    const eval::ErrorStats rpe = eval::statistics(eval::rpe_translation(pairs, 100.0));
    const double final_err =
        (pairs.ref.back().translation() - pairs.est.back().translation()).norm();
    const std::size_t peak = *std::max_element(v.memory.begin(), v.memory.end());
    // Memory after the first 20 % of the drive: bounded maps should not grow past it.
    const std::size_t early =
        *std::max_element(v.memory.begin(), v.memory.begin() + v.memory.size() / 5 + 1);
    rows.push_back({{"variant", v.name},
                    {"ape_rmse_m", ape.rmse},
                    {"ape_max_m", ape.max},
                    {"rpe_100m_mean_m", rpe.mean},
                    {"rpe_100m_pct", rpe.mean},  // per 100 m: metres equal percent
                    {"final_error_m", final_err},
                    {"final_drift_pct", 100.0 * final_err / std::max(1.0, travelled.back())},
                    {"peak_memory_bytes", peak},
                    {"memory_after_20pct_bytes", early},
                    {"final_memory_bytes", v.memory.back()},
                    {"median_ms", eval::percentile(v.ms, 0.5)},
                    {"p95_ms", eval::percentile(v.ms, 0.95)}});
    spdlog::info(
        "[{}] APE {:.2f} m (max {:.2f}), RPE {:.2f} %/100 m, drift {:.2f} %, memory peak {:.1f} MB "
        "(after 20 % {:.1f} MB, final {:.1f} MB), {:.1f} ms/scan",
        v.name, ape.rmse, ape.max, rpe.mean, 100.0 * final_err / std::max(1.0, travelled.back()),
        peak / 1e6, early / 1e6, v.memory.back() / 1e6, eval::percentile(v.ms, 0.5));
  }
  io::write_file_atomic(out / "memory.csv", csv.str());
  fs::create_directories(out / "trajectories");
  io::write_tum(out / "trajectories" / "truth.tum", truth);
  for (const Variant& v : variants) io::write_tum(out / "trajectories" / (v.name + ".tum"), v.est);
  const nlohmann::json result{{"experiment", "localmap"},
                              {"scenario", sc.name},
                              {"lidar", o.lidar},
                              {"columns", o.columns},
                              {"imu", o.imu},
                              {"scans", truth.poses.size()},
                              {"travelled_m", travelled.back()},
                              {"window_scans", cfg.localmap.window.window_scans},
                              {"keyframe_distance_m", cfg.localmap.keyframes.keyframe_distance_m},
                              {"active_radius_m", cfg.localmap.keyframes.active_radius_m},
                              {"rows", rows},
                              {"simulation_s", sim_s},
                              {"time_s", seconds_since(t_all)}};
  write_results(out, result, cfg);
  return {result, ""};
}

}  // namespace ndtkit::experiments
