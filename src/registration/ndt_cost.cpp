// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/ndt_cost.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/LU>
#include <cmath>

#include "ndtkit/core/lie.hpp"

namespace ndtkit::registration {
namespace {

constexpr std::size_t kGrain = 128;
/// exp(-x) below e^-40 adds nothing in double precision relative to typical scores.
constexpr double kMaxExponent = 40.0;

/// Adds one Gaussian-pair term (the header's formulas) to `acc`.
/// q: transformed source mean/point, C: rotated source covariance (zero for P2D),
/// e: q - mu_target, B: inverse of the combined covariance.
inline void accumulate_term(const Eigen::Vector3d& q, const Eigen::Matrix3d& C,
                            const Eigen::Vector3d& e, const Eigen::Matrix3d& B,
                            const GaussConstants& k, bool derivatives, bool p2d,
                            CostEvaluation& acc) {
  const Eigen::Vector3d b = B * e;
  const double s = e.dot(b);
  const double x = 0.5 * k.d2 * s;
  if (!(x < kMaxExponent)) return;
  const double f = k.d1 * std::exp(-x);
  acc.cost += f;
  ++acc.correspondences;
  if (!derivatives) return;
  const Eigen::Vector3d r = p2d ? q : Eigen::Vector3d(q - C * b);
  Vector6d gs;
  gs.head<3>() = 2.0 * b;
  gs.tail<3>() = 2.0 * r.cross(b);
  // W = [I | Wr] with Wr = -hat(r) - C hat(b); 2 W^T B W in blocks.
  const Eigen::Matrix3d hb = lie::hat(b);
  Eigen::Matrix3d Wr = -lie::hat(r);
  if (!p2d) Wr.noalias() -= C * hb;
  const Eigen::Matrix3d BWr = B * Wr;
  Eigen::Matrix3d E = b * r.transpose() + r * b.transpose();
  E.diagonal().array() -= 2.0 * b.dot(r);
  if (!p2d) E.noalias() += 2.0 * hb * C * hb;
  Eigen::Matrix3d Hrr = 2.0 * Wr.transpose() * BWr + E;
  const double a = -0.5 * k.d2 * f;  // df/ds
  const double c = -0.5 * k.d2;
  acc.gradient += a * gs;
  Matrix6d& H = acc.hessian;
  // Only the upper triangle is accumulated; finish_hessian() mirrors it.
  H.topLeftCorner<3, 3>().noalias() += a * (2.0 * B + c * gs.head<3>() * gs.head<3>().transpose());
  H.topRightCorner<3, 3>().noalias() += a * (2.0 * BWr + c * gs.head<3>() * gs.tail<3>().transpose());
  H.bottomRightCorner<3, 3>().noalias() += a * (Hrr + c * gs.tail<3>() * gs.tail<3>().transpose());
}

inline void add(CostEvaluation& a, const CostEvaluation& b) {
  a.cost += b.cost;
  a.gradient += b.gradient;
  a.hessian += b.hessian;
  a.correspondences += b.correspondences;
}

/// Deterministic parallel sum over [0, n): the split tree does not depend on the thread count,
/// so the result is bitwise identical for any number of threads.
template <typename Body>
CostEvaluation reduce(std::size_t n, const Body& body) {
  CostEvaluation out = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), CostEvaluation{},
      [&](const tbb::blocked_range<std::size_t>& range, CostEvaluation acc) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) body(i, acc);
        return acc;
      },
      [](CostEvaluation a, const CostEvaluation& b) {
        add(a, b);
        return a;
      });
  // Mirror the accumulated upper blocks into the lower-left block.
  out.hessian.bottomLeftCorner<3, 3>() = out.hessian.topRightCorner<3, 3>().transpose();
  return out;
}

}  // namespace

CostEvaluation evaluate_p2d(const NdtTarget& target, std::span<const Eigen::Vector3d> points,
                            const Eigen::Isometry3d& T, const RegistrationSettings& settings,
                            bool derivatives) {
  const GaussConstants k = gauss_constants(target.leaf_size(), settings.outlier_ratio);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  const Eigen::Matrix3d zero = Eigen::Matrix3d::Zero();
  return reduce(points.size(), [&](std::size_t i, CostEvaluation& acc) {
    const Eigen::Vector3d q = R * points[i] + t;
    target.for_each_near(q, settings.neighbourhood, [&](const Gaussian& g) {
      accumulate_term(q, zero, q - g.mean, g.icov, k, derivatives, true, acc);
    });
  });
}

CostEvaluation evaluate_d2d(const NdtTarget& target, std::span<const Gaussian> source,
                            const Eigen::Isometry3d& T, const RegistrationSettings& settings,
                            bool derivatives) {
  const GaussConstants k = gauss_constants(target.leaf_size(), settings.outlier_ratio);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  return reduce(source.size(), [&](std::size_t i, CostEvaluation& acc) {
    const Eigen::Vector3d q = R * source[i].mean + t;
    const Eigen::Matrix3d C = R * source[i].cov * R.transpose();
    target.for_each_near(q, settings.neighbourhood, [&](const Gaussian& g) {
      const Eigen::Matrix3d B = (C + g.cov).inverse();
      accumulate_term(q, C, q - g.mean, B, k, derivatives, false, acc);
    });
  });
}

}  // namespace ndtkit::registration
