// SPDX-License-Identifier: BSD-3-Clause
// A road centreline of constant-curvature segments (straights and arcs, integrated exactly) and
// the continuous vehicle trajectory that follows it: the ground truth of every simulated drive.
#pragma once

#include <Eigen/Geometry>
#include <vector>

namespace ndtkit::sim {

struct RouteSegment {
  double length_m = 100.0;
  double curvature_per_m = 0.0;  ///< 1/radius, positive turns left
};

class Route {
 public:
  explicit Route(std::vector<RouteSegment> segments);

  double length() const { return total_; }
  /// Whether the centreline returns to its start (a loop, so s wraps around).
  bool closed() const { return closed_; }
  /// Centreline point and heading at arc length s (wrapped on closed routes, clamped otherwise).
  Eigen::Vector2d point(double s) const;
  double heading(double s) const;
  double curvature(double s) const;
  /// Point at lateral offset d (positive to the left of the driving direction).
  Eigen::Vector2d at(double s, double d) const;

 private:
  struct State {
    double s0, x, y, psi, kappa, length;
  };
  const State& segment(double& s) const;
  std::vector<State> states_;
  double total_ = 0.0;
  bool closed_ = false;
};

/// Stadium loop: two straights of `straight_m` joined by half circles of `radius_m`.
Route make_stadium_route(double straight_m, double radius_m);
/// Rounded rectangle loop: sides a_m, b_m, quarter circles of `radius_m`.
Route make_block_route(double a_m, double b_m, double radius_m);

struct DriveProfile {
  double speed_mps = 15.0;          ///< along the centreline
  double lateral_offset_m = -1.75;  ///< lane centre, negative = right of the centreline
  double start_s_m = 0.0;
  double sensor_height_m = 1.9;
  double yaw_wobble_rad = 0.005;  ///< small steering oscillation, amplitude
  double wobble_period_s = 6.0;
};

/// T_world_lidar at time t (s) since the start of the drive: x forward, z up.
Eigen::Isometry3d vehicle_pose(const Route& route, const DriveProfile& drive, double t);

}  // namespace ndtkit::sim
