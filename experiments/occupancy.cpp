// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit experiment occupancy` (Saarinen et al. (IROS 2013) §V): the basement experiment outdoors.
// A ground-truth NDT-OM comes from a static survey of the simulated block (no traffic, clear
// weather). The dynamic sequence then drives three laps: the base scene with traffic, the changed
// scene (parked cars moved, vegetation grown, buildings built and demolished) with other traffic,
// and the base scene again, so that the final state equals the initial one as in the paper.
//   - Fig. 5: consistency with the ground truth (Eq. 9) for clamping limits 10..6250 and M;
//   - Fig. 6: the dynamic self-test (Eq. 11), every 3 m before inserting the scan;
//   - the same for the original NDT-OM (plain occupancy update, no cap);
//   - mapping and tracking (§V-B) on the dynamic sequence: D2D to the growing map, ATE.
// scripts/plot_ndtom.py draws the figures from results.json.
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>

#include "experiments.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/ndtom/consistency.hpp"
#include "ndtkit/ndtom/tracking.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/gnss.hpp"
#include "ndtkit/sim/scenario.hpp"
#include "shared.hpp"

namespace ndtkit::experiments {
using namespace ndtkit::app;  // NOLINT: the shared app helpers
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

struct Scan {
  PointCloud cloud;  // lidar frame, motion-distorted as recorded
  Eigen::Isometry3d T_map_lidar;
  double travelled_m = 0.0;
  double t0 = 0.0;                                  // sweep start in its drive, s
  const std::vector<io::ImuSample>* imu = nullptr;  // its drive's gyro
  bool lap_start = false;
};

std::vector<Scan> simulate(const sim::Scenario& sc, std::size_t drive, std::size_t stride,
                           int threads, const std::vector<io::ImuSample>* imu = nullptr) {
  const sim::DriveSimulator d(sc, drive);
  std::vector<std::size_t> ks;
  for (std::size_t k = 0; k < d.size(); k += stride) ks.push_back(k);
  std::vector<Scan> out(ks.size());
  tbb::task_arena arena(std::max(1, threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, ks.size(), [&](std::size_t i) {
      sim::SimScan s = d.scan(ks[i]);
      out[i] = {std::move(s.cloud), s.T_world_lidar, 0.0, s.t0, imu, i == 0};
    });
  });
  return out;
}

struct Result {
  double consistency = 0.0, self_test = 0.0, ms_per_scan = 0.0;
  std::size_t cells = 0, gaussians = 0;
};

Result run_config(const std::vector<Scan>& seq, const ndtom::NdtOmConfig& cfg,
                  const ndtom::NdtOmMap& gt) {
  ndtom::NdtOmMap m(cfg);
  Result r;
  double next_test = 0.0, self_sum = 0.0;
  std::size_t tests = 0;
  double ms = 0.0;
  for (const Scan& s : seq) {
    if (s.travelled_m >= next_test) {  // Eq. 11 before inserting, every 3 m
      self_sum += ndtom::scan_consistency(m, s.cloud, s.T_map_lidar);
      ++tests;
      next_test = s.travelled_m + 3.0;
    }
    const auto t0 = Clock::now();
    m.insert_scan(s.cloud, s.T_map_lidar);
    ms += 1e3 * seconds_since(t0);
  }
  r.consistency = ndtom::consistency_score(gt, m).score;
  r.self_test = tests > 0 ? self_sum / tests : 0.0;
  r.ms_per_scan = ms / std::max<std::size_t>(1, seq.size());
  r.cells = m.num_cells();
  r.gaussians = m.num_gaussians();
  return r;
}

}  // namespace

Outcome run_occupancy(const OccupancyOptions& o) {
  const auto t_all = Clock::now();
  config::Config cfg = load(o.common);
  const int threads = std::max(1, cfg.registration.num_threads);
  const fs::path out = o.out;
  fs::create_directories(out);
  sim::Scenario sc = sim::load_scenario(o.scenario);
  sc.lidar = sim::LidarModel::by_name(o.lidar);
  sc.lidar.columns = o.columns;
  if (sc.drives.size() < 2)
    throw InvalidArgument(o.scenario + ": needs a drive with scene changes as drive 2");
  // Drives: 0 static survey; 1 the changed scene (the scenario's drive 2 changes) with traffic;
  // 2 and 3 the base scene with two other traffic draws.
  sim::DriveSpec base = sc.drives[0];
  base.duration_s = o.duration;
  base.weather = sim::Weather{};
  sim::DriveSpec changed = sc.drives[1];
  changed.duration_s = o.duration;
  changed.weather = sim::Weather{};
  changed.profile = base.profile;
  changed.changes.actor_seed = 2;
  sc.drives = {base, changed, base, base};
  sc.drives[0].name = "static";
  sc.drives[0].changes = {};
  sc.drives[0].changes.moving_actors = false;
  sc.drives[2].name = "busy_before";
  sc.drives[2].changes = {};
  sc.drives[2].changes.actor_seed = 3;
  sc.drives[3].name = "busy_after";
  sc.drives[3].changes = {};
  sc.drives[3].changes.actor_seed = 4;
  sc.validate();

  auto t0 = Clock::now();
  const std::vector<Scan> survey = simulate(sc, 0, o.stride, threads);
  std::vector<Scan> dynamic;
  // Each lap's gyro (sim::simulate_imu), for the tracker's rotation prediction.
  std::vector<std::vector<io::ImuSample>> imus(sc.drives.size());
  for (const std::size_t d : {std::size_t{2}, std::size_t{1}, std::size_t{3}}) {
    const sim::DriveSimulator ds(sc, d);
    imus[d] = sim::simulate_imu(
        sc.imu, sc.drives[d].duration_s, [&](double t) { return ds.pose(t); }, sc.seed + d);
    auto part = simulate(sc, d, o.stride, threads, &imus[d]);
    dynamic.insert(dynamic.end(), std::make_move_iterator(part.begin()),
                   std::make_move_iterator(part.end()));
  }
  for (std::size_t i = 1; i < dynamic.size(); ++i) {
    const double step =
        (dynamic[i].T_map_lidar.translation() - dynamic[i - 1].T_map_lidar.translation()).norm();
    dynamic[i].travelled_m = dynamic[i - 1].travelled_m + (step < 5.0 ? step : 0.0);
  }
  std::size_t points = 0;
  for (const auto& s : dynamic) points += s.cloud.size();
  spdlog::info("[sim] {} survey + {} dynamic scans ({:.0f} points each), {:.1f} s", survey.size(),
               dynamic.size(), static_cast<double>(points) / dynamic.size(), seconds_since(t0));

  ndtom::NdtOmConfig gt_cfg = cfg.ndtom;
  gt_cfg.resolution_m = o.resolution;
  gt_cfg.clamp_logodds = 1250;
  gt_cfg.max_points = 1e4;
  ndtom::NdtOmMap gt(gt_cfg);
  for (const Scan& s : survey) gt.insert_scan(s.cloud, s.T_map_lidar);
  spdlog::info("[gt] {} cells, {} Gaussians", gt.num_cells(), gt.num_gaussians());

  struct Job {
    std::string model;
    double clamp, cap;
  };
  std::vector<Job> jobs;
  for (const double c : o.clamps) {
    jobs.push_back({"ndt-om", c, 1e9});
    for (const double m : o.caps) jobs.push_back({"ndt-omfg", c, m});
  }
  std::vector<Result> results(jobs.size());
  t0 = Clock::now();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t j) {
      ndtom::NdtOmConfig c = gt_cfg;
      c.clamp_logodds = jobs[j].clamp;
      c.max_points = jobs[j].cap;
      c.ndt_sensor_model = jobs[j].model == "ndt-omfg";
      results[j] = run_config(dynamic, c, gt);
    });
  });
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    rows.push_back(
        {{"model", jobs[j].model},
         {"clamp_logodds", jobs[j].clamp},
         {"max_points", jobs[j].cap >= 1e9 ? nlohmann::json(nullptr) : nlohmann::json(jobs[j].cap)},
         {"consistency", results[j].consistency},
         {"self_test", results[j].self_test},
         {"ms_per_scan", results[j].ms_per_scan},
         {"cells", results[j].cells},
         {"gaussians", results[j].gaussians}});
    spdlog::info("[{} clamp {} M {}] consistency {:.4f}, self-test {:.4f}", jobs[j].model,
                 jobs[j].clamp, jobs[j].cap, results[j].consistency, results[j].self_test);
  }
  spdlog::info("[maps] {} configurations, {:.1f} s", jobs.size(), seconds_since(t0));

  // Mapping and tracking (§V-B) with the default configuration.
  t0 = Clock::now();
  // The car is at speed from the first scan (its first motion is given, as a GNSS velocity
  // would), and each lap starts at the route's start again: the tracker is relocalised there (as
  // from GNSS). Elsewhere the gyro gives the rotation of the prediction.
  ndtom::TrackingConfig tc;
  tc.source = cfg.source;
  tc.registration = cfg.registration;
  tc.sweep_period_s = sc.lidar.period_s();
  tc.scan_interval_s = sc.lidar.period_s() * static_cast<double>(o.stride);
  ndtom::NdtOmTracker tracker(gt_cfg, tc, dynamic.front().T_map_lidar);
  io::Trajectory truth, est;
  std::vector<double> reg_ms, ins_ms;
  std::size_t rejected = 0;
  for (std::size_t i = 0; i < dynamic.size(); ++i) {
    const Scan& s = dynamic[i];
    std::optional<Eigen::Isometry3d> prior;
    const Eigen::Isometry3d step =
        s.T_map_lidar.inverse() * dynamic[std::min(i + 1, dynamic.size() - 1)].T_map_lidar;
    if (i < 2) {
      prior = step;
    } else {
      if (s.lap_start) tracker.relocalize(s.T_map_lidar * step.inverse());
      prior = tracker.prediction();
      prior->linear() = io::integrate_gyro(*s.imu, s.t0 - tc.scan_interval_s, s.t0);
    }
    const ndtom::TrackedScan t = tracker.track(s.cloud, prior);
    rejected += t.rejected;
    truth.stamps.push_back(static_cast<double>(i));
    truth.poses.push_back(dynamic[i].T_map_lidar);
    est.stamps.push_back(static_cast<double>(i));
    est.poses.push_back(t.T_map_lidar);
    if (i > 0) reg_ms.push_back(t.register_ms);
    ins_ms.push_back(t.update_ms);
  }
  const eval::PositioningReport pr = eval::evaluate_positioning(eval::matched(truth, est, 0.01));
  const nlohmann::json tracking{{"scans", dynamic.size()},
                                {"ate_pos_m", pr.ate_pos_m},
                                {"ate_rot_deg", pr.ate_rot_deg},
                                {"success_pct", pr.success_pct},
                                {"rejected", rejected},
                                {"register_median_ms", eval::percentile(reg_ms, 0.5)},
                                {"insert_median_ms", eval::percentile(ins_ms, 0.5)}};
  spdlog::info(
      "[tracking] {} scans: ATE {:.3f} m / {:.3f} deg, success {:.1f} %, register {:.1f} ms, "
      "insert {:.1f} ms ({:.1f} s)",
      dynamic.size(), pr.ate_pos_m, pr.ate_rot_deg, pr.success_pct, eval::percentile(reg_ms, 0.5),
      eval::percentile(ins_ms, 0.5), seconds_since(t0));

  const nlohmann::json result{{"experiment", "occupancy"},
                              {"scenario", sc.name},
                              {"lidar", o.lidar},
                              {"columns", o.columns},
                              {"resolution_m", o.resolution},
                              {"drive_s", o.duration},
                              {"stride", o.stride},
                              {"survey_scans", survey.size()},
                              {"dynamic_scans", dynamic.size()},
                              {"gt_cells", gt.num_cells()},
                              {"rows", rows},
                              {"tracking", tracking},
                              {"time_s", seconds_since(t_all)}};
  write_results(out, result, cfg);
  return {result, ""};
}

}  // namespace ndtkit::experiments
