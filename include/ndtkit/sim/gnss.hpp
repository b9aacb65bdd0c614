// SPDX-License-Identifier: BSD-3-Clause
// Simulated GNSS/INS position solutions from the true trajectory: a post-processed (PPK-like)
// and an online one, each at its own rate with white noise and a random-walk bias; the online one
// also jumps and drops out. Both are lost in the tunnel stretch.
#pragma once

#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "ndtkit/sim/scenario.hpp"

namespace ndtkit::sim {

struct GnssFix {
  double t = 0.0;                                ///< seconds since the drive started
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< world frame, m
  double sigma_m = 0.0;                          ///< the receiver's own 1-sigma claim
};

enum class GnssKind { ppk, online };

/// `truth(t)` is the true antenna position, `denied(t)` says where there is no sky view.
std::vector<GnssFix> simulate_gnss(GnssKind kind, const GnssSpec& spec, double duration_s,
                                   const std::function<Eigen::Vector3d(double)>& truth,
                                   const std::function<bool(double)>& denied, std::uint64_t seed);

/// One IMU sample in the sensor (lidar) frame: specific force (m/s^2, gravity included) and
/// angular rate (rad/s).
struct ImuSample {
  double t = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
};

/// IMU co-located with the lidar, from the analytic trajectory by central differences, with white
/// noise and random-walk biases (ImuSpec).
std::vector<ImuSample> simulate_imu(const ImuSpec& spec, double duration_s,
                                    const std::function<Eigen::Isometry3d(double)>& T_world_imu,
                                    std::uint64_t seed);

}  // namespace ndtkit::sim
