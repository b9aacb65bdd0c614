// SPDX-License-Identifier: BSD-3-Clause
// The simulated world's geometry: triangle meshes (planes, boxes, strips, blobs) and exact
// vertical cylinders, each primitive carrying a SemanticKITTI label, an instance id and a
// reflectivity. Moving actors are posed at a time into a separate small world.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ndtkit::sim {

struct Surface {
  std::uint16_t semantic = 0;
  std::uint16_t instance = 0;
  float reflectivity = 0.5f;  ///< 0..1, diffuse
  std::uint32_t packed_label() const {
    return static_cast<std::uint32_t>(semantic) | (static_cast<std::uint32_t>(instance) << 16);
  }
};

/// Vertical cylinder with axis through (x, y) from z0 to z1 (world frame, metres).
struct Cylinder {
  Eigen::Vector2d axis = Eigen::Vector2d::Zero();
  double radius = 0.1;
  double z0 = 0.0, z1 = 1.0;
  std::uint32_t surface = 0;  ///< index into World::surfaces
};

struct World {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::uint32_t> triangle_surface;  ///< per triangle, index into surfaces
  std::vector<Cylinder> cylinders;
  std::vector<Surface> surfaces;

  std::uint32_t add_surface(const Surface& s);
  void add_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    std::uint32_t surface);
  void add_quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                const Eigen::Vector3d& d, std::uint32_t surface);
  /// Box with centre, half extents (along its own x, y, z) and yaw about z (rad).
  void add_box(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_extents, double yaw,
               std::uint32_t surface);
  /// Irregular closed blob (canopy, bush): an ellipsoid with radial noise, `seed` for the noise.
  void add_blob(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, double roughness,
                std::uint32_t seed, std::uint32_t surface);
  void add_cylinder(const Cylinder& c) { cylinders.push_back(c); }
  /// Appends every primitive of `other` (surfaces re-indexed).
  void append(const World& other);
  std::size_t primitive_count() const { return triangles.size() + cylinders.size(); }
};

}  // namespace ndtkit::sim
