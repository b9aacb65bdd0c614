// SPDX-License-Identifier: BSD-3-Clause
// A small analytic test world: planes, axis-aligned boxes and vertical cylinders, each with a
// SemanticKITTI class and an instance id, and a spinning lidar that intersects rays with them
// exactly. It gives tests and the demo known geometry and known transforms without any data.
// (The full simulated road world with Embree, weather and GNSS is a separate module.)
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::sim {

struct Plane {  ///< n . x = d, one-sided extent by a bounding box
  Eigen::Vector3d normal;
  double d = 0.0;
  Eigen::AlignedBox3d bounds;
  std::uint16_t semantic = 40;  // road
  std::uint16_t instance = 0;
};
struct Box {
  Eigen::AlignedBox3d box;
  std::uint16_t semantic = 50;  // building
  std::uint16_t instance = 0;
};
struct Cylinder {  ///< vertical, axis through (x, y), from z0 to z1
  Eigen::Vector2d axis;
  double radius = 0.1;
  double z0 = 0.0, z1 = 5.0;
  std::uint16_t semantic = 80;  // pole
  std::uint16_t instance = 0;
};

struct Scene {
  std::vector<Plane> planes;
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
};

struct Hit {
  double range = 0.0;
  std::uint32_t label = 0;  ///< packed semantic | instance << 16
};

/// Nearest intersection of the ray origin + t dir (t in (0, max_range]) with the scene.
std::optional<Hit> cast_ray(const Scene& scene, const Eigen::Vector3d& origin,
                            const Eigen::Vector3d& dir, double max_range);

struct LidarModel {
  int beams = 32;
  double min_elevation_deg = -25.0;
  double max_elevation_deg = 10.0;
  double azimuth_step_deg = 0.4;
  double max_range_m = 80.0;
  double range_noise_m = 0.0;  ///< Gaussian sigma
};

/// A street canyon: ground, building rows, a wall, poles and parked-car boxes, deterministic.
Scene make_street_scene(std::uint32_t seed, double length_m = 120.0);

/// One scan from the sensor pose T_world_lidar; points in the lidar frame with labels.
PointCloud simulate_scan(const Scene& scene, const Eigen::Isometry3d& T_world_lidar,
                         const LidarModel& lidar, std::uint32_t noise_seed = 0);

}  // namespace ndtkit::sim
