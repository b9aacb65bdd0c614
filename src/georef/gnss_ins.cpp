// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/georef/gnss_ins.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"

namespace ndtkit::georef {
namespace {

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

double yaw_of(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

std::optional<double> track_heading(const std::vector<io::GnssFix>& fixes, double t,
                                    const GnssInsConfig& c) {
  // Centred window; at the ends of the data, the window shifted inside it.
  const double w = c.heading_window_s;
  for (const double shift : {0.0, w, -w}) {
    const auto a = io::interpolate_fix(fixes, t + shift - w, c.max_gap_s);
    const auto b = io::interpolate_fix(fixes, t + shift + w, c.max_gap_s);
    if (!a || !b) continue;
    const Eigen::Vector2d d = (b->position - a->position).head<2>();
    if (d.norm() < c.heading_min_speed_mps * 2.0 * w) return std::nullopt;
    return std::atan2(d.y(), d.x());
  }
  return std::nullopt;
}

/// Initial tilt from the specific force of the first half second (gravity dominates), the
/// per-axis median so that a single bad sample does not tilt the start.
Eigen::Matrix3d initial_tilt(const std::vector<io::ImuSample>& imu, double t0) {
  std::array<std::vector<double>, 3> axes;
  for (const io::ImuSample& s : imu) {
    if (s.t >= t0 && s.t < t0 + 0.5)
      for (int a = 0; a < 3; ++a) axes[a].push_back(s.accel[a]);
  }
  if (axes[0].empty()) return Eigen::Matrix3d::Identity();
  Eigen::Vector3d f;
  for (int a = 0; a < 3; ++a) {
    auto& v = axes[a];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    f[a] = v[v.size() / 2];
  }
  if (f.norm() < 1e-6) return Eigen::Matrix3d::Identity();
  f.normalize();  // the world's up axis seen in the body frame
  const double roll = std::atan2(f.y(), f.z());
  const double pitch = std::atan2(-f.x(), std::hypot(f.y(), f.z()));
  return lie::rotation_from_rpy(roll, pitch, 0.0);
}

}  // namespace

GnssInsTrajectory gnss_ins_trajectory(const std::vector<double>& stamps,
                                      const std::vector<io::GnssFix>& fixes,
                                      const std::vector<io::ImuSample>& imu,
                                      const GnssInsConfig& c) {
  if (fixes.empty()) throw InvalidArgument("GNSS/INS trajectory: no GNSS fixes");
  GnssInsTrajectory out;
  const std::size_t n = stamps.size();
  out.T_world_lidar.assign(n, Eigen::Isometry3d::Identity());
  out.has_fix.assign(n, false);
  // Positions: interpolated where fixes bracket the stamp, bridged linearly otherwise.
  std::vector<std::optional<Eigen::Vector3d>> pos(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (const auto f = io::interpolate_fix(fixes, stamps[k], c.max_gap_s)) pos[k] = f->position;
    out.has_fix[k] = pos[k].has_value();
  }
  std::optional<std::size_t> prev;
  for (std::size_t k = 0; k < n; ++k) {
    if (pos[k]) {
      prev = k;
      continue;
    }
    std::optional<std::size_t> next;
    for (std::size_t j = k + 1; j < n && !next; ++j)
      if (out.has_fix[j]) next = j;
    if (prev && next) {
      const double w = (stamps[k] - stamps[*prev]) / (stamps[*next] - stamps[*prev]);
      pos[k] = (1.0 - w) * *pos[*prev] + w * *pos[*next];
    } else if (prev || next) {
      pos[k] = *pos[prev ? *prev : *next];
    } else {
      throw InvalidArgument("GNSS/INS trajectory: no stamp lies between two fixes");
    }
  }
  // Attitude: gyro integration; the heading follows the GNSS track with time constant tau.
  Eigen::Matrix3d R = initial_tilt(imu, stamps.empty() ? 0.0 : stamps.front());
  bool heading_set = false;
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0 && !imu.empty()) R = R * io::integrate_gyro(imu, stamps[k - 1], stamps[k]);
    if (const auto h = track_heading(fixes, stamps[k], c)) {
      const double dt = k > 0 ? stamps[k] - stamps[k - 1] : 0.0;
      const double gain = heading_set ? std::min(1.0, dt / c.heading_time_constant_s) : 1.0;
      const double dyaw = gain * wrap(*h - yaw_of(R));
      R = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
      heading_set = true;
    }
    out.T_world_lidar[k].linear() = R;
    out.T_world_lidar[k].translation() = *pos[k];
  }
  return out;
}

std::optional<GnssVelocity> gnss_velocity(const std::vector<io::GnssFix>& fixes, double t,
                                          double window_s, double max_gap_s) {
  if (!(window_s > 0.0)) throw InvalidArgument("gnss_velocity: window_s must be > 0");
  const auto a = io::interpolate_fix(fixes, t - window_s, max_gap_s);
  const auto b = io::interpolate_fix(fixes, t + window_s, max_gap_s);
  if (!a || !b) return std::nullopt;
  return GnssVelocity{(b->position - a->position) / (2.0 * window_s),
                      std::hypot(a->sigma_m, b->sigma_m) / (2.0 * window_s)};
}

std::optional<Eigen::Vector3d> initial_velocity_of(const GnssInsTrajectory& traj,
                                                   const std::vector<double>& stamps) {
  const auto& T = traj.T_world_lidar;
  if (T.size() < 2 || stamps.size() < 2 || !(stamps[1] > stamps[0])) return std::nullopt;
  return T[0].linear().transpose() * (T[1].translation() - T[0].translation()) /
         (stamps[1] - stamps[0]);
}

}  // namespace ndtkit::georef
