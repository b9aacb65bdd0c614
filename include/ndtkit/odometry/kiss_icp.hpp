// SPDX-License-Identifier: BSD-3-Clause
// Lidar odometry in the manner of KISS-ICP (Vizzo et al., "KISS-ICP: In Defense of Point-to-Point
// ICP", RA-L 2023): constant-velocity prediction and deskew, two voxel downsamplings, a local
// voxel-hash map, an adaptive correspondence threshold and a robust (Geman-McClure) point-to-point
// ICP. Equation numbers below are the KISS-ICP paper's. Deterministic for any thread count.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/odometry/voxel_hash_map.hpp"

namespace ndtkit::odometry {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct KissIcpConfig {
  double max_range_m = 100.0;  ///< points farther from the sensor are dropped, m
  double min_range_m = 5.0;    ///< points closer are dropped (the vehicle itself), m
  /// Map voxel size, m; 0 = max_range_m / 100 (KISS-ICP's rule). The scan is downsampled at half
  /// this size for the map and at 1.5x for registration (§III-B).
  double voxel_size_m = 0.0;
  int max_points_per_voxel = 20;  ///< local map capacity per voxel
  /// Local map of recent scans: voxels no scan of the last this many has seen are dropped (a
  /// revisit then meets no points of its own past, which would be a loop closure without a
  /// graph). 0 = keep by distance only, as KISS-ICP does.
  int max_map_age_scans = 100;
  double initial_threshold_m =
      2.0;                    ///< correspondence threshold before any motion was seen (§III-D)
  double min_motion_m = 0.1;  ///< model errors below this do not update the threshold
  int max_iterations = 500;   ///< ICP iterations per scan
  double convergence = 1e-4;  ///< stop when the update's norm falls below this
  /// Motion compensation of scans with per-point times, by the constant-velocity prediction.
  bool deskew = true;
  double sweep_period_s = 0.1;  ///< sweep duration (deskew), s
  /// Labelled scans: drop points of transient classes (vehicles, people, moving-*, outliers).
  bool drop_transient = true;
  /// Raises every point's elevation by this angle, deg: the KITTI HDL-64E intrinsic correction
  /// (0.205 deg, used by KISS-ICP's and others' KITTI loaders); 0 for every other sensor.
  double vertical_correction_deg = 0.0;
  int num_threads = 1;    ///< threads of the correspondence search (>= 1)
  void validate() const;  ///< throws ConfigError naming the field
  double voxel() const { return voxel_size_m > 0.0 ? voxel_size_m : max_range_m / 100.0; }
};

/// What one scan's registration found.
struct OdometryFrame {
  Eigen::Isometry3d T_odom_lidar = Eigen::Isometry3d::Identity();  ///< at the sweep start
  /// Covariance of the pose in its own frame (right perturbation (rho, phi), m and rad), from the
  /// ICP Gauss-Newton Hessian: sigma^2 H^-1 with sigma^2 the weighted residual variance.
  Matrix6d covariance = Matrix6d::Identity();
  int iterations = 0;
  std::size_t correspondences = 0;
  std::size_t source_points = 0;  ///< registration points (after both downsamplings)
  std::size_t map_points = 0;     ///< points in the local map after the update
  double threshold_m = 0.0;       ///< adaptive threshold sigma used for this scan
  double time_ms = 0.0;           ///< whole step: preprocessing, registration, map update
  double preprocess_ms = 0.0;     ///< deskew, range gate, both downsamplings
  double registration_ms = 0.0;   ///< ICP
};

/// Motion known from another sensor (a gyro): replaces the constant-velocity model.
struct MotionPrior {
  /// Previous scan to this one, sweep start to sweep start.
  Eigen::Isometry3d T_prev_curr = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_start_end = Eigen::Isometry3d::Identity();  ///< over this scan's sweep
  /// Optional: R_start(u) at u = i / (n - 1) of the sweep (the gyro integrated point by point),
  /// so a turn that begins inside the sweep is deskewed exactly; empty = constant rate.
  std::vector<Eigen::Matrix3d> sweep_rotations;
};

/// How a sweep is motion-compensated: its motion, optionally its rotation profile, and the
/// sweep fraction whose frame the points end in (0 = start, 0.5 = mid-sweep).
struct Deskew {
  Eigen::Isometry3d T_start_end = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Matrix3d> rotations;  ///< as MotionPrior::sweep_rotations
  double reference = 0.0;
  /// T_ref_u: the sensor pose at sweep fraction u in the reference frame.
  Eigen::Isometry3d at(double u) const;
  /// at(i / steps) for i = 0..steps, computed with one logarithm and one reference pose.
  std::vector<Eigen::Isometry3d> table(int steps) const;
};

/// The constant-velocity motion with its rotations replaced by gyro integrals (the gyro of the
/// sequence's imu.txt): rotation between the scans' stamps and over this sweep.
MotionPrior gyro_prior(const Eigen::Isometry3d& constant_velocity,
                       const Eigen::Matrix3d& R_prev_curr, const Eigen::Matrix3d& R_sweep);

/// Scan-by-scan odometry; poses are in the frame of the first scan ("odom").
class KissIcp {
 public:
  explicit KissIcp(KissIcpConfig config = {});

  /// Registers the next scan (lidar frame, optional per-point times and labels) and adds it to
  /// the local map. `prior` replaces the constant-velocity prediction and deskew when given.
  /// Without priors the first two scans are registered as they are (no motion is known yet);
  /// then, if they have per-point times, both are deskewed with the motion found between them
  /// and the second registered again, so a drive that starts moving does not jump by half a
  /// sweep's motion when the deskew begins.
  OdometryFrame register_frame(const PointCloud& scan,
                               const std::optional<MotionPrior>& prior = std::nullopt);

  /// The constant-velocity motion T_prev_curr the next scan would be predicted with.
  Eigen::Isometry3d prediction() const;

  /// Mid-sweep poses of the scans registered so far (the frames the local map was built in; the
  /// sweep-start poses are in each OdometryFrame).
  const std::vector<Eigen::Isometry3d>& poses() const { return poses_; }
  const VoxelHashMap& local_map() const { return map_; }
  const KissIcpConfig& config() const { return config_; }
  /// The current adaptive threshold sigma (§III-D), m.
  double threshold() const;

 private:
  KissIcpConfig config_;
  VoxelHashMap map_;
  std::vector<Eigen::Isometry3d> poses_;
  Eigen::Isometry3d last_half_ =
      Eigen::Isometry3d::Identity();  ///< last sweep start to its mid-sweep frame
  double model_sse_ = 0.0;
  std::size_t model_samples_ = 0;
  std::optional<PointCloud> first_scan_;  ///< kept until the second scan restarts the map

  void restart_deskewed(const PointCloud& second, OdometryFrame& out);
};

/// The scan's usable points as doubles: range-gated, transient classes dropped (labelled scans),
/// deskewed by `deskew` when the scan has per-point times and cfg.deskew is on, then thinned to
/// the first point per voxel of voxel_m (0 = no thinning), in scan order.
std::vector<Eigen::Vector3d> preprocess(const PointCloud& scan, const KissIcpConfig& cfg,
                                        const Deskew& deskew, double voxel_m);

/// One point per occupied voxel (the first one, as KISS-ICP does: no averaging), in input order.
std::vector<Eigen::Vector3d> voxel_first_point(const std::vector<Eigen::Vector3d>& points,
                                               double voxel_m);

struct IcpResult {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Matrix6d H = Matrix6d::Zero();  ///< Gauss-Newton Hessian at the result, left perturbation
  double weighted_sse = 0.0;      ///< sum of w r^2 over the correspondences
  std::size_t correspondences = 0;
  int iterations = 0;
};

/// Robust point-to-point ICP (§III-E): correspondences within 3 sigma, Geman-McClure kernel with
/// scale sigma / 3, Gauss-Newton on the left perturbation T <- Exp(dx) T.
IcpResult align_points(const std::vector<Eigen::Vector3d>& source, const VoxelHashMap& map,
                       const Eigen::Isometry3d& T_init, double sigma, const KissIcpConfig& cfg);

}  // namespace ndtkit::odometry
