// SPDX-License-Identifier: BSD-3-Clause
// Exact sufficient statistics of the points in one NDT cell, mergeable without the points.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace ndtkit::map {

struct CellStats {
  std::uint32_t count = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();     ///< metres, map frame
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();  ///< S = sum (z - mean)(z - mean)^T, m^2
  double intensity_mean = 0.0;

  /// Adds one point (Welford's update, the n = 1 case of merge()).
  void add(const Eigen::Vector3d& z, double intensity);

  /// Exact merge of two point sets (Saarinen et al. (IROS 2013) Eq. 1-2):
  ///   mean_{1,m+n} = (T_{1,m} + T_{m+1,m+n}) / (m + n)                         (Eq. 1)
  ///   S_{1,m+n} = S_{1,m} + S_{m+1,m+n} + m/(n(m+n)) (n/m T_1 - T_2)(n/m T_1 - T_2)^T (Eq. 2)
  /// with T the point sums; the last term equals m n/(m+n) (mean_1 - mean_2)(...)^T.
  void merge(const CellStats& other);

  /// Exact inverse of merge(): removes a subset `part` that was merged in before (the sliding
  /// window's oldest scan). Eq. 1-2 solved for the remaining set; `part.count` must not exceed
  /// `count` (InvalidArgument otherwise). Removing everything leaves an empty cell.
  void subtract(const CellStats& part);

  /// Unbiased sample covariance S / (n - 1); zero for n < 2.
  Eigen::Matrix3d covariance() const;

  /// Rebuilds the statistics from a stored covariance (inverse of covariance()).
  static CellStats from_moments(std::uint32_t count, const Eigen::Vector3d& mean,
                                const Eigen::Matrix3d& covariance, double intensity_mean);
};

/// Regularises a covariance so that near-planar or linear cells stay invertible: every eigenvalue
/// below `min_eigen_ratio` times the largest is raised to that floor (Magnusson 2009, §6.2).
/// An all-zero covariance becomes `absolute_floor` times identity.
Eigen::Matrix3d regularize_covariance(const Eigen::Matrix3d& cov, double min_eigen_ratio,
                                      double absolute_floor = 1e-6);

}  // namespace ndtkit::map
