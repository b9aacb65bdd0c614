// SPDX-License-Identifier: BSD-3-Clause
// A 6-DoF pose graph (ROADVIEW D5.7 §3.1: odometry edges, loop closures and GNSS priors fused in
// one graph; the seed used GTSAM, which Debian does not package, so Ceres solves it here). Ceres is
// kept out of this header.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace ndtkit::georef {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A relative-pose measurement T_from_to with its information (inverse covariance) in the
/// (translation, rotation) order: translation error in the `from` frame, rotation error as the
/// small angle of (T_from_to^-1 T_from^-1 T_to).
struct RelativeEdge {
  std::size_t from = 0, to = 0;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();
  bool robust = false;  ///< loop closures: a Cauchy loss (scale PoseGraphConfig::loop_cauchy)
};

/// A position measurement of one node (a GNSS fix of the lidar's position, world frame).
struct PositionPrior {
  std::size_t node = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double sigma_m = 0.02;    ///< horizontal sigma, m
  double sigma_up_m = 0.0;  ///< vertical sigma, m (0 = sigma_m)
};

/// A measured relative rotation R_from_to (an integrated gyro between two scans), isotropic
/// sigma in rad; the translation between the nodes is left to the other edges.
struct RotationEdge {
  std::size_t from = 0, to = 0;
  Eigen::Matrix3d R_from_to = Eigen::Matrix3d::Identity();
  double sigma_rad = 1e-4;
};

/// A measured attitude of one node, R_world_node (the GNSS/INS one: tilt from the
/// accelerometer, heading from the track), isotropic sigma in rad. It holds the orientation of
/// a graph whose position priors cannot: fixes on a straight line leave the roll about it free.
struct AttitudePrior {
  std::size_t node = 0;
  Eigen::Matrix3d R_world_node = Eigen::Matrix3d::Identity();
  double sigma_rad = 1e-2;
};

struct PoseGraphConfig {
  /// GNSS priors: Huber loss whose kink lies at this many sigmas (outlier fixes, jumps).
  double gnss_huber_sigmas = 3.0;
  /// Loop edges: Cauchy loss scale on the whitened residual (1 = one sigma).
  double loop_cauchy = 1.0;
  int max_iterations = 100;
  int num_threads = 1;
  void validate() const;  ///< throws ConfigError naming the field
};

struct PoseGraphResult {
  std::vector<Eigen::Isometry3d> poses;
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;
  bool converged = false;
  double time_ms = 0.0;
};

/// Minimises the whitened edge and prior residuals from `initial`. With no position prior the
/// first node is held fixed (the gauge); with them every node moves.
PoseGraphResult optimize_pose_graph(const std::vector<Eigen::Isometry3d>& initial,
                                    const std::vector<RelativeEdge>& edges,
                                    const std::vector<PositionPrior>& priors,
                                    const PoseGraphConfig& config = {},
                                    const std::vector<RotationEdge>& rotations = {},
                                    const std::vector<AttitudePrior>& attitudes = {});

}  // namespace ndtkit::georef
