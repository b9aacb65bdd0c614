// SPDX-License-Identifier: BSD-3-Clause
// A simulated road scenario: route, road layout, object densities, hard stretches, lidar, GNSS and
// the drives (each with its own weather and scene changes). Loaded from YAML (config/scenarios/).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/route.hpp"

namespace ndtkit::sim {

struct RoadLayout {
  int lanes_per_direction = 2;
  double lane_width_m = 3.5;
  double shoulder_m = 2.0;
  double parking_m = 0.0;   ///< parking lane beyond the shoulder (suburban), 0 = none
  double sidewalk_m = 0.0;  ///< sidewalk beyond the parking lane, 0 = none
  double half_width_m() const { return lanes_per_direction * lane_width_m; }
};

/// Object densities per 100 m of road side; booleans and fractions of the route length.
struct ObjectDensities {
  double buildings = 0.0;
  double poles = 2.0;
  double sign_posts = 1.0;
  double trees = 2.0;
  double bushes = 2.0;
  double parked_cars = 0.0;
  int moving_cars = 4;
  int pedestrians = 0;
  bool guard_rails = true;
  double noise_barrier_fraction = 0.3;  ///< of the route, in pieces
  double fence_fraction = 0.3;
};

/// Stretches as [begin, end) fractions of the route length; empty = none.
struct HardStretches {
  std::vector<double> open = {0.05, 0.2};     ///< only road, terrain and guard rails
  std::vector<double> tunnel = {0.55, 0.62};  ///< walls and a ceiling, no GNSS
};

struct SceneChanges {
  bool parked_cars_moved = false;
  double vegetation_scale = 1.0;  ///< canopies and bushes grown (> 1) or cut (< 1)
  int structures_added = 0;       ///< buildings / barriers present only in this drive
  int structures_removed = 0;     ///< of the base scene's, absent in this drive
  bool moving_actors = true;      ///< false: no moving cars or pedestrians (a static survey)
  int scene_of = -1;              ///< >= 0: the static scene (and changes) of that drive index
  std::uint32_t actor_seed = 0;   ///< 0: actors drawn per drive; N: the shared actor draw N
};

struct DriveSpec {
  std::string name = "drive1";
  DriveProfile profile;
  double duration_s = 10.0;
  Weather weather;
  SceneChanges changes;
};

struct GnssSpec {
  double ppk_rate_hz = 10.0, ppk_sigma_m = 0.02, ppk_bias_walk_m_per_sqrt_s = 0.002;
  double online_rate_hz = 5.0, online_sigma_m = 0.3, online_bias_walk_m_per_sqrt_s = 0.05;
  double online_jump_rate_per_s = 0.02, online_jump_m = 2.0, online_jump_duration_s = 3.0;
  double online_outage_rate_per_s = 0.01, online_outage_duration_s = 2.0;
};

struct ImuSpec {
  double rate_hz = 100.0;
  double accel_sigma = 0.02;        ///< m/s^2 per sample
  double gyro_sigma = 0.001;        ///< rad/s per sample
  double accel_bias_walk = 0.001;   ///< m/s^2 per sqrt(s)
  double gyro_bias_walk = 0.00005;  ///< rad/s per sqrt(s)
};

struct Scenario {
  std::string name = "highway";
  std::uint32_t seed = 1;
  std::string route_type = "stadium";  ///< stadium | block
  double route_a_m = 300.0, route_b_m = 0.0, route_radius_m = 100.0;
  RoadLayout road;
  ObjectDensities objects;
  HardStretches stretches;
  LidarModel lidar = LidarModel::vls128();
  GnssSpec gnss;
  ImuSpec imu;
  std::vector<DriveSpec> drives;

  Route route() const;
  void validate() const;  ///< throws ConfigError naming the field
};

/// Reads a scenario YAML; unknown keys and bad values are ConfigErrors naming the key.
Scenario load_scenario(const std::filesystem::path& path);

}  // namespace ndtkit::sim
