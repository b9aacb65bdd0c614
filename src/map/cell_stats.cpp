// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/cell_stats.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>

#include "ndtkit/core/error.hpp"

namespace ndtkit::map {

void CellStats::add(const Eigen::Vector3d& z, double intensity) {
  // Welford's update. 1 / count does not depend on the mean, so its division runs beside the
  // previous point's update instead of in its chain (four divisions per point were a third of
  // a source NDT's build, perf).
  ++count;
  const double w = 1.0 / count;
  const Eigen::Vector3d d = z - mean;
  mean += d * w;
  scatter += d * (z - mean).transpose();
  intensity_mean += (intensity - intensity_mean) * w;
}

void CellStats::merge(const CellStats& other) {
  if (other.count == 0) return;
  if (count == 0) {
    *this = other;
    return;
  }
  const double m = count, n = other.count, mn = m + n;
  const Eigen::Vector3d d = mean - other.mean;
  scatter += other.scatter + (m * n / mn) * d * d.transpose();  // Eq. 2
  mean = (m * mean + n * other.mean) / mn;                      // Eq. 1
  intensity_mean = (m * intensity_mean + n * other.intensity_mean) / mn;
  count += other.count;
}

void CellStats::subtract(const CellStats& part) {
  if (part.count == 0) return;
  if (part.count > count)
    throw InvalidArgument("CellStats::subtract: the part is larger than the cell");
  if (part.count == count) {
    *this = CellStats{};
    return;
  }
  const double n = count, m = part.count, r = n - m;
  const Eigen::Vector3d rest_mean = (n * mean - m * part.mean) / r;  // Eq. 1 solved for T_rest
  const Eigen::Vector3d d = rest_mean - part.mean;
  scatter -= part.scatter + (r * m / n) * d * d.transpose();  // Eq. 2 solved for S_rest
  intensity_mean = (n * intensity_mean - m * part.intensity_mean) / r;
  mean = rest_mean;
  count -= part.count;
}

Eigen::Matrix3d CellStats::covariance() const {
  if (count < 2) return Eigen::Matrix3d::Zero();
  return scatter / static_cast<double>(count - 1);
}

CellStats CellStats::from_moments(std::uint32_t count, const Eigen::Vector3d& mean,
                                  const Eigen::Matrix3d& covariance, double intensity_mean) {
  CellStats s;
  s.count = count;
  s.mean = mean;
  s.scatter = count >= 2 ? Eigen::Matrix3d(covariance * static_cast<double>(count - 1))
                         : Eigen::Matrix3d::Zero();
  s.intensity_mean = intensity_mean;
  return s;
}

Eigen::Matrix3d regularize_covariance(const Eigen::Matrix3d& cov, double min_eigen_ratio,
                                      double absolute_floor) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(cov);
  Eigen::Vector3d ev = es.eigenvalues();
  const double floor = std::max(ev.maxCoeff() * min_eigen_ratio, absolute_floor);
  for (int i = 0; i < 3; ++i) ev[i] = std::max(ev[i], floor);
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace ndtkit::map
