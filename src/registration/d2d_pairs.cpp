// SPDX-License-Identifier: BSD-3-Clause
#include "d2d_pairs.hpp"

#include <algorithm>
#include <cmath>

namespace ndtkit::registration::detail {
namespace {

// The pair loops are compiled for AVX-512, AVX2 and baseline x86-64, picked at load time. The
// sums are the same on each: pair p adds to lane p % 8 (derivative_sums) and the file is
// compiled with -ffp-contract=off (no fused multiply-adds; src/CMakeLists.txt).
// Defining NDTKIT_SIMD_CLONES when compiling (e.g. empty: baseline only) overrides the choice.
#ifndef NDTKIT_SIMD_CLONES
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NDTKIT_SIMD_CLONES [[gnu::target_clones("avx512f", "avx2", "default")]]
#else
#define NDTKIT_SIMD_CLONES
#endif
#endif

// Upper-triangle indices of a symmetric 3x3 matrix stored as 6 values (00 01 02 11 12 22).
constexpr int kSym[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

/// S^-1 (by cofactors) in place of S, b = S^-1 e in place of e, and x = d2/2 e^T b.
NDTKIT_SIMD_CLONES void invert_and_solve(std::size_t n, double* __restrict s0,
                                         double* __restrict s1, double* __restrict s2,
                                         double* __restrict s3, double* __restrict s4,
                                         double* __restrict s5, double* __restrict e0,
                                         double* __restrict e1, double* __restrict e2,
                                         double* __restrict x, double half_d2) {
#pragma omp simd
  for (std::size_t p = 0; p < n; ++p) {
    const double a00 = s0[p], a01 = s1[p], a02 = s2[p], a11 = s3[p], a12 = s4[p], a22 = s5[p];
    const double c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22,
                 c02 = a01 * a12 - a02 * a11, c11 = a00 * a22 - a02 * a02,
                 c12 = a01 * a02 - a00 * a12, c22 = a00 * a11 - a01 * a01;
    const double id = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02);
    const double B00 = c00 * id, B01 = c01 * id, B02 = c02 * id, B11 = c11 * id, B12 = c12 * id,
                 B22 = c22 * id;
    const double v0 = e0[p], v1 = e1[p], v2 = e2[p];
    const double b0 = B00 * v0 + B01 * v1 + B02 * v2;
    const double b1 = B01 * v0 + B11 * v1 + B12 * v2;
    const double b2 = B02 * v0 + B12 * v1 + B22 * v2;
    x[p] = half_d2 * (v0 * b0 + v1 * b1 + v2 * b2);
    e0[p] = b0;
    e1[p] = b1;
    e2[p] = b2;
    s0[p] = B00;
    s1[p] = B01;
    s2[p] = B02;
    s3[p] = B11;
    s4[p] = B12;
    s5[p] = B22;
  }
}

/// The derivatives of ndt_cost.hpp for every pair, scaled by coef (the grad s grad s^T part of
/// the Hessian by outer), summed: A[0..5] gradient,
/// A[6 + hessian_index(i, j)] the Hessian's upper triangle. M = C hat(b), W_r = -hat(r) - M.
/// kGs: also store grad s of each pair in gs_out.
template <bool kGs>
[[gnu::always_inline]] inline void derivative_sums(
    std::size_t n, const double* __restrict q0, const double* __restrict q1,
    const double* __restrict q2, const double* __restrict c0, const double* __restrict c1,
    const double* __restrict c2, const double* __restrict c3, const double* __restrict c4,
    const double* __restrict c5, const double* __restrict b0, const double* __restrict b1,
    const double* __restrict b2, const double* __restrict B0, const double* __restrict B1,
    const double* __restrict B2, const double* __restrict B3, const double* __restrict B4,
    const double* __restrict B5, const double* __restrict coef, const double* __restrict outer,
    double d2, double* __restrict g0, double* __restrict g1, double* __restrict g2,
    double* __restrict g3, double* __restrict g4, double* __restrict g5, double A[27]) {
  // Pair p adds to lane p % kLanes, and the lanes are summed in order at the end: the sums do not
  // depend on the vector width the compiler picks.
  constexpr std::size_t kLanes = 8;
  double acc[27][kLanes] = {};
  for (std::size_t base = 0; base < n; base += kLanes) {
    const std::size_t lanes = std::min(kLanes, n - base);
#pragma omp simd
    for (std::size_t l = 0; l < lanes; ++l) {
      const std::size_t p = base + l;
      const double cv[6] = {c0[p], c1[p], c2[p], c3[p], c4[p], c5[p]};
      const double Bv[6] = {B0[p], B1[p], B2[p], B3[p], B4[p], B5[p]};
      const double b[3] = {b0[p], b1[p], b2[p]};
      const double q[3] = {q0[p], q1[p], q2[p]};
      double r[3];
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i) {
        r[i] = q[i] - (cv[kSym[i][0]] * b[0] + cv[kSym[i][1]] * b[1] + cv[kSym[i][2]] * b[2]);
      }
      const double gs[6] = {2.0 * b[0],
                            2.0 * b[1],
                            2.0 * b[2],
                            2.0 * (r[1] * b[2] - r[2] * b[1]),
                            2.0 * (r[2] * b[0] - r[0] * b[2]),
                            2.0 * (r[0] * b[1] - r[1] * b[0])};
      if constexpr (kGs) {
        g0[p] = gs[0];
        g1[p] = gs[1];
        g2[p] = gs[2];
        g3[p] = gs[3];
        g4[p] = gs[4];
        g5[p] = gs[5];
      }
      double M[3][3], W[3][3], BW[3][3];
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i) {
        M[i][0] = b[2] * cv[kSym[i][1]] - b[1] * cv[kSym[i][2]];
        M[i][1] = b[0] * cv[kSym[i][2]] - b[2] * cv[kSym[i][0]];
        M[i][2] = b[1] * cv[kSym[i][0]] - b[0] * cv[kSym[i][1]];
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
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i) {
#pragma GCC unroll 3
        for (int j = 0; j < 3; ++j) {
          BW[i][j] = Bv[kSym[i][0]] * W[0][j] + Bv[kSym[i][1]] * W[1][j] + Bv[kSym[i][2]] * W[2][j];
        }
      }
      const double a = -0.5 * d2 * coef[p];                    // df/ds
      const double ac = (-0.5 * d2 * outer[p]) * (-0.5 * d2);  // = a (-d2/2) where outer = coef
      const double br2 = 2.0 * (b[0] * r[0] + b[1] * r[1] + b[2] * r[2]);
#pragma GCC unroll 6
      for (int i = 0; i < 6; ++i) acc[i][l] += a * gs[i];
#pragma GCC unroll 3
      for (int j = 0; j < 3; ++j) {
        // hat(b) C hat(b) column j = b x (column j of M)
        const double N[3] = {b[1] * M[2][j] - b[2] * M[1][j], b[2] * M[0][j] - b[0] * M[2][j],
                             b[0] * M[1][j] - b[1] * M[0][j]};
#pragma GCC unroll 3
        for (int i = 0; i <= j; ++i) {
          acc[6 + hessian_index(i, j)][l] += 2.0 * a * Bv[kSym[i][j]] + ac * gs[i] * gs[j];
          // Hrr = 2 W_r^T B W_r + E, E = b r^T + r b^T - 2 (b.r) I + 2 hat(b) C hat(b)
          double Hrr = 2.0 * (W[0][i] * BW[0][j] + W[1][i] * BW[1][j] + W[2][i] * BW[2][j]) +
                       b[i] * r[j] + r[i] * b[j] + 2.0 * N[i];
          if (i == j) Hrr -= br2;
          acc[6 + hessian_index(3 + i, 3 + j)][l] += a * Hrr + ac * gs[3 + i] * gs[3 + j];
        }
#pragma GCC unroll 3
        for (int i = 0; i < 3; ++i) {
          acc[6 + hessian_index(i, 3 + j)][l] += 2.0 * a * BW[i][j] + ac * gs[i] * gs[3 + j];
        }
      }
    }
  }
  for (int i = 0; i < 27; ++i) {
    for (std::size_t l = 0; l < kLanes; ++l) A[i] += acc[i][l];
  }
}

/// The arrays derivative_sums() reads, and where it writes grad s (null: nowhere).
struct PairArrays {
  const double *q[3], *c[6], *b[3], *B[6], *coef, *outer;
  double* gs[6];
};

template <bool kGs>
[[gnu::always_inline]] inline void sums_of(std::size_t n, const PairArrays& a, double d2,
                                           double A[27]) {
  derivative_sums<kGs>(n, a.q[0], a.q[1], a.q[2], a.c[0], a.c[1], a.c[2], a.c[3], a.c[4], a.c[5],
                       a.b[0], a.b[1], a.b[2], a.B[0], a.B[1], a.B[2], a.B[3], a.B[4], a.B[5],
                       a.coef, a.outer, d2, a.gs[0], a.gs[1], a.gs[2], a.gs[3], a.gs[4], a.gs[5],
                       A);
}
NDTKIT_SIMD_CLONES void sums_with_gs(std::size_t n, const PairArrays& a, double d2, double A[27]) {
  sums_of<true>(n, a, d2, A);
}
NDTKIT_SIMD_CLONES void sums_only(std::size_t n, const PairArrays& a, double d2, double A[27]) {
  sums_of<false>(n, a, d2, A);
}

}  // namespace

void D2dPairs::reserve(std::size_t n) {
  if (n > capacity_) grow(n);
}

void D2dPairs::grow(std::size_t capacity) {
  auto bigger = std::make_unique_for_overwrite<double[]>(kFields * capacity);
  for (int i = 0; i < kFields; ++i) std::copy(field(i), field(i) + n_, bigger.get() + i * capacity);
  buffer_ = std::move(bigger);
  capacity_ = capacity;
}

void D2dPairs::begin_cell(const Eigen::Vector3d& q, const Eigen::Matrix3d& C) {
  cell_begin_.push_back(n_);
  for (int i = 0; i < 3; ++i) cell_q_[i] = q[i];
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) cell_c_[kSym[i][j]] = C(i, j);
}

void D2dPairs::add(const Eigen::Vector3d& e, const Eigen::Matrix3d& S, double w) {
  if (n_ == capacity_) grow(std::max<std::size_t>(64, 2 * capacity_));
  const std::size_t p = n_++;
  double* const base = buffer_.get() + p;
  const std::size_t cap = capacity_;
  for (int i = 0; i < 3; ++i) {
    base[(kQ + i) * cap] = cell_q_[i];
    base[(kE + i) * cap] = e[i];
  }
  for (int i = 0; i < 6; ++i) base[(kC + i) * cap] = cell_c_[i];
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) base[(kS + kSym[i][j]) * cap] = S(i, j);
  base[kW * cap] = w;
}

void D2dPairs::values(const GaussConstants& k, double max_exponent) {
  double* s = field(kS);
  double* e = field(kE);
  double* f = field(kF);
  const double* w = field(kW);
  const std::size_t c = capacity_;
  invert_and_solve(n_, s, s + c, s + 2 * c, s + 3 * c, s + 4 * c, s + 5 * c, e, e + c, e + 2 * c, f,
                   0.5 * k.d2);
  for (std::size_t p = 0; p < n_; ++p) {  // libm's exp: one scalar call per pair
    const double x = f[p];
    f[p] = x < max_exponent ? w[p] * k.d1 * std::exp(-x) : 0.0;  // NaN: no term
  }
}

void D2dPairs::derivatives(const GaussConstants& k, const double* coef, const double* outer,
                           PairSums& out, double* gs) const {
  PairArrays a{};
  for (int i = 0; i < 3; ++i) {
    a.q[i] = field(kQ + i);
    a.b[i] = field(kE + i);
  }
  for (int i = 0; i < 6; ++i) {
    a.c[i] = field(kC + i);
    a.B[i] = field(kS + i);
    a.gs[i] = gs ? gs + i * n_ : nullptr;
  }
  a.coef = coef;
  a.outer = outer ? outer : coef;
  double A[27] = {};
  (gs ? sums_with_gs : sums_only)(n_, a, k.d2, A);
  for (int i = 0; i < 6; ++i) out.gradient[i] += A[i];
  for (int i = 0; i < 21; ++i) out.hessian[i] += A[6 + i];
}

}  // namespace ndtkit::registration::detail
