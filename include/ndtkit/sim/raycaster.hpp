// SPDX-License-Identifier: BSD-3-Clause
// Exact ray casting against a World with Embree: triangles natively, vertical cylinders as an
// Embree user geometry with an analytic intersection. Embree headers stay in the .cpp.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "ndtkit/sim/world.hpp"

namespace ndtkit::sim {

struct RayHit {
  double range = 0.0;                                 ///< metres along the unit direction
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, facing the ray origin
  std::uint32_t surface = 0;                          ///< index into World::surfaces
};

class Raycaster {
 public:
  /// Builds the acceleration structure; `world` must outlive the raycaster.
  explicit Raycaster(const World& world);
  ~Raycaster();
  Raycaster(const Raycaster&) = delete;
  Raycaster& operator=(const Raycaster&) = delete;

  /// Nearest hit with range in (min_range, max_range]; `dir` must be unit length. Thread-safe.
  std::optional<RayHit> cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                             double max_range, double min_range = 0.0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ndtkit::sim
