// SPDX-License-Identifier: BSD-3-Clause
// The "GNSS/INS only" trajectory of ROADVIEW D5.7 Table 2, from a position-only GNSS and a gyro:
// positions interpolated between fixes, attitude integrated from the gyro, its heading pulled
// towards the GNSS track by a complementary filter, its initial tilt from the accelerometer.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "ndtkit/io/side_files.hpp"

namespace ndtkit::georef {

struct GnssInsConfig {
  double max_gap_s = 1.0;                ///< fixes farther apart are not interpolated across, s
  double heading_window_s = 0.5;         ///< track heading from the positions at t +- this, s
  double heading_min_speed_mps = 1.0;    ///< slower than this the track gives no heading
  double heading_time_constant_s = 5.0;  ///< complementary filter: gyro short, track long
};

struct GnssInsTrajectory {
  std::vector<Eigen::Isometry3d> T_world_lidar;  ///< one per stamp
  std::vector<bool> has_fix;                     ///< false: position bridged from neighbours
};

/// One pose per stamp. Positions where no fix brackets the stamp are extrapolated from the
/// nearest interpolated ones by the last velocity. InvalidArgument if there are no fixes.
GnssInsTrajectory gnss_ins_trajectory(const std::vector<double>& stamps,
                                      const std::vector<io::GnssFix>& fixes,
                                      const std::vector<io::ImuSample>& imu,
                                      const GnssInsConfig& config = {});

/// The lidar's velocity in the world frame at time t, by a central difference of the fixes
/// interpolated at t - window_s and t + window_s (exact under constant acceleration), and its
/// 1-sigma per axis from the fixes' sigmas: sqrt(s_a^2 + s_b^2) / (2 window_s).
struct GnssVelocity {
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();  ///< m/s
  double sigma_mps = 0.0;
};

/// Empty where either end of the window has no fix (a gap over max_gap_s, or outside the data).
std::optional<GnssVelocity> gnss_velocity(const std::vector<io::GnssFix>& fixes, double t,
                                          double window_s, double max_gap_s);

/// Velocity at the first stamp in that pose's own frame (m/s): the first two poses' displacement.
/// Empty with fewer than two stamps.
std::optional<Eigen::Vector3d> initial_velocity_of(const GnssInsTrajectory& traj,
                                                   const std::vector<double>& stamps);

}  // namespace ndtkit::georef
