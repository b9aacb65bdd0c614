// SPDX-License-Identifier: BSD-3-Clause
// The georeferencing chain of a map drive (ROADVIEW D5.7 §3.1): motion-compensated KISS-ICP-style
// odometry, loop closures, and a pose graph fusing both with GNSS, giving the variants of the
// seed's Table 2 (GNSS/INS only, odometry only, graph with loops, graph with loops and GNSS).
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/georef/gnss_ins.hpp"
#include "ndtkit/georef/loop_closure.hpp"
#include "ndtkit/georef/pose_graph.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/odometry/kiss_icp.hpp"

namespace ndtkit::georef {

/// Motion compensation from GNSS/INS: each sweep's
/// translation is the GNSS velocity at mid-sweep, rotated into the sweep start's lidar frame by
/// the GNSS/INS attitude; where the fixes are missing or too noisy, the odometry's constant
/// velocity. The rotation over the sweep stays the gyro's (or constant velocity without one).
struct GnssDeskewConfig {
  double window_s = 0.5;  ///< half window of the velocity's central difference, s
  /// A velocity with a larger 1-sigma is not used, m/s (PPK: about 0.03; online GNSS: about
  /// 0.7). 0 = never deskew from GNSS, the default: on the simulated PPK drive (GNSS positions
  /// and a gyro, no full INS) the odometry's constant velocity deskews better (docs/georef.md,
  /// measured with 0.1).
  double max_sigma_mps = 0.0;
  void validate() const;  ///< throws ConfigError naming the field
};

struct GeorefConfig {
  odometry::KissIcpConfig odometry;
  GnssDeskewConfig gnss_deskew;
  GnssInsConfig gnss_ins;
  LoopClosureConfig loops;
  PoseGraphConfig graph;
  /// Odometry edges: the ICP covariance is multiplied by this, then floored per axis below
  /// (measured on the simulated map drive, docs/georef.md).
  double odometry_covariance_scale = 1.0;
  double odometry_min_sigma_m = 0.001;   ///< per-edge floor, translation, m
  double odometry_min_sigma_deg = 0.01;  ///< per-edge floor, rotation, deg
  /// GNSS priors use the receiver's sigma, floored at this, m.
  double gnss_min_sigma_m = 0.01;
  /// The vertical sigma of a GNSS prior is the receiver's (horizontal) sigma times this: GNSS
  /// heights are typically 1.5-2x worse (satellites only above the horizon). 1 = isotropic.
  double gnss_vertical_factor = 1.5;
  /// Sigma of the GNSS/INS attitude of the first scan, deg. Where the fixes know the graph's
  /// rotation worse than this (they lie close to a line, see georef.cpp), that attitude holds it.
  double start_attitude_sigma_deg = 0.5;
  /// Gyro edges: the rotation between consecutive scans integrated from the IMU's gyro, with
  /// this sigma per edge, deg (0 = none, the default: the gyro-aided odometry's rotation is
  /// already better than the gyro's integral with its bias, measured in docs/georef.md).
  double gyro_sigma_deg = 0.0;
  bool loop_closures = true;
  int num_threads = 1;
  void validate() const;  ///< throws ConfigError naming the field
};

/// One trajectory of Table 2: T_frame_lidar at each scan's sweep start.
struct GeorefVariant {
  std::string name;  ///< gnss_ins | odometry | graph_loops | graph_gnss
  std::vector<Eigen::Isometry3d> poses;
};

struct GeorefResult {
  std::string frame;  ///< "world" (GNSS frame) when the drive has GNSS, else "lidar0"
  std::vector<double> stamps;
  std::vector<odometry::OdometryFrame> odometry;  ///< poses in the odometry frame
  std::vector<LoopCandidate> loops;
  std::vector<GeorefVariant> variants;      ///< in Table 2 order; only those the data allow
  PoseGraphResult graph_loops, graph_gnss;  ///< solver summaries (poses empty if not run)
  double odometry_ms = 0.0, loops_ms = 0.0, graph_ms = 0.0;
  /// The best variant available: graph_gnss, else graph_loops, else odometry.
  const GeorefVariant& best() const;
  const GeorefVariant* find(const std::string& name) const;
};

/// Each sweep's translation in its start's lidar frame from GNSS (GnssDeskewConfig), one per
/// stamp (sweep start); empty where the fixes are missing or too noisy, or without fixes.
std::vector<std::optional<Eigen::Vector3d>> gnss_sweep_translations(
    const std::vector<double>& stamps, double sweep_period_s, const std::vector<io::GnssFix>& gnss,
    const std::vector<io::ImuSample>& imu, const GnssDeskewConfig& config,
    const GnssInsConfig& gnss_ins = {});

/// The odometry of every scan of `seq`, gyro-aided when `imu` is not empty (rotation prediction
/// and deskew from the gyro, translation from constant velocity). With `gnss` fixes, the first
/// two GNSS/INS poses give the first motion, and the deskew's translation comes from the GNSS
/// velocity where `gnss_deskew` allows it; without them the drive is assumed to start at rest,
/// and one that starts fast may stick at zero motion (on flat ground the beam rings of
/// consecutive scans match best unmoved). Uses config.odometry with config.num_threads, and
/// config.gnss_ins and config.gnss_deskew.
std::vector<odometry::OdometryFrame> run_odometry(const io::ScanSource& seq,
                                                  const std::vector<io::ImuSample>& imu,
                                                  const std::vector<io::GnssFix>& gnss,
                                                  const GeorefConfig& config,
                                                  const map::Progress& progress = {});

/// Runs the chain on every scan of `seq`. `gnss` (positions of the lidar, world frame) and `imu`
/// may be empty; without GNSS the GNSS/INS and graph+GNSS variants are absent and loop candidates
/// come from the odometry. `progress(done, total)` after each odometry scan.
GeorefResult georeference(const io::ScanSource& seq, const std::vector<io::GnssFix>& gnss,
                          const std::vector<io::ImuSample>& imu, const GeorefConfig& config,
                          const map::Progress& progress = {});

struct CloudConfig {
  std::size_t scan_stride = 10;  ///< every this many scans
  double min_range_m = 2.0, max_range_m = 30.0;
  double sweep_period_s = 0.1;
  bool drop_transient = true;  ///< labelled scans: no vehicles, people, outliers
  double voxel_m = 0.0;        ///< > 0: averaging voxel filter of each scan, m
};

/// Points of every scan_stride-th scan placed by `poses` (deskewed by the motion to the next pose),
/// with labels when the sequence has them: the cloud whose entropy judges the poses.
PointCloud accumulate_cloud(const io::ScanSource& seq, const std::vector<Eigen::Isometry3d>& poses,
                            const CloudConfig& config, const std::string& frame, int num_threads);

}  // namespace ndtkit::georef
