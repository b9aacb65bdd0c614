// SPDX-License-Identifier: BSD-3-Clause
// Spinning lidar models (beam tables), weather effects and the sweep simulation with per-point
// timestamps and motion distortion from the continuous trajectory.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::sim {

class Raycaster;
struct World;

struct LidarModel {
  std::string name = "vls128";
  std::vector<double> elevations_deg;  ///< one per channel (ring index = position)
  int columns = 1800;                  ///< azimuth steps per revolution
  double rate_hz = 10.0;
  double max_range_m = 200.0;
  double min_range_m = 1.0;
  double range_noise_m = 0.02;  ///< Gaussian sigma
  /// 128 channels, -25..+15 deg, dense near the horizon, 0.2 deg azimuth (VLS-128-like).
  static LidarModel vls128();
  /// 64 channels, +2..-24.9 deg in two blocks, 0.1728 deg azimuth (HDL-64E-like).
  static LidarModel hdl64();
  static LidarModel by_name(const std::string& name);
  double period_s() const { return 1.0 / rate_hz; }
};

/// Strengths in [0, 1]; the physical parameters they map to are documented per field.
struct Weather {
  double snow = 0.0;      ///< flakes: hit rate 0.005 * snow per metre (500 flakes/m^3 of 1e-5 m^2)
  double rain = 0.0;      ///< drops: hit rate 0.002 * rain per metre
  double fog = 0.0;       ///< extinction 0.03 * fog per metre (two-way loss exp(-2 a r))
  double wet_road = 0.0;  ///< ground returns lost beyond 85 - 35 * wet_road deg incidence
  double precipitation_max_range_m = 25.0;  ///< particles further away return too little light
  double particle_rate_per_m() const { return 0.005 * snow + 0.002 * rain; }
};

/// What a weather effect did to one sweep (for tests and reports).
struct SweepStats {
  std::size_t rays = 0, surface_hits = 0, particle_returns = 0, fog_drops = 0, wet_drops = 0;
};

/// Pose of the sensor at absolute time t: T_world_lidar.
using PoseFn = std::function<Eigen::Isometry3d(double)>;

/// One sweep starting at t0: column j fires at t0 + j / (columns * rate). Each point is expressed
/// in the sensor frame at its own firing time (raw, motion-distorted) with `time` = firing time -
/// t0. Rays are cast against `static_world` and `dynamic_world` (nullptr = none).
PointCloud simulate_sweep(const Raycaster& static_rc, const World& static_world,
                          const Raycaster* dynamic_rc, const World* dynamic_world,
                          const PoseFn& T_world_lidar, double t0, const LidarModel& lidar,
                          const Weather& weather, std::mt19937_64& rng,
                          SweepStats* stats = nullptr);

}  // namespace ndtkit::sim
