// SPDX-License-Identifier: BSD-3-Clause
// One cell's quantised fields in the compact map encoding (cell_codec.hpp), and the quantiser
// that turns stored cells into them and back.
#pragma once

#include <array>
#include <compare>
#include <cstdint>
#include <span>
#include <string>

#include "ndtkit/map/map_file.hpp"

namespace ndtkit::map {

inline constexpr std::int64_t kMaxKey = std::int64_t{1} << 20;  ///< |voxel index| at most
inline constexpr std::uint64_t kMaxKeyExtent = 2 * kMaxKey + 1;

/// rot_index of a cell whose covariance is kept as stored: the rare one whose quantised form
/// does not re-encode to itself (a frame on a tie of the rules that make it unique).
inline constexpr std::uint8_t kRawCovariance = 4;

/// The quaternion component left out is the first with |q_i| >= kQuaternionDropAt (one always
/// is: the largest is >= 1/2). Not the largest itself: the frames of flat cells lie near rotations
/// whose four components are all 1/2, where "the largest" flips under rounding. The three stored
/// ones then lie within +-sqrt(1 - kQuaternionDropAt^2).
inline constexpr double kQuaternionDropAt = 0.45;

/// Field order is the sort order of a file's cells: voxel first.
struct CellCodes {
  std::array<std::int32_t, 3> key{};      ///< voxel index relative to the file's origin
  std::array<std::uint16_t, 3> offset{};  ///< mean inside the voxel, in mean_levels steps
  std::array<std::uint16_t, 3> eigen{};   ///< eigenvalues ascending, log grid; 0 = zero
  /// The quaternion component left out (x y z w); kRawCovariance: the covariance is `raw`.
  std::uint8_t rot_index = 0;
  std::array<std::uint16_t, 3> rot{};  ///< the other three, in rotation_levels steps
  std::uint32_t count = 0;
  std::uint16_t intensity = 0;  ///< byte code, or bfloat16 bits
  std::uint32_t label = 0;
  std::array<float, 6> raw{};  ///< the stored covariance of a cell with rot_index kRawCovariance
  auto operator<=>(const CellCodes&) const = default;
};

/// How a file's intensities are coded: one byte, value = code * 2^exponent, or bfloat16 where
/// any intensity is negative.
struct IntensityCode {
  bool bf16 = false;
  std::int32_t exponent = 0;
};
/// The smallest power-of-two step that puts every intensity in one byte. InvalidArgument on a
/// non-finite intensity.
IntensityCode choose_intensity_code(std::span<const StoredCell> cells);

class CellQuantiser {
 public:
  CellQuantiser(const MapFileInfo& info, IntensityCode intensity);

  /// The codes of a cell, chosen so that encode(decode(codes)) == codes. InvalidArgument when
  /// the mean is outside the encodable range or a value is not finite.
  CellCodes encode(const StoredCell& cell) const;
  /// FormatError naming `name` when a code is out of range.
  StoredCell decode(const CellCodes& codes, const std::string& name) const;

 private:
  CellCodes quantise(const StoredCell& cell) const;
  std::array<float, 6> covariance(const CellCodes& c) const;
  double eigenvalue(std::uint16_t code) const;
  void quantise_covariance(const std::array<float, 6>& cov, CellCodes& c) const;

  const MapFileInfo& info_;
  IntensityCode intensity_;
  double inv_cell_;
  double mean_step_;                  ///< cell_size_m / mean_levels
  std::array<double, 256> octave_{};  ///< 2^(k / eigen_steps_per_octave)
  int octave_shift_ = 0;              ///< log2(eigen_steps_per_octave)
};

}  // namespace ndtkit::map
