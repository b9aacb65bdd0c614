// SPDX-License-Identifier: BSD-3-Clause
// The papers' experiments end to end, as `ndtkit experiment ...` runs them: each simulates (or
// reads) its drives, runs the library's pipelines on them and writes its figures to OUT (always
// OUT/results.json). Scenario fields hold a scenario file's path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app_common.hpp"

namespace ndtkit::experiments {

using app::CommonOptions;

/// What an experiment leaves besides its files: results.json's content, and what the command
/// prints without --json (may be empty).
struct Outcome {
  nlohmann::json results;
  std::string summary;
};

/// ROADVIEW D5.7's positioning experiment (§3.3, Tables 3 and 4).
struct PositioningOptions {
  CommonOptions common;
  std::string scenario = "suburban", out, sequence, weather = "scenario", init_perturb;
  std::string map_poses = "georef";  ///< simulated map drive: georef (PPK graph) or truth
  std::uint32_t seed = 0;
  bool seed_given = false;
  double duration = 20.0;
  std::vector<double> source_cells{1.0, 2.0, 4.0};
};

/// Map updating through an NDT occupancy map, checked against the simulator's true scenes.
struct UpdateOptions {
  CommonOptions common;
  std::string scenario = "suburban_update", data, out;
  double duration = 0.0;
  double source_cell = 2.0;
};

/// Saarinen et al. (IROS 2013) §V outdoors: NDT-OM consistency over clamping and M, tracking.
struct OccupancyOptions {
  CommonOptions common;
  std::string scenario = "suburban", out, lidar = "hdl64";
  double duration = 20.0, resolution = 0.4;
  int columns = 1024;
  std::size_t stride = 2;
  std::vector<double> clamps{10, 50, 250, 1250, 6250};
  std::vector<double> caps{100, 1000, 10000, 100000};
};

/// The local-NDT survey: D2D odometry on bounded local maps over a long drive.
struct LocalMapOptions {
  CommonOptions common;
  std::string scenario = "highway", out, lidar = "hdl64";
  double duration = 120.0;
  int columns = 1024;
  bool clear_weather = false;
  std::string imu = "gyro";
};

Outcome run_positioning(const PositioningOptions& o);
Outcome run_update(const UpdateOptions& o);
Outcome run_occupancy(const OccupancyOptions& o);
Outcome run_localmap(const LocalMapOptions& o);

}  // namespace ndtkit::experiments
