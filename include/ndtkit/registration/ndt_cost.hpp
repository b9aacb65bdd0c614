// SPDX-License-Identifier: BSD-3-Clause
// The NDT costs with analytic gradient and Hessian w.r.t. the perturbation delta = (rho, phi) of
// apply_perturbation: p' = Exp(phi) (T p - t) + t + rho (rotation about the sensor position t),
// evaluated at delta = 0.
//
//  P2D (Magnusson 2009 Eq. 6.9-6.13): per point p and target cell (mu, Sigma):
//      e = T p - mu,   s = e^T Sigma^-1 e,   f = d1 exp(-d2 s / 2)
//  D2D (Stoyanov et al. 2012, Eq. 4-6): per source cell (mu_i, C_i) and target cell (mu_j, C_j):
//      e = R mu_i + t - mu_j,   B = (R C_i R^T + C_j)^-1,   s = e^T B e,   f = d1 exp(-d2 s / 2)
//  The cost is sum f (d1 < 0): minimising it maximises the NDT score. P2D is D2D with C_i = 0.
//  Derivatives of s (q = R mu_i, the transformed point relative to the sensor position; C =
//  R C_i R^T, b = B e, r = q - C b):
//      ds/drho = 2 b,  ds/dphi = 2 r x b
//      d2s = 2 W^T B W + [0 0; 0 E],  W = [I | -hat(r) - C hat(b)],
//      E = b r^T + r b^T - 2 (b.r) I + 2 hat(b) C hat(b)
//  and for f: grad f = -d2/2 f grad s,  H f = -d2/2 f (H s - d2/2 grad s grad s^T).
//  (Derived here for this parameterisation; tests check both against central differences.)
#pragma once

#include <Eigen/Core>
#include <span>

#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::registration {

struct CostEvaluation {
  double cost = 0.0;
  Vector6d gradient = Vector6d::Zero();
  Matrix6d hessian = Matrix6d::Zero();
  std::size_t correspondences = 0;
};

/// P2D cost of source points (source frame) under T_target_source.
CostEvaluation evaluate_p2d(const NdtTarget& target, std::span<const Eigen::Vector3d> points,
                            const Eigen::Isometry3d& T_target_source,
                            const RegistrationSettings& settings, bool derivatives = true);

/// D2D cost of source Gaussians (source frame) under T_target_source.
CostEvaluation evaluate_d2d(const NdtTarget& target, std::span<const Gaussian> source,
                            const Eigen::Isometry3d& T_target_source,
                            const RegistrationSettings& settings, bool derivatives = true);

}  // namespace ndtkit::registration
