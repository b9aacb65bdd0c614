// SPDX-License-Identifier: BSD-3-Clause
// The NDT-OM sensor model for a ray through a cell that holds a Gaussian (Saarinen et al. (IROS
// 2013) §III-C, Eq. 4-8) and the L2 similarity of two Gaussians (Saarinen et al. (IROS 2013) Eq.
// 10).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace ndtkit::ndtom {

/// Maximum of the Gaussian likelihood along the line x(t) = origin + l t (Saarinen et al. (IROS
/// 2013) Eq. 4-6) and the end-point likelihood of that maximum (Eq. 7).
struct RayLikelihood {
  double L = 0.0;      ///< L_i = max_t exp(-1/2 (x(t) - mu)' P^-1 (x(t) - mu))      (Eq. 5-6)
  double L_e = 0.0;    ///< L_i^e = exp(-1/2 |x(t^) - z|^2 / sigma_s^2)               (Eq. 7)
  double t_hat = 0.0;  ///< arg max, metres along l from origin
};

/// `dir` must be a unit vector (Eq. 4's l), `icov` the inverse covariance P^-1 of the cell.
/// dp/dt = 0 gives t^ = l' P^-1 (mu - l0) / (l' P^-1 l).
inline RayLikelihood ray_likelihood(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                    const Eigen::Vector3d& z, const Eigen::Vector3d& mean,
                                    const Eigen::Matrix3d& icov, double sigma_s) {
  RayLikelihood r;
  const Eigen::Vector3d Pl = icov * dir;
  const double denom = dir.dot(Pl);
  r.t_hat = denom > 0 ? Pl.dot(mean - origin) / denom : 0.0;
  const Eigen::Vector3d x = origin + r.t_hat * dir;
  const Eigen::Vector3d d = x - mean;
  r.L = std::exp(-0.5 * d.dot(icov * d));
  r.L_e = std::exp(-0.5 * (x - z).squaredNorm() / (sigma_s * sigma_s));
  return r;
}

/// Occupancy evidence for a cell holding a Gaussian that a ray passes through (Eq. 8, first
/// case): p(m = 1 | z, m) = 0.5 - eta L (1 - L_e). `eta` in (0, 0.5] keeps p in [0, 0.5].
inline double occupied_cell_evidence(const RayLikelihood& r, double eta) {
  return 0.5 - eta * r.L * (1.0 - r.L_e);
}

/// Log-odds log(p / (1 - p)) of an occupancy probability.
inline double logit(double p) { return std::log(p / (1.0 - p)); }

/// L2 similarity of two Gaussians, exp(-1/2 (mu1 - mu2)' (P1 + P2)^-1 (mu1 - mu2)) in [0, 1]
/// (Saarinen et al. (IROS 2013) Eq. 10).
inline double l2_similarity(const Eigen::Vector3d& mu1, const Eigen::Matrix3d& P1,
                            const Eigen::Vector3d& mu2, const Eigen::Matrix3d& P2) {
  const Eigen::Vector3d d = mu1 - mu2;
  const Eigen::Matrix3d S = P1 + P2;
  return std::exp(-0.5 * d.dot(S.ldlt().solve(d)));
}

/// The isotropic floor (0.0025 res^2) added to a voxel Gaussian's covariance wherever it is
/// inverted or compared, so one- and two-point cells and flat planes stay well conditioned (ours;
/// docs/ndtom.md, deviations).
inline Eigen::Matrix3d covariance_floor(double resolution_m) {
  return 0.0025 * resolution_m * resolution_m * Eigen::Matrix3d::Identity();
}

}  // namespace ndtkit::ndtom
