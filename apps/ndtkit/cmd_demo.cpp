// SPDX-License-Identifier: BSD-3-Clause
// The built-in demonstration: a simulated road scene, an NDT map from every other scan of one
// drive, and scan-to-map positioning of the scans in between with P2D and D2D from perturbed
// starts. Scans are motion-compensated (simulated at a fixed pose) so the figures show the
// registration alone.
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"

namespace ndtkit::app {
namespace {

struct DemoOptions {
  CommonOptions common;
  std::string out = "out/demo", scenario = NDTKIT_SCENARIO_DIR "/suburban.yaml";
  std::uint32_t seed = 1;
  int scans = 41;
  double spacing_s = 0.2, perturb_m = 0.5, perturb_deg = 3.0;
};

struct MethodStats {
  std::string name;
  double source_cell_m = 0.0;
  eval::PosePairs poses;  ///< truth and estimate per positioned scan
  std::vector<double> time_ms;
};

/// One results row: ROADVIEW D5.7 Eq. 2-7 from the evaluation module, plus the median time.
nlohmann::json summarise(const MethodStats& m) {
  const eval::PositioningReport r = eval::evaluate_positioning(m.poses);
  std::vector<double> t = m.time_ms;
  std::sort(t.begin(), t.end());
  return {{"method", m.name},
          {"source_cell_m", m.source_cell_m},
          {"scans", r.scans},
          {"success_pct", r.success_pct},
          {"ate_pos_m", r.ate_pos_m},
          {"ate_rot_deg", r.ate_rot_deg},
          {"ate_pos_success_m", r.ate_pos_success_m},
          {"ate_rot_success_deg", r.ate_rot_success_deg},
          {"median_time_ms", t.empty() ? 0.0 : t[t.size() / 2]}};
}

void run(const DemoOptions& o) {
  config::Config cfg = load(o.common);
  std::filesystem::create_directories(o.out);
  sim::Scenario sc = sim::load_scenario(o.scenario);
  sc.seed = o.seed;
  const sim::World world = sim::generate_static_world(sc, 0);
  const sim::Raycaster rc(world);
  const sim::Route route = sc.route();
  spdlog::info("simulating {} scans of a {}-channel lidar in '{}' (seed {})", o.scans,
               sc.lidar.elevations_deg.size(), sc.name, o.seed);
  std::vector<Eigen::Isometry3d> T_world_lidar;
  map::NdtMap world_map(cfg.map, "world");
  std::vector<PointCloud> scans(o.scans);
  for (int i = 0; i < o.scans; ++i) {
    T_world_lidar.push_back(sim::vehicle_pose(route, sc.drives[0].profile, i * o.spacing_s));
    std::mt19937_64 rng(sim::stream_seed(o.seed, 900 + i));
    const Eigen::Isometry3d T = T_world_lidar.back();
    scans[i] = sim::simulate_sweep(
        rc, world, nullptr, nullptr, [&](double) { return T; }, 0.0, sc.lidar, sim::Weather{}, rng);
    if (i % 2 == 0) world_map.insert(scans[i], T);
  }
  const std::string map_path = o.out + "/map.ndtmap";
  map::save_ndt_map(map_path, world_map, cfg.map_file);
  const map::MapFileInfo info = map::read_map_file(map_path).info;
  spdlog::info("map from the even scans: {} cells, {} B -> {}", info.cells, info.file_bytes,
               map_path);
  const registration::NdtTarget target = registration::make_target(map::load_ndt_map(map_path));
  std::vector<MethodStats> methods = {{"p2d", 0.0, {}, {}},
                                      {"d2d", cfg.source.cell_size_m, {}, {}}};
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int i = 1; i < o.scans; i += 2) {
    const Eigen::Vector3d dt(g(rng), g(rng), 0.2 * g(rng)), dr(0.1 * g(rng), 0.1 * g(rng), g(rng));
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();  // error in the lidar frame
    delta.linear() = lie::so3_exp(dr.normalized() * lie::rad(o.perturb_deg));
    delta.translation() = dt.normalized() * o.perturb_m;
    const Eigen::Isometry3d init = T_world_lidar[i] * delta;
    for (MethodStats& m : methods) {
      const auto r =
          m.name == "p2d"
              ? registration::align_p2d(target,
                                        registration::prepare_p2d_source(scans[i], cfg.source),
                                        init, cfg.registration)
              : registration::align_d2d(
                    target, registration::prepare_d2d_source(scans[i], cfg.source, cfg.map), init,
                    cfg.registration);
      m.poses.ref.push_back(T_world_lidar[i]);
      m.poses.est.push_back(r.T_target_source);
      m.time_ms.push_back(r.time_ms);
    }
  }
  nlohmann::json rows = nlohmann::json::array();
  std::cout << "| method | source cell (m) | scans | success % | ATE pos (m) | ATE rot (deg) | "
               "median ms |\n|---|---|---|---|---|---|---|\n";
  for (const MethodStats& m : methods) {
    nlohmann::json row = summarise(m);
    row["map_type"] = "ndt";
    row["map_bytes"] = info.file_bytes;
    std::cout << fmt::format("| {} | {} | {} | {:.1f} | {:.4f} | {:.4f} | {:.2f} |\n", m.name,
                             m.source_cell_m, row["scans"].get<int>(),
                             row["success_pct"].get<double>(), row["ate_pos_m"].get<double>(),
                             row["ate_rot_deg"].get<double>(), row["median_time_ms"].get<double>());
    rows.push_back(row);
  }
  const nlohmann::json out{
      {"scenario", sc.name}, {"map", map_path}, {"map_cells", info.cells}, {"rows", rows}};
  io::write_file_atomic(o.out + "/results.json", out.dump(2) + "\n");
  spdlog::info("results: {}/results.json", o.out);
  if (o.common.json) std::cout << out.dump(2) << "\n";
}

}  // namespace

void register_demo(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand("demo", "simulated road: build a map, position scans on it");
  cmd->add_option("--out", o->out, "output directory")->check(output_dir());
  cmd->add_option("--scenario", o->scenario, "scenario YAML");
  cmd->add_option("--seed", o->seed, "scene seed");
  cmd->add_option("--scans", o->scans, "number of simulated scans (>= 2)")
      ->check(CLI::Range(2, 100000));
  cmd->add_option("--spacing", o->spacing_s, "seconds of driving between scans");
  cmd->add_option("--perturb-m", o->perturb_m, "initial position error, m");
  cmd->add_option("--perturb-deg", o->perturb_deg, "initial rotation error, deg");
  add_common(*cmd, o->common);
  cmd->callback([o] { run(*o); });
}

}  // namespace ndtkit::app
