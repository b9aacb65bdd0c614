// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/ndt_cost.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/LU>
#include <array>
#include <cmath>
#include <vector>

#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::registration {
namespace {

constexpr std::size_t kGrain = 128;
/// exp(-x) below e^-40 adds nothing in double precision relative to typical scores.
constexpr double kMaxExponent = 40.0;

/// Adds the gradient and the upper Hessian of one Gaussian-pair term of value f (its weight
/// included) to `acc` (the header's formulas), at b = B e; returns grad s = (2 b, 2 r x b).
/// q: rotated source mean relative to the sensor position, C: rotated source covariance,
/// B: inverse of the combined covariance.
///
/// The hot loop of D2D registration, written out by hand (the formulas stay the header's): the
/// products with hat() are cross products, and of the symmetric blocks (2 B, W_r^T B W_r,
/// hat(b) C hat(b), the outer products) only the upper triangle is formed. With Eigen's whole
/// 3x3 products this function spilled its temporaries to the stack and took 47 % of a D2D
/// evaluation (perf, KITTI).
inline Vector6d add_d2d_derivatives(const Eigen::Vector3d& q, const Eigen::Matrix3d& C,
                                    const Eigen::Vector3d& b, const Eigen::Matrix3d& B,
                                    const GaussConstants& k, double f, CostEvaluation& acc) {
  const Eigen::Vector3d r = q - C * b;
  Vector6d gs;
  gs.head<3>() = 2.0 * b;
  gs.tail<3>() = 2.0 * r.cross(b);
  // M = C hat(b), column j = C (b x e_j); W_r = -hat(r) - M. Plain arrays: Eigen's 3x3
  // temporaries here were stored as scalars and reloaded as pairs, which stalls on store
  // forwarding (perf).
  double M[3][3], W[3][3], BW[3][3];  // [row][column]
  for (int i = 0; i < 3; ++i) {
    M[i][0] = b[2] * C(i, 1) - b[1] * C(i, 2);
    M[i][1] = b[0] * C(i, 2) - b[2] * C(i, 0);
    M[i][2] = b[1] * C(i, 0) - b[0] * C(i, 1);
  }
  W[0][0] = -M[0][0];
  W[0][1] = r[2] - M[0][1];
  W[0][2] = -r[1] - M[0][2];
  W[1][0] = -r[2] - M[1][0];
  W[1][1] = -M[1][1];
  W[1][2] = r[0] - M[1][2];
  W[2][0] = r[1] - M[2][0];
  W[2][1] = -r[0] - M[2][1];
  W[2][2] = -M[2][2];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      BW[i][j] = B(i, 0) * W[0][j] + B(i, 1) * W[1][j] + B(i, 2) * W[2][j];
  const double a = -0.5 * k.d2 * f;  // df/ds
  const double ac = a * (-0.5 * k.d2);
  const double br2 = 2.0 * b.dot(r);
  acc.gradient += a * gs;
  Matrix6d& H = acc.hessian;  // upper triangle; reduce() mirrors it
  for (int j = 0; j < 3; ++j) {
    // hat(b) C hat(b) column j = b x (column j of M)
    const double N[3] = {b[1] * M[2][j] - b[2] * M[1][j], b[2] * M[0][j] - b[0] * M[2][j],
                         b[0] * M[1][j] - b[1] * M[0][j]};
    for (int i = 0; i <= j; ++i) {
      H(i, j) += 2.0 * a * B(i, j) + ac * gs[i] * gs[j];
      // Hrr = 2 W_r^T B W_r + E, E = b r^T + r b^T - 2 (b.r) I + 2 hat(b) C hat(b)
      double Hrr = 2.0 * (W[0][i] * BW[0][j] + W[1][i] * BW[1][j] + W[2][i] * BW[2][j]) +
                   b[i] * r[j] + r[i] * b[j] + 2.0 * N[i];
      if (i == j) Hrr -= br2;
      H(3 + i, 3 + j) += a * Hrr + ac * gs[3 + i] * gs[3 + j];
    }
    for (int i = 0; i < 3; ++i) H(i, 3 + j) += 2.0 * a * BW[i][j] + ac * gs[i] * gs[3 + j];
  }
  return gs;
}

/// One Gaussian-pair term, e = transformed mean - mu_target: its value w d1 exp(-d2 s / 2) at
/// b = B e, or nothing (false) when it is below double precision.
inline bool d2d_term_value(const Eigen::Vector3d& e, const Eigen::Matrix3d& B,
                           const GaussConstants& k, double weight, Eigen::Vector3d& b, double& f) {
  b = B * e;
  const double x = 0.5 * k.d2 * e.dot(b);
  if (!(x < kMaxExponent)) return false;
  f = weight * k.d1 * std::exp(-x);
  return true;
}

/// Adds one Gaussian-pair term of value f at b = B e (and, if asked, its derivatives) to `acc`.
inline void add_d2d_term(const Eigen::Vector3d& q, const Eigen::Matrix3d& C,
                         const Eigen::Vector3d& b, const Eigen::Matrix3d& B,
                         const GaussConstants& k, double f, bool derivatives, CostEvaluation& acc) {
  acc.cost += f;
  ++acc.correspondences;
  if (derivatives) add_d2d_derivatives(q, C, b, B, k, f, acc);
}

/// One D2D source cell's terms against its visited target cells, combined as D2dMatch::best
/// (the lowest term) or D2dMatch::soft (c = S2 / S1 with S1 = sum f_j, S2 = sum f_j^2).
/// Soft derivatives, from those of the terms (g_j, H_j; G1 = sum g_j):
///     grad c = sum a_j g_j,  a_j = (2 f_j - c) / S1
///     H c    = sum a_j H_j + (2 sum g_j g_j^T - G1 grad c^T - grad c G1^T) / S1
/// (derived here; a test checks them against central differences). A term's derivatives are
/// linear in its value, so sum a_j g_j and sum a_j H_j take one add_d2d_derivatives per term
/// with value a_j f_j, once c is known: the terms are kept until then.
///
/// One CellTerms serves every source cell of a reduce() chunk (start() before each cell), so the
/// overflow buffer of a cell with more than 32 terms is allocated once per chunk, not per cell.
/// D2dMatch::sum needs no CellTerms: each term goes straight into the sum.
class CellTerms {
 public:
  /// A new source cell whose terms combine as `match` (best or soft).
  void start(D2dMatch match) {
    best_ = match == D2dMatch::best;
    n_ = 0;
    overflow_.clear();
  }
  void offer(const Eigen::Vector3d& e, const Eigen::Matrix3d& B, const GaussConstants& k,
             double w) {
    Term t;
    if (!d2d_term_value(e, B, k, w, t.b, t.f)) return;
    t.B = B;
    if (best_) {
      if (n_ == 0 || t.f < local_[0].f) local_[0] = t;
      n_ = 1;
    } else if (n_ < local_.size()) {
      local_[n_++] = t;
    } else {
      overflow_.push_back(t);
      ++n_;
    }
  }
  /// Adds the cell's combined term (and, if asked, its derivatives) to `acc`.
  void finish(const Eigen::Vector3d& q, const Eigen::Matrix3d& C, const GaussConstants& k,
              bool derivatives, CostEvaluation& acc) const {
    if (best_) {
      if (n_ > 0) add_d2d_term(q, C, local_[0].b, local_[0].B, k, local_[0].f, derivatives, acc);
    } else {
      finish_soft(q, C, k, derivatives, acc);
    }
  }

 private:
  void finish_soft(const Eigen::Vector3d& q, const Eigen::Matrix3d& C, const GaussConstants& k,
                   bool derivatives, CostEvaluation& acc) const {
    double s1 = 0.0, s2 = 0.0;
    for (std::size_t j = 0; j < n_; ++j) {
      s1 += term(j).f;
      s2 += term(j).f * term(j).f;
    }
    if (n_ == 0 || !(s1 < 0.0)) return;
    const double c = s2 / s1;
    acc.cost += c;
    acc.correspondences += n_;
    if (!derivatives) return;
    CostEvaluation scaled;  // gradient sum a_j g_j, Hessian sum a_j H_j
    Vector6d g1 = Vector6d::Zero();
    Matrix6d gg = Matrix6d::Zero();
    for (std::size_t j = 0; j < n_; ++j) {
      const Term& t = term(j);
      const Vector6d gs =
          add_d2d_derivatives(q, C, t.b, t.B, k, (2.0 * t.f - c) / s1 * t.f, scaled);
      const Vector6d g = (-0.5 * k.d2 * t.f) * gs;  // g_j = df/ds grad s
      g1 += g;
      gg.selfadjointView<Eigen::Upper>().rankUpdate(g);
    }
    const Vector6d& grad = scaled.gradient;
    acc.gradient += grad;
    // Upper triangles only: reduce() mirrors the sum.
    acc.hessian += scaled.hessian;
    acc.hessian.noalias() += (2.0 * gg - g1 * grad.transpose() - grad * g1.transpose()) / s1;
  }

  struct Term {
    Eigen::Vector3d b;  // B e
    Eigen::Matrix3d B;
    double f;  // the term's value, weight included
  };
  const Term& term(std::size_t j) const {
    return j < local_.size() ? local_[j] : overflow_[j - local_.size()];
  }

  std::array<Term, 32> local_;  // left uninitialised: only the first n_ are read
  std::vector<Term> overflow_;  // EA-NDT leaves can hold several cells each
  std::size_t n_ = 0;
  bool best_ = false;
};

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

/// No per-chunk scratch (P2D).
struct NoScratch {};

/// Deterministic parallel sum over [0, n) of body(i, acc, scratch): the split tree does not
/// depend on the thread count, so the result is bitwise identical for any number of threads.
/// Each chunk gets its own default-constructed Scratch, reused for all of the chunk's items.
template <typename Scratch, typename Body>
CostEvaluation reduce(std::size_t n, const Body& body) {
  CostEvaluation out = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), CostEvaluation{},
      [&](const tbb::blocked_range<std::size_t>& range, CostEvaluation acc) {
        Scratch scratch;
        for (std::size_t i = range.begin(); i != range.end(); ++i) body(i, acc, scratch);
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
  return reduce<NoScratch>(points.size(), [&](std::size_t i, CostEvaluation& acc, NoScratch&) {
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
  return reduce<CellTerms>(source.size(), [&](std::size_t i, CostEvaluation& acc, CellTerms& cell) {
    const Eigen::Vector3d q = R * source[i].mean;  // relative to the sensor position t
    const Eigen::Vector3d x = q + t;
    const Eigen::Matrix3d C = R * source[i].cov * R.transpose();
    const map::LabelVector ls = map::unpack_label_vector(source[i].label);
    const bool gated = settings.class_match != ClassMatch::off && ls.class_a != 0;
    const bool combined = settings.d2d_match != D2dMatch::sum;
    if (combined) cell.start(settings.d2d_match);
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
      if (combined) {
        cell.offer(x - g.mean, B, k, w);
        return;
      }
      Eigen::Vector3d b;
      double f;
      if (d2d_term_value(x - g.mean, B, k, w, b, f))
        add_d2d_term(q, C, b, B, k, f, derivatives, acc);
    });
    if (combined) cell.finish(q, C, k, derivatives, acc);
  });
}

}  // namespace ndtkit::registration
