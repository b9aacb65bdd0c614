// SPDX-License-Identifier: BSD-3-Clause
// Simulated GNSS/INS position solutions from the true trajectory: a post-processed (PPK-like)
// and an online one, each at its own rate with white noise and a random-walk bias; the online one
// also jumps and drops out. Both are lost in the tunnel stretch.
#pragma once

#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "ndtkit/io/side_files.hpp"
#include "ndtkit/sim/scenario.hpp"

namespace ndtkit::sim {

using GnssFix = io::GnssFix;

using GnssKind = io::GnssKind;

/// `truth(t)` is the true antenna position, `denied(t)` says where there is no sky view.
std::vector<GnssFix> simulate_gnss(GnssKind kind, const GnssSpec& spec, double duration_s,
                                   const std::function<Eigen::Vector3d(double)>& truth,
                                   const std::function<bool(double)>& denied, std::uint64_t seed);

using ImuSample = io::ImuSample;

/// IMU co-located with the lidar, from the analytic trajectory by central differences, with white
/// noise and random-walk biases (ImuSpec).
std::vector<ImuSample> simulate_imu(const ImuSpec& spec, double duration_s,
                                    const std::function<Eigen::Isometry3d(double)>& T_world_imu,
                                    std::uint64_t seed);

}  // namespace ndtkit::sim
