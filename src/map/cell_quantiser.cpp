// SPDX-License-Identifier: BSD-3-Clause
#include "cell_quantiser.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "ndtkit/core/error.hpp"

namespace ndtkit::map {
namespace {

/// Eigenvalue code k >= 1 stands for 2^(k / steps - 64) m^2; code 0 for zero.
constexpr int kEigenOctaveFloor = 64;
/// Eigenvalues below this share of the largest are raised to it: smaller ones are float noise of
/// the stored covariance (about 1e-7 of the largest), and registration floors them at
/// min_eigen_ratio (1e-2 by default) anyway.
constexpr double kEigenFloorRatio = 1.0 / 65536.0;
/// The range of the three stored quaternion components (cell_quantiser.hpp).
const double kStoredRange = std::sqrt(1.0 - kQuaternionDropAt * kQuaternionDropAt);

// The rules below pick by thresholds, not by the largest or smallest component: near a tie
// (a normal between two axes) "the largest" flips under rounding, a threshold far from the tie
// does not.

/// A unit vector orthogonal to unit `n`, from the first axis with |n_i| < 0.6 (one always is).
Eigen::Vector3d orthogonal(const Eigen::Vector3d& n) {
  int i = 0;
  while (i < 2 && std::abs(n[i]) >= 0.6) ++i;
  const Eigen::Vector3d a = Eigen::Vector3d::Unit(i);
  return (a - a.dot(n) * n).normalized();
}

/// `v` or -v, whichever has its first component with |v_i| >= 0.5 (one always is) positive.
Eigen::Vector3d positive(const Eigen::Vector3d& v) {
  int i = 0;
  while (i < 2 && std::abs(v[i]) < 0.5) ++i;
  return v[i] < 0.0 ? Eigen::Vector3d(-v) : v;
}

/// A rotation whose columns are the eigenvectors of V (ascending eigenvalues), made unique: signs
/// fixed, and a basis fixed by rule inside a plane of equal (quantised) eigenvalues.
Eigen::Matrix3d canonical_frame(const Eigen::Matrix3d& V, const std::array<std::uint16_t, 3>& e) {
  if (e[0] == e[2]) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R;
  if (e[0] == e[1]) {
    const Eigen::Vector3d c2 = positive(V.col(2)), c0 = orthogonal(c2);
    R << c0, c2.cross(c0), c2;
  } else if (e[1] == e[2]) {
    const Eigen::Vector3d c0 = positive(V.col(0)), c1 = orthogonal(c0);
    R << c0, c1, c0.cross(c1);
  } else {
    const Eigen::Vector3d c0 = positive(V.col(0));
    const Eigen::Vector3d c1 = positive((V.col(1) - V.col(1).dot(c0) * c0).normalized());
    R << c0, c1, c0.cross(c1);
  }
  return R;
}

std::uint16_t bf16_bits(float v) {
  const std::uint32_t u = std::bit_cast<std::uint32_t>(v);
  const std::uint32_t rounded = u + 0x7FFFu + ((u >> 16) & 1u);  // to nearest, ties to even
  std::uint16_t b = static_cast<std::uint16_t>(rounded >> 16);
  if ((b & 0x7F80u) == 0x7F80u) b = static_cast<std::uint16_t>((u >> 16) & 0xFF7Fu) | 0x7F00u;
  return b;  // finite values only: a value rounded to infinity keeps the largest finite one
}
float from_bf16(std::uint16_t b) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(b) << 16);
}

}  // namespace

IntensityCode choose_intensity_code(std::span<const StoredCell> cells) {
  float lo = 0.0f, hi = 0.0f;
  for (const StoredCell& c : cells) {
    if (!std::isfinite(c.intensity)) throw InvalidArgument("non-finite cell intensity");
    lo = std::min(lo, c.intensity);
    hi = std::max(hi, c.intensity);
  }
  IntensityCode code;
  if (lo < 0.0f) {
    code.bf16 = true;
    return code;
  }
  if (hi == 0.0f) return code;
  // 255 * 2^e >= hi > 255 * 2^(e-1): the step is a power of two, so codes decode exactly and a
  // decoded map picks the same step again (its largest value is at least 128 steps).
  int e = static_cast<int>(std::ceil(std::log2(static_cast<double>(hi) / 255.0)));
  while (std::ldexp(255.0, e) < hi) ++e;
  while (e > -140 && std::ldexp(255.0, e - 1) >= hi) --e;
  code.exponent = e;
  return code;
}

CellQuantiser::CellQuantiser(const MapFileInfo& info, IntensityCode intensity)
    : info_(info),
      intensity_(intensity),
      inv_cell_(1.0 / info.cell_size_m),
      mean_step_(info.cell_size_m / info.encoding.mean_levels) {
  const auto n = info.encoding.eigen_steps_per_octave;  // a power of two (validate())
  octave_shift_ = std::countr_zero(n);
  for (std::uint32_t k = 0; k < n && k < octave_.size(); ++k) {
    octave_[k] = std::exp2(static_cast<double>(k) / n);
  }
}

double CellQuantiser::eigenvalue(std::uint16_t code) const {
  if (code == 0) return 0.0;
  // 2^(code / n - 64) as the double of exponent code / n - 64 times the step within the octave.
  const int e = (code >> octave_shift_) - kEigenOctaveFloor;
  if (e > 1023) return std::numeric_limits<double>::infinity();  // refused by the reader
  const std::uint64_t bits = static_cast<std::uint64_t>(e + 1023) << 52;
  return std::bit_cast<double>(bits) * octave_[code & ((1u << octave_shift_) - 1)];
}

void CellQuantiser::quantise_covariance(const std::array<float, 6>& cov, CellCodes& c) const {
  const MapEncoding& enc = info_.encoding;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(unpack_cov(cov));
  Eigen::Vector3d lambda = es.eigenvalues();  // ascending
  for (int k = 0; k < 2; ++k) lambda[k] = std::max(lambda[k], lambda[2] * kEigenFloorRatio);
  for (int k = 0; k < 3; ++k) {
    if (!(lambda[k] > 0.0)) {
      c.eigen[k] = 0;
      continue;
    }
    const double code =
        std::round(enc.eigen_steps_per_octave * (std::log2(lambda[k]) + kEigenOctaveFloor));
    c.eigen[k] = static_cast<std::uint16_t>(std::clamp(code, 1.0, 65535.0));
  }
  const Eigen::Quaterniond q(canonical_frame(es.eigenvectors(), c.eigen));
  Eigen::Vector4d v = q.coeffs();  // x y z w
  int big = 0;
  while (big < 3 && std::abs(v[big]) < kQuaternionDropAt) ++big;
  if (v[big] < 0.0) v = -v;
  c.rot_index = static_cast<std::uint8_t>(big);
  const double scale = (enc.rotation_levels - 1) / (2.0 * kStoredRange);
  for (int k = 0, j = 0; k < 4; ++k) {
    if (k == big) continue;
    const double code = std::round((v[k] + kStoredRange) * scale);
    c.rot[j++] = static_cast<std::uint16_t>(std::clamp(code, 0.0, enc.rotation_levels - 1.0));
  }
}

std::array<float, 6> CellQuantiser::covariance(const CellCodes& c) const {
  const double step = 2.0 * kStoredRange / (info_.encoding.rotation_levels - 1);
  Eigen::Vector4d v;
  double sum = 0.0;
  for (int k = 0, j = 0; k < 4; ++k) {
    if (k == c.rot_index) continue;
    v[k] = c.rot[j++] * step - kStoredRange;
    sum += v[k] * v[k];
  }
  v[c.rot_index] = std::sqrt(std::max(0.0, 1.0 - sum));
  if (sum > 1.0) v /= std::sqrt(sum);  // codes off the unit sphere (only a damaged file)
  const Eigen::Matrix3d R = Eigen::Quaterniond(v[3], v[0], v[1], v[2]).toRotationMatrix();
  const double l0 = eigenvalue(c.eigen[0]), l1 = eigenvalue(c.eigen[1]),
               l2 = eigenvalue(c.eigen[2]);
  // R diag(l) R^T, upper triangle.
  const auto at = [&](int i, int j) {
    return static_cast<float>(l0 * R(i, 0) * R(j, 0) + l1 * R(i, 1) * R(j, 1) +
                              l2 * R(i, 2) * R(j, 2));
  };
  return {at(0, 0), at(0, 1), at(0, 2), at(1, 1), at(1, 2), at(2, 2)};
}

CellCodes CellQuantiser::quantise(const StoredCell& cell) const {
  CellCodes c;
  const Eigen::Vector3d rel = (cell.mean - info_.origin) * inv_cell_;
  const double levels = info_.encoding.mean_levels;
  for (int k = 0; k < 3; ++k) {
    const double key = std::floor(rel[k]);
    if (!(std::abs(key) <= static_cast<double>(kMaxKey))) {
      throw InvalidArgument(
          fmt::format("cell mean {:.3f} {:.3f} {:.3f} is more than 2^20 voxels from the map origin",
                      cell.mean.x(), cell.mean.y(), cell.mean.z()));
    }
    c.key[k] = static_cast<std::int32_t>(key);
    c.offset[k] = static_cast<std::uint16_t>(
        std::clamp(std::floor((rel[k] - key) * levels), 0.0, levels - 1));
  }
  quantise_covariance(cell.cov, c);
  c.count = cell.count;
  c.intensity = intensity_.bf16
                    ? bf16_bits(cell.intensity)
                    : static_cast<std::uint16_t>(std::clamp(
                          std::lround(std::ldexp(cell.intensity, -intensity_.exponent)), 0L, 255L));
  c.label = cell.label;
  return c;
}

CellCodes CellQuantiser::encode(const StoredCell& cell) const {
  if (!std::all_of(cell.cov.begin(), cell.cov.end(), [](float v) { return std::isfinite(v); })) {
    throw InvalidArgument("non-finite cell covariance");
  }
  CellCodes c = quantise(cell);
  // Rounding can move a decoded covariance into a neighbouring code (near-equal eigenvalues,
  // quaternion components near a tie): step to the codes that reproduce themselves.
  for (int round = 0; round < 4; ++round) {
    CellCodes again = c;
    quantise_covariance(covariance(c), again);
    if (again == c) return c;
    c = again;
  }
  c.rot_index = kRawCovariance;  // no fixpoint (a cycle): keep the covariance exactly
  c.eigen = {};
  c.rot = {};
  c.raw = cell.cov;
  return c;
}

StoredCell CellQuantiser::decode(const CellCodes& c, const std::string& name) const {
  const MapEncoding& enc = info_.encoding;
  const auto fail = [&](const char* why) {
    throw FormatError(fmt::format("{}: compact cells: {}", name, why));
  };
  if (c.rot_index > kRawCovariance) fail("bad quaternion index");
  if (!(c.eigen[0] <= c.eigen[1] && c.eigen[1] <= c.eigen[2])) fail("eigenvalues out of order");
  for (int k = 0; k < 3; ++k) {
    if (c.offset[k] >= enc.mean_levels || c.rot[k] >= enc.rotation_levels)
      fail("code out of range");
  }
  StoredCell s;
  for (int k = 0; k < 3; ++k) {
    s.mean[k] = info_.origin[k] + c.key[k] * info_.cell_size_m + (c.offset[k] + 0.5) * mean_step_;
  }
  s.cov = c.rot_index == kRawCovariance ? c.raw : covariance(c);
  s.count = c.count;
  s.intensity =
      intensity_.bf16
          ? from_bf16(c.intensity)
          : static_cast<float>(std::ldexp(static_cast<double>(c.intensity), intensity_.exponent));
  s.label = c.label;
  return s;
}

}  // namespace ndtkit::map
