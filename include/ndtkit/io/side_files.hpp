// SPDX-License-Identifier: BSD-3-Clause
// The GNSS and IMU side files of a sequence folder (written by `ndtkit sim`, see
// docs/simulation.md): gnss_ppk.txt / gnss_online.txt ("t x y z sigma", world frame) and imu.txt
// ("t ax ay az gx gy gz", lidar frame, gravity included).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ndtkit::io {

/// Which GNSS solution: post-processed (PPK, the map drive's reference) or the receiver's online
/// one (what a vehicle has while it drives).
enum class GnssKind { ppk, online };

/// "ppk" or "online".
const char* to_string(GnssKind kind);

/// One GNSS position solution.
struct GnssFix {
  double t = 0.0;                                      ///< seconds since the drive started
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< world frame, m
  double sigma_m = 0.0;                                ///< the receiver's own 1-sigma claim
};

/// One IMU sample in the sensor (lidar) frame.
struct ImuSample {
  double t = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  ///< specific force, m/s^2 (gravity included)
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   ///< angular rate, rad/s
};

/// Bounds past which a side-file value is a corrupt sample, not a measurement: map-frame GNSS
/// coordinates (m; Earth-centred ones stay below 6.4e6), a fix's sigma (m), an IMU's specific
/// force (m/s^2, 1 000 g) and angular rate (rad/s; automotive gyros saturate below 35).
inline constexpr double kMaxGnssCoordinate_m = 1e8;
inline constexpr double kMaxGnssSigma_m = 1000.0;
inline constexpr double kMaxAccel_mps2 = 10000.0;
inline constexpr double kMaxGyro_radps = 100.0;

/// '#' lines are comments; an absent file gives an empty list (the sequence has no such sensor).
/// Each row holds exactly its numbers, all finite and within the bounds above, and the times
/// increase strictly; FormatError names the file, the line and what is wrong otherwise.
std::vector<GnssFix> read_gnss(const std::filesystem::path& path);
std::vector<ImuSample> read_imu(const std::filesystem::path& path);
/// Writes what read_gnss / read_imu read (full precision, a comment line first; `what` names the
/// solution in it); atomically.
void write_gnss(const std::filesystem::path& path, const std::vector<GnssFix>& fixes,
                const std::string& what);
void write_imu(const std::filesystem::path& path, const std::vector<ImuSample>& samples);

/// Whether a side stream must exist: a required stream that the source lacks is an IoError
/// naming what is missing (the file, the topic); an optional one is an empty list.
enum class Need { optional, required };

/// The side files of a drive folder: gnss_ppk.txt or gnss_online.txt, and imu.txt. When absent
/// an empty list, or with Need::required an IoError naming the file.
std::vector<GnssFix> read_folder_gnss(const std::filesystem::path& dir, GnssKind kind, Need need);
std::vector<ImuSample> read_folder_imu(const std::filesystem::path& dir, Need need);

/// The fix nearest to `t` if one lies within `max_dt_s`; fixes sorted by time.
std::optional<GnssFix> nearest_fix(const std::vector<GnssFix>& fixes, double t, double max_dt_s);

/// Position at `t` interpolated linearly between the two fixes around it, if both lie within
/// `max_gap_s` of each other (outages are not bridged); sigma is the larger of the two.
std::optional<GnssFix> interpolate_fix(const std::vector<GnssFix>& fixes, double t,
                                       double max_gap_s);

/// Innovation gating of single gyro samples: a sample whose rate differs on some axis by more
/// than `max_jump_radps` from the median of itself and its two neighbours (a spike: no vehicle
/// turns its rate so in one sample and back) is replaced by that median. Steps and smooth turns
/// pass unchanged, and so does every sample of a clean stream. Returns the samples replaced.
std::size_t despike_gyro(std::vector<ImuSample>& imu, double max_jump_radps);

/// Rotation from t0 to t1 in the body frame, integrating the gyro as piecewise-constant rates.
Eigen::Matrix3d integrate_gyro(const std::vector<ImuSample>& imu, double t0, double t1);

/// Rotations measured by a gyro in the lidar frame for a scan at `stamp` after one at
/// `prev_stamp`: from the previous stamp to this one, and over this scan's sweep. They replace
/// the constant-velocity rotation in a prediction and in the deskew; the translation stays
/// constant-velocity.
struct GyroMotion {
  Eigen::Matrix3d R_prev_curr = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R_sweep = Eigen::Matrix3d::Identity();
  /// `motion` (e.g. the constant-velocity one) with its rotation replaced by R_prev_curr / R_sweep.
  Eigen::Isometry3d prev_curr(Eigen::Isometry3d motion) const {
    motion.linear() = R_prev_curr;
    return motion;
  }
  Eigen::Isometry3d sweep(Eigen::Isometry3d motion) const {
    motion.linear() = R_sweep;
    return motion;
  }
};

/// integrate_gyro over [prev_stamp, stamp] and [stamp, stamp + sweep_period_s].
GyroMotion gyro_motion(const std::vector<ImuSample>& imu, double prev_stamp, double stamp,
                       double sweep_period_s);

}  // namespace ndtkit::io
