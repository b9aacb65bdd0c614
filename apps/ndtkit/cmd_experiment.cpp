// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit experiment ...`: the flags of the papers' experiments (experiments/experiments.hpp).
#include <iostream>

#include "common.hpp"
#include "experiments.hpp"

namespace ndtkit::app {
namespace {

using namespace experiments;  // NOLINT: the experiments' options and runs

/// The options with the scenario name looked up (resolve_scenario).
template <typename Options>
Options resolved(Options o) {
  o.scenario = resolve_scenario(o.scenario).string();
  return o;
}

/// Prints results.json with --json, else the experiment's summary.
void finish(const Outcome& r, const CommonOptions& o) {
  if (o.json) {
    std::cout << r.results.dump(2) << "\n";
  } else {
    std::cout << r.summary;
  }
}

}  // namespace

void register_experiment(CLI::App& app) {
  auto* exp = app.add_subcommand("experiment", "seed experiments end to end");
  exp->require_subcommand(1);
  auto o = std::make_shared<experiments::PositioningOptions>();
  auto* pos = exp->add_subcommand(
      "positioning",
      "ROADVIEW D5.7's positioning experiment: maps from drive 1, D2D positioning of drive 2");
  pos->add_option("--scenario", o->scenario,
                  "highway, suburban or a scenario YAML (default suburban)");
  pos->add_option("--seed", o->seed, "scene seed (default: the scenario's)")
      ->each([o](const std::string&) { o->seed_given = true; });
  pos->add_option("--duration", o->duration,
                  "seconds of each drive (0 = the scenario's; default 20)");
  pos->add_option("--weather", o->weather, "scenario (its weather) or clear")
      ->check(CLI::IsMember({"scenario", "clear"}));
  pos->add_option("--map-poses", o->map_poses,
                  "simulated map drive's poses for the maps: georef (ndtkit georef with PPK GNSS, "
                  "default) or truth")
      ->check(CLI::IsMember({"georef", "truth"}));
  pos->add_option("--sequence", o->sequence,
                  "KITTI mode: map from the even scans of this sequence, position the odd ones");
  pos->add_option("--source-cells", o->source_cells, "D2D source cell sizes, m (default 1 2 4)");
  pos->add_option(
      "--init-perturb", o->init_perturb,
      "start error \"x y z roll pitch yaw\" (default 0.5 0.3 0 0 0 2 sim, 1 0 0 0 0 5 KITTI)");
  pos->add_option("--out", o->out, "output directory")->required()->check(output_dir());
  add_common(*pos, o->common);
  pos->callback([o] { finish(run_positioning(resolved(*o)), o->common); });
  register_experiment_update(*exp);
  register_experiment_occupancy(*exp);
  register_experiment_localmap(*exp);
}

void register_experiment_update(CLI::App& exp) {
  auto o = std::make_shared<experiments::UpdateOptions>();
  auto* cmd = exp.add_subcommand(
      "update",
      "map update: drive 1's map updated with drive 2, checked against the true scenes, "
      "positioning drive 3 on both");
  cmd->add_option("--scenario", o->scenario,
                  "scenario with three drives (default suburban_update)");
  cmd->add_option("--data", o->data,
                  "use these simulated drives (from `ndtkit sim`) instead of simulating");
  cmd->add_option("--duration", o->duration, "seconds of each drive (0 = the scenario's)");
  cmd->add_option("--source-cell", o->source_cell,
                  "D2D source cell for positioning, m (default 2)");
  cmd->add_option("--out", o->out, "output directory")->required()->check(output_dir());
  add_common(*cmd, o->common);
  cmd->callback([o] { finish(run_update(resolved(*o)), o->common); });
}

void register_experiment_occupancy(CLI::App& exp) {
  auto o = std::make_shared<experiments::OccupancyOptions>();
  auto* cmd = exp.add_subcommand(
      "occupancy",
      "Saarinen et al. (IROS 2013) §V outdoors: NDT-OM consistency (Eq. 9, 11) over "
      "clamping and M, mapping and tracking");
  cmd->add_option("--scenario", o->scenario,
                  "scenario whose drive 2 holds the scene changes (default suburban)");
  cmd->add_option("--duration", o->duration, "seconds per lap (default 20)");
  cmd->add_option("--stride", o->stride, "insert every K-th scan (default 2)")
      ->check(CLI::PositiveNumber);
  add_lidar_options(*cmd, o->lidar, o->columns);
  cmd->add_option("--resolution", o->resolution, "NDT-OM voxel, m (default 0.4)");
  cmd->add_option("--clamps", o->clamps, "clamping limits (default 10 50 250 1250 6250)");
  cmd->add_option("--caps", o->caps, "values of M (default 100 1000 10000 100000)");
  cmd->add_option("--out", o->out, "output directory")->required()->check(output_dir());
  add_common(*cmd, o->common);
  cmd->callback([o] { finish(run_occupancy(resolved(*o)), o->common); });
}

void register_experiment_localmap(CLI::App& exp) {
  auto o = std::make_shared<experiments::LocalMapOptions>();
  auto* cmd = exp.add_subcommand(
      "localmap",
      "the local-NDT survey: D2D odometry on sliding-window / keyframe local maps "
      "over a long drive, memory and drift");
  cmd->add_option("--scenario", o->scenario, "scenario whose drive 1 is driven (default highway)");
  cmd->add_option("--duration", o->duration,
                  "drive length, s (default 120: 2.4 laps of the highway)");
  add_lidar_options(*cmd, o->lidar, o->columns);
  cmd->add_option("--imu", o->imu,
                  "gyro: rotation prediction and deskew from the simulated gyro; none")
      ->check(CLI::IsMember({"gyro", "none"}));
  cmd->add_flag("--clear-weather", o->clear_weather, "drive without the scenario's weather");
  cmd->add_option("--out", o->out, "output directory")->required()->check(output_dir());
  add_common(*cmd, o->common);
  cmd->callback([o] { finish(run_localmap(resolved(*o)), o->common); });
}

}  // namespace ndtkit::app
