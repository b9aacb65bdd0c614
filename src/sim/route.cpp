// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/route.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ndtkit/core/error.hpp"

namespace ndtkit::sim {

Route::Route(std::vector<RouteSegment> segments) {
  if (segments.empty()) throw InvalidArgument("Route: needs at least one segment");
  double x = 0, y = 0, psi = 0, s = 0;
  for (const RouteSegment& seg : segments) {
    if (!(seg.length_m > 0.0)) throw InvalidArgument("Route: segment length must be > 0");
    states_.push_back({s, x, y, psi, seg.curvature_per_m, seg.length_m});
    const double k = seg.curvature_per_m, L = seg.length_m;
    if (std::abs(k) < 1e-12) {
      x += L * std::cos(psi);
      y += L * std::sin(psi);
    } else {
      x += (std::sin(psi + k * L) - std::sin(psi)) / k;
      y -= (std::cos(psi + k * L) - std::cos(psi)) / k;
    }
    psi += k * L;
    s += L;
  }
  total_ = s;
  const double turn = std::remainder(psi, 2.0 * std::numbers::pi);
  closed_ = std::hypot(x, y) < 1e-6 * total_ && std::abs(turn) < 1e-9;
}

const Route::State& Route::segment(double& s) const {
  if (closed_) {
    s = std::fmod(s, total_);
    if (s < 0) s += total_;
  } else {
    s = std::clamp(s, 0.0, total_);
  }
  std::size_t lo = 0, hi = states_.size();
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (states_[mid].s0 <= s ? lo : hi) = mid;
  }
  return states_[lo];
}

Eigen::Vector2d Route::point(double s) const {
  const State& st = segment(s);
  const double u = s - st.s0, k = st.kappa;
  if (std::abs(k) < 1e-12) return {st.x + u * std::cos(st.psi), st.y + u * std::sin(st.psi)};
  return {st.x + (std::sin(st.psi + k * u) - std::sin(st.psi)) / k,
          st.y - (std::cos(st.psi + k * u) - std::cos(st.psi)) / k};
}

double Route::heading(double s) const {
  const State& st = segment(s);
  return st.psi + st.kappa * (s - st.s0);
}

double Route::curvature(double s) const { return segment(s).kappa; }

Eigen::Vector2d Route::at(double s, double d) const {
  const double h = heading(s);
  return point(s) + d * Eigen::Vector2d(-std::sin(h), std::cos(h));
}

Route make_stadium_route(double straight_m, double radius_m) {
  const double half = std::numbers::pi * radius_m;
  return Route(
      {{straight_m, 0.0}, {half, 1.0 / radius_m}, {straight_m, 0.0}, {half, 1.0 / radius_m}});
}

Route make_block_route(double a_m, double b_m, double radius_m) {
  const double q = 0.5 * std::numbers::pi * radius_m, k = 1.0 / radius_m;
  return Route({{a_m, 0}, {q, k}, {b_m, 0}, {q, k}, {a_m, 0}, {q, k}, {b_m, 0}, {q, k}});
}

Eigen::Isometry3d vehicle_pose(const Route& route, const DriveProfile& drive, double t) {
  const double s = drive.start_s_m + drive.speed_mps * t;
  const Eigen::Vector2d p = route.at(s, drive.lateral_offset_m);
  const double wobble =
      drive.yaw_wobble_rad * std::sin(2.0 * std::numbers::pi * t / drive.wobble_period_s);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(route.heading(s) + wobble, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.x(), p.y(), drive.sensor_height_m);
  return T;
}

}  // namespace ndtkit::sim
