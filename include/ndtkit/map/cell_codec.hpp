// SPDX-License-Identifier: BSD-3-Clause
// The compact cell encoding of map files version 3 (map_file.hpp).
//
// Each cell is quantised, the cells are sorted by voxel, and the fields are laid out column by
// column in blocks that zstd (Debian's libzstd) compresses. No Debian package encodes NDT cells:
// the quantisation and the layout are written here.
//
// - mean: its voxel (floor((mean - origin) / cell_size)), delta-coded in sorted order, and the
//   offset inside the voxel in `mean_levels` steps per axis (error <= cell_size / mean_levels / 2);
// - covariance: the three eigenvalues on a logarithmic grid, `eigen_steps_per_octave` steps per
//   factor 2 (relative error <= 2^(0.5 / steps) - 1), and the eigenvector frame as a unit
//   quaternion, three of its components in `rotation_levels` steps over [-0.893, 0.893] (the
//   fourth, at least 0.45, follows from them);
// - point count exact (LEB128 varint); intensity in one byte (a power-of-two step chosen per file
//   from the largest intensity; bfloat16 when a map holds negative intensities); the EA-NDT label
//   vector exact in its two-class form (label_vector.hpp).
//
// Encoding a decoded map gives the same bytes: every cell is written in a form that decodes and
// re-encodes to itself (the rare covariance that has none, a frame on a tie of the rules that make
// it unique, is kept as its six stored floats).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ndtkit::map {

struct StoredCell;
struct MapFileInfo;

enum class MapEncodingKind : std::uint32_t {
  raw = 0,      ///< 44 / 48 raw bytes per cell (ROADVIEW D5.7 Eq. 8), map file version 2
  compact = 1,  ///< quantised, sorted, zstd-compressed blocks, map file version 3
};

const char* to_string(MapEncodingKind k);
/// "raw" or "compact"; ConfigError otherwise.
MapEncodingKind map_encoding_kind_from_string(const std::string& s);

/// How a map file stores its cells. The defaults were chosen from measured positioning error
/// (docs/map_file.md).
struct MapEncoding {
  MapEncodingKind kind = MapEncodingKind::compact;
  std::uint32_t mean_levels = 256;           ///< steps per voxel edge and axis, 2..65535
  std::uint32_t eigen_steps_per_octave = 4;  ///< eigenvalue steps per factor 2: 1, 2, 4 .. 256
  std::uint32_t rotation_levels = 256;       ///< quaternion component steps, 16..65535
  std::uint32_t cells_per_block = 65536;     ///< cells compressed together, 1..2^24
  int zstd_level = 19;                       ///< 1..22 (ZSTD_maxCLevel)
  void validate() const;                     ///< throws ConfigError naming the bad field

  /// Largest error of a mean coordinate, metres, for voxels of `cell_size_m`.
  double mean_tolerance_m(double cell_size_m) const;
  /// Largest relative error of an eigenvalue.
  double eigen_tolerance() const;
  /// Largest error of a quaternion component (the three stored ones).
  double rotation_tolerance() const;
};

/// The payload of a version-3 map file for `cells` (in any order): cells are written sorted by
/// voxel. InvalidArgument when a mean lies more than 2^20 voxels from the origin or a field is
/// not finite.
std::vector<std::uint8_t> encode_cells(std::span<const StoredCell> cells, const MapFileInfo& info);

/// Decodes a version-3 payload of info.cells cells. FormatError naming `name` and the problem
/// when the payload is cut, altered or holds more than it says.
std::vector<StoredCell> decode_cells(std::span<const std::uint8_t> payload, const MapFileInfo& info,
                                     const std::string& name);

/// The cells, in their order, as a reader of their compact encoding gets them back (the file
/// holds them sorted by voxel).
std::vector<StoredCell> quantised_cells(std::span<const StoredCell> cells, const MapFileInfo& info);

}  // namespace ndtkit::map
