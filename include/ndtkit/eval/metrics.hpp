// SPDX-License-Identifier: BSD-3-Clause
// Trajectory and positioning metrics: ROADVIEW D5.7 Eq. 2-7 (registration error, ATE, success) and
// evo-compatible APE/RPE (translation part) with optional SE(3) Umeyama alignment.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

#include "ndtkit/io/trajectory.hpp"

namespace ndtkit::eval {

/// Summary statistics of a list of errors, as evo reports them.
struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0, sse = 0;
};
ErrorStats statistics(const std::vector<double>& errors);

/// The q-quantile (0..1) by the nearest-rank rule: the sorted value at floor(q n), clamped to the
/// last; 0 for no values. Used for median and p95 timings.
double percentile(std::vector<double> values, double q);

/// Least-squares rigid (optionally similarity) transform mapping `from` onto `to`
/// (Umeyama 1991, as in evo's umeyama_alignment): to ~= s R from + t. Returns T with scale folded
/// into the rotation block when with_scale.
Eigen::Affine3d umeyama(const std::vector<Eigen::Vector3d>& from,
                        const std::vector<Eigen::Vector3d>& to, bool with_scale = false);

/// Index pairs (i_ref, i_est) of poses matched by timestamp as evo does: each stamp of the shorter
/// trajectory with the nearest stamp of the longer one, within max_diff_s (stamps sorted).
/// Without stamps, pairs by index (equal lengths required).
std::vector<std::pair<std::size_t, std::size_t>> associate(const io::Trajectory& ref,
                                                           const io::Trajectory& est,
                                                           double max_diff_s = 0.01);

/// Associated pose lists (same length).
struct PosePairs {
  std::vector<Eigen::Isometry3d> ref, est;
};
PosePairs matched(const io::Trajectory& ref, const io::Trajectory& est, double max_diff_s = 0.01);

/// The SE(3) Umeyama alignment of est onto ref positions, applied to est (left-multiplied).
/// InvalidArgument with fewer than 3 pairs (the alignment is not determined).
void align_se3(PosePairs& p);

/// Whether the reference path determines an SE(3) alignment: the spread of its positions along
/// their main axis and across it (square roots of the largest and second eigenvalue of their
/// covariance). Nearly on a line (across < max(0.1 m, 1 % of along)), the rotation about the line
/// is undetermined: an alignment may turn the estimate about it by any angle, and the rotation
/// errors after it mean nothing.
struct AlignmentCheck {
  double spread_along_m = 0.0, spread_across_m = 0.0;
  bool degenerate = false;
};
AlignmentCheck alignment_check(const PosePairs& p);

/// APE, translation part: |t(ref_i^-1 est_i)| per pose.
std::vector<double> ape_translation(const PosePairs& p);

/// RPE, translation part, with consecutive pairs whose path length on the estimate reaches
/// delta_m (evo's filter_pairs_by_path on the estimate): |t((ref_i^-1 ref_j)^-1 (est_i^-1 est_j))|.
std::vector<double> rpe_translation(const PosePairs& p, double delta_m);

/// Positioning evaluation of ROADVIEW D5.7 §3.3.3.
struct PositioningReport {
  std::size_t scans = 0, successful = 0;
  double success_pct = 0.0;
  double ate_pos_m = 0.0, ate_rot_deg = 0.0;                  ///< Eq. 6-7 over all scans
  double ate_pos_success_m = 0.0, ate_rot_success_deg = 0.0;  ///< over successful scans
  std::vector<double> pos_err_m, rot_err_deg;                 ///< Eq. 3-4 per scan
  std::vector<Eigen::Vector3d> err_t;                         ///< t_err per scan, reference frame
  /// Per axis over all scans: RMS and mean of t_err (m) and of R_err's rotation vector (deg),
  /// about x, y, z of the reference lidar frame. With x forward they split an error into
  /// along-track, lateral and height, and into roll, pitch and yaw.
  Eigen::Vector3d rms_pos_axes_m = Eigen::Vector3d::Zero(),
                  mean_pos_axes_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rms_rot_axes_deg = Eigen::Vector3d::Zero(),
                  mean_rot_axes_deg = Eigen::Vector3d::Zero();
};

/// T_err = (T_R^L)^-1 T_R^M T_M^L (Eq. 2) for each matched pose; success when p_err < threshold.
PositioningReport evaluate_positioning(
    const PosePairs& p, const Eigen::Isometry3d& T_ref_map = Eigen::Isometry3d::Identity(),
    double success_threshold_m = 1.0);

}  // namespace ndtkit::eval
