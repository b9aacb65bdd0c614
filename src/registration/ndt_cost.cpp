// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/ndt_cost.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/LU>
#include <cmath>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::registration {
namespace {

constexpr std::size_t kGrain = 128;
/// exp(-x) below e^-40 adds nothing in double precision relative to typical scores.
constexpr double kMaxExponent = 40.0;

/// Adds one Gaussian-pair term (the header's formulas) to `acc`.
/// q: rotated source mean relative to the sensor position, C: rotated source covariance,
/// e: transformed mean - mu_target, B: inverse of the combined covariance.
inline void accumulate_d2d_term(const Eigen::Vector3d& q, const Eigen::Matrix3d& C,
                               const Eigen::Vector3d& e, const Eigen::Matrix3d& B,
                               const GaussConstants& k, double weight, bool derivatives,
                               CostEvaluation& acc) {
  const Eigen::Vector3d b = B * e;
  const double s = e.dot(b);
  const double x = 0.5 * k.d2 * s;
  if (!(x < kMaxExponent)) return;
  const double f = weight * k.d1 * std::exp(-x);
  acc.cost += f;
  ++acc.correspondences;
  if (!derivatives) return;
  const Eigen::Vector3d r = q - C * b;
  Vector6d gs;
  gs.head<3>() = 2.0 * b;
  gs.tail<3>() = 2.0 * r.cross(b);
  // W = [I | Wr] with Wr = -hat(r) - C hat(b); 2 W^T B W in blocks.
  const Eigen::Matrix3d hb = lie::hat(b);
  Eigen::Matrix3d Wr = -lie::hat(r);
  Wr.noalias() -= C * hb;
  const Eigen::Matrix3d BWr = B * Wr;
  Eigen::Matrix3d E = b * r.transpose() + r * b.transpose();
  E.diagonal().array() -= 2.0 * b.dot(r);
  E.noalias() += 2.0 * hb * C * hb;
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

/// The P2D case of accumulate_term (C = 0, r = q) written out entry by entry: the hot loop of
/// P2D registration. Same formulas as the header; M = P hat(q), QM = hat(q) M.
inline void accumulate_p2d_term(const Eigen::Vector3d& q, const Eigen::Vector3d& e,
                                const Gaussian& g, const GaussConstants& k, bool derivatives,
                                CostEvaluation& acc) {
  const Eigen::Matrix3d& P = g.icov;
  const Eigen::Vector3d b = P * e;
  const double x = 0.5 * k.d2 * e.dot(b);
  if (!(x < kMaxExponent)) return;
  const double f = k.d1 * std::exp(-x);
  acc.cost += f;
  ++acc.correspondences;
  if (!derivatives) return;
  const double a = -0.5 * k.d2 * f;  // df/ds
  const double ac = a * (-0.5 * k.d2);
  Vector6d gs;
  gs.head<3>() = 2.0 * b;
  gs.tail<3>() = 2.0 * q.cross(b);
  acc.gradient += a * gs;
  Eigen::Matrix3d M;
  M.col(0) = q.z() * P.col(1) - q.y() * P.col(2);
  M.col(1) = q.x() * P.col(2) - q.z() * P.col(0);
  M.col(2) = q.y() * P.col(0) - q.x() * P.col(1);
  Eigen::Matrix3d QM;
  for (int j = 0; j < 3; ++j) QM.col(j) = q.cross(M.col(j));
  const double bq = b.dot(q);
  Matrix6d& H = acc.hessian;  // upper triangle; reduce() mirrors it
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      H(i, j) += 2.0 * a * P(i, j) + ac * gs[i] * gs[j];
      const double E = b[i] * q[j] + q[i] * b[j] - (i == j ? 2.0 * bq : 0.0);
      H(3 + i, 3 + j) += a * (E - 2.0 * QM(i, j)) + ac * gs[3 + i] * gs[3 + j];
    }
    for (int j = 0; j < 3; ++j) H(i, 3 + j) += -2.0 * a * M(i, j) + ac * gs[i] * gs[3 + j];
  }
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
  // Only the upper triangle was accumulated: mirror it.
  out.hessian.triangularView<Eigen::StrictlyLower>() = out.hessian.transpose();
  return out;
}

}  // namespace

CostEvaluation evaluate_p2d(const NdtTarget& target, std::span<const Eigen::Vector3d> points,
                            const Eigen::Isometry3d& T, const RegistrationSettings& settings,
                            bool derivatives) {
  const GaussConstants k = gauss_constants(target.leaf_size(), settings.outlier_ratio);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  const NeighbourView near = target.neighbours(settings.neighbourhood);
  return reduce(points.size(), [&](std::size_t i, CostEvaluation& acc) {
    const Eigen::Vector3d q = R * points[i];  // relative to the sensor position t
    const Eigen::Vector3d x = q + t;
    near.for_each(x, [&](const Gaussian& g) { accumulate_p2d_term(q, x - g.mean, g, k, derivatives, acc); });
  });
}

CostEvaluation evaluate_d2d(const NdtTarget& target, std::span<const Gaussian> source,
                            const Eigen::Isometry3d& T, const RegistrationSettings& settings,
                            bool derivatives) {
  const GaussConstants k = gauss_constants(target.leaf_size(), settings.outlier_ratio);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  const NeighbourView near = target.neighbours(settings.d2d_neighbourhood);
  return reduce(source.size(), [&](std::size_t i, CostEvaluation& acc) {
    const Eigen::Vector3d q = R * source[i].mean;  // relative to the sensor position t
    const Eigen::Vector3d x = q + t;
    const Eigen::Matrix3d C = R * source[i].cov * R.transpose();
    const map::LabelVector ls = map::unpack_label_vector(source[i].label);
    const bool gated = settings.class_match != ClassMatch::off && ls.class_a != 0;
    // The best match: the largest w exp(-d2 s / 2) (d1 < 0, so the lowest cost term).
    const Gaussian* best = nullptr;
    double best_value = 0.0, best_w = 0.0;
    Eigen::Matrix3d best_B;
    near.for_each(x, [&](const Gaussian& g) {
      double w = 1.0;
      if (gated && g.label != 0) {
        const map::LabelVector lt = map::unpack_label_vector(g.label);
        if (settings.class_match == ClassMatch::hard) {
          if (lt.class_a != ls.class_a) return;
        } else {
          w = ls.similarity(lt);
          if (!(w > 0.0)) return;
        }
      }
      const Eigen::Matrix3d B = (C + g.cov).inverse();
      if (!settings.d2d_best_match) {
        accumulate_d2d_term(q, C, x - g.mean, B, k, w, derivatives, acc);
        return;
      }
      const Eigen::Vector3d e = x - g.mean;
      const double value = w * std::exp(-0.5 * k.d2 * e.dot(B * e));
      if (value > best_value) {
        best = &g;
        best_value = value;
        best_w = w;
        best_B = B;
      }
    });
    if (best != nullptr)
      accumulate_d2d_term(q, C, x - best->mean, best_B, k, best_w, derivatives, acc);
  });
}

}  // namespace ndtkit::registration
