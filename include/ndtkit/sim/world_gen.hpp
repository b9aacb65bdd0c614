// SPDX-License-Identifier: BSD-3-Clause
// Procedural road scenes: a scenario and a drive index give the static world of that drive
// (base scene plus the drive's changes) and its moving actors.
#pragma once

#include <cstddef>
#include <vector>

#include "ndtkit/sim/scenario.hpp"
#include "ndtkit/sim/world.hpp"

namespace ndtkit::sim {

/// A box that moves along the route at constant speed (vehicles, pedestrians).
struct Actor {
  Surface surface;
  Eigen::Vector3d half_extents;
  double s0_m = 0.0, speed_mps = 0.0, lateral_m = 0.0;
  bool reverse = false;  ///< drives against the route direction
};

World generate_static_world(const Scenario& sc, std::size_t drive_index);
std::vector<Actor> generate_actors(const Scenario& sc, std::size_t drive_index);
/// The actors at time t as a world of boxes. An actor whose centre comes within its half length
/// plus 2 m of `ego_xy` (the recording vehicle) is left out: it would drive through the sensor.
World pose_actors(const Route& route, const std::vector<Actor>& actors, double t,
                  const Eigen::Vector2d* ego_xy = nullptr);

/// Whether arc length s lies in the tunnel stretch (no GNSS there).
bool in_tunnel(const Scenario& sc, double s);

/// Deterministic random stream `stream` of a scenario seed.
std::uint64_t stream_seed(std::uint32_t seed, std::uint64_t stream);

}  // namespace ndtkit::sim
