// SPDX-License-Identifier: BSD-3-Clause
// Settings and result of NDT scan registration (P2D and D2D share both).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <string>

namespace ndtkit::registration {

/// Which target leaves are visited around a query position.
enum class Neighbourhood { k1 = 1, k7 = 7, k27 = 27 };

/// Class-matched correspondences (ROADVIEW D5.7 §3.3.1-3.3.2) when both cells carry a label vector:
/// off: every cell pair; hard: only cells whose top classes agree; soft: every pair weighted by
/// the label vectors' similarity (map/label_vector.hpp). Unlabelled cells always match.
enum class ClassMatch { off = 0, hard = 1, soft = 2 };
const char* to_string(ClassMatch m);

/// How the terms f_j of one D2D source cell against its visited target cells combine:
/// sum: sum f_j (Stoyanov et al. 2012); best: the lowest f_j only; soft: sum f_j^2 / sum f_j, a
/// mean of the terms weighted by themselves. The sum rewards a source cell for lying where
/// target cells are dense: on the simulated highway, 4 m guard-rail cells (lines) moved 0.6 m
/// down onto the road (many flat cells, two layers where the road lies on a leaf boundary)
/// scored 2.5x their true match, and the cost's minimum moved 0.6 m below the road. best and
/// soft score n equal terms as one (docs/registration.md).
enum class D2dMatch { sum = 0, best = 1, soft = 2 };
const char* to_string(D2dMatch m);
/// Parses "sum", "best" or "soft"; ConfigError otherwise.
D2dMatch d2d_match_from_string(const std::string& s);

/// Scan-to-map registration: points to the map's Gaussians (P2D-NDT) or the scan's own NDT
/// cells to them (D2D-NDT).
enum class Method { p2d = 0, d2d = 1 };
const char* to_string(Method m);  ///< "p2d", "d2d"
/// Parses "p2d" or "d2d"; ConfigError otherwise.
Method method_from_string(const std::string& s);

struct RegistrationSettings {
  int max_iterations = 35;
  /// Converged when one accepted Newton step moves less than BOTH tolerances. These compare the
  /// step itself (metres, radians), not its square (the PCL 1.13 trap).
  double translation_tolerance_m = 5e-4;
  double rotation_tolerance_rad = 1e-4;
  /// Expected fraction of outlier points (Magnusson 2009 Eq. 6.8; PCL's default 0.55).
  double outlier_ratio = 0.55;
  /// Target leaves visited per source point (P2D).
  Neighbourhood neighbourhood = Neighbourhood::k7;
  /// Target leaves visited per source cell (D2D): its source cells are larger than the target
  /// leaves, and 27 leaves widen its basin (1 m / 10 deg starts on the real pair; 7 leaves fail
  /// one in ten).
  Neighbourhood d2d_neighbourhood = Neighbourhood::k27;
  /// D2D: how the terms of one source cell's visited target cells combine (D2dMatch).
  D2dMatch d2d_match = D2dMatch::sum;
  /// D2D: how labelled source cells are matched with labelled target cells.
  ClassMatch class_match = ClassMatch::hard;
  /// Longest translation of one Newton step, metres; longer steps are scaled down.
  double max_step_m = 1.0;
  /// Longest rotation of one Newton step, radians.
  double max_step_rad = 0.1;
  /// Armijo backtracking: sufficient-decrease constant and the number of halvings.
  double armijo_c1 = 1e-4;
  int max_line_search_steps = 10;
  /// P2D only: first converge on every coarse_stride-th source point (tolerances x10), then on
  /// all points. 1 = off. Cuts P2D time about 3x at equal accuracy on real scans.
  int coarse_stride = 8;
  /// Threads used by this call (>= 1). The result is bitwise identical for any thread count.
  int num_threads = 1;
  void validate() const;  ///< throws ConfigError naming the field
};

enum class StopReason {
  converged,           ///< step below both tolerances
  max_iterations,      ///< iteration budget used up
  no_correspondences,  ///< no source element near any target cell
  line_search_failed,  ///< no step decreased the cost: at a (numerical) minimum
};
const char* to_string(StopReason r);

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct RegistrationResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  bool converged = false;
  StopReason reason = StopReason::max_iterations;
  int iterations = 0;
  int evaluations = 0;  ///< cost evaluations (iterations plus line-search trials)
  /// NDT score sum -d1 exp(-d2/2 s) over correspondences (higher is better, >= 0).
  double score = 0.0;
  std::size_t num_correspondences = 0;
  std::size_t num_source = 0;  ///< source points (P2D) or source cells (D2D) used
  /// Hessian and gradient of the cost (= -score) at the result w.r.t. the perturbation
  /// (rho, phi) of apply_perturbation: rotation phi about the sensor position (the source origin
  /// in the target frame), then translation rho. Its inverse, scaled, approximates the pose
  /// covariance.
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double time_ms = 0.0;
};

/// Gaussian score constants d1, d2 of Magnusson 2009 Eq. 6.8 for a cell size and outlier ratio.
struct GaussConstants {
  double d1 = 0.0;  ///< negative
  double d2 = 0.0;  ///< positive
};
GaussConstants gauss_constants(double cell_size_m, double outlier_ratio);

/// Applies the perturbation (rho, phi) used by the optimiser: T' = [Exp(phi) R, t + rho], i.e. a
/// rotation about the sensor position t, so rotation and translation stay decoupled however far
/// the scan lies from the target frame's origin.
Eigen::Isometry3d apply_perturbation(const Eigen::Isometry3d& T, const Vector6d& delta);

}  // namespace ndtkit::registration
