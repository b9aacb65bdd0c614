// SPDX-License-Identifier: BSD-3-Clause
// The versioned binary map file shared by NDT and EA-NDT maps.
//
// Layout (little endian): a header (88 bytes in version 2, 112 in 3, 136 in 4), the frame name,
// then the cells: `cells` raw records (version 2) or the compact encoding (version 3,
// cell_codec.hpp).
//   0  char[8] magic "NDTKITMP"     8 u32 version (2, 3)   12 u32 type (1 ndt, 2 ea-ndt)
//   16 u32 cell_bytes (44 | 48)    20 u32 frame length    24 f64 cell_size_m
//   32 f64[3] origin (map frame)   56 u64 cell count      64 u32 min_points_per_cell
//   68 f32 min_eigen_ratio         72 u32 CRC-32 of the cell data
//   76 u32 CRC-32 of bytes 0..75, 80 to the header's end and the frame name
//   80 u32 label space (LabelSpace) 84 u32 reserved, 0
// Version 3 adds the encoding: 88 u32 kind (1 compact), 92 u32 mean_levels,
//   96 u32 eigen_steps_per_octave, 100 u32 rotation_levels, 104 u32 cells_per_block,
//   108 u32 zstd_level.
// Version 4 adds where the map frame lies on Earth (written only for maps that know it; the
//   encoding at 88 may then be 0, raw records): 112 f64 latitude_deg, 120 f64 longitude_deg,
//   128 f64 altitude_m (WGS84) of the frame's east-north-up origin.
// Version 1 (still read) ends the header at byte 80, without the label space. `cell_bytes` is
// always the ROADVIEW D5.7 Eq. 8 figure (44 or 48), whatever the encoding.
// Cell record, 4-byte values as in ROADVIEW D5.7 Eq. 8: x y z (mean relative to origin, m),
// intensity, covariance upper triangle xx xy xz yy yz zz (m^2), point count (u32); EA-NDT adds a
// u32 label.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/geodetic.hpp"
#include "ndtkit/map/cell_codec.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/ndt_map.hpp"

namespace ndtkit::map {

enum class MapType : std::uint32_t { ndt = 1, ea_ndt = 2 };

const char* to_string(MapType t);

/// Newest. A map with a geodetic origin is written in version 4, else in version 3 (compact)
/// or 2 (raw), so that files without one stay readable by builds before version 4.
inline constexpr std::uint32_t kMapFileVersion = 4;
inline constexpr std::size_t kMapHeaderBytesV4 = 136;  ///< version 4
inline constexpr std::size_t kMapHeaderBytesV3 = 112;  ///< version 3
inline constexpr std::size_t kMapHeaderBytes = 88;     ///< version 2
inline constexpr std::size_t kMapHeaderBytesV1 = 80;   ///< version 1
/// Bytes per stored cell by ROADVIEW D5.7 Eq. 8.
constexpr std::uint32_t cell_bytes(MapType t) { return t == MapType::ndt ? 44u : 48u; }

struct MapFileInfo {
  MapType type = MapType::ndt;
  std::uint32_t version = kMapFileVersion;
  double cell_size_m = 1.0;
  std::string frame = "map";
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::uint64_t cells = 0;
  std::uint32_t cell_bytes = 44;
  std::uint32_t min_points_per_cell = 5;
  float min_eigen_ratio = 0.01f;
  LabelSpace label_space = LabelSpace::unstated;
  /// How the cells are stored: written as asked, read from the file (raw for versions 1, 2).
  MapEncoding encoding;
  /// Where the map frame lies on Earth: the WGS84 origin of its east-north-up frame (a map built
  /// on poses in a recording's GNSS frame); none when unknown.
  std::optional<io::Geodetic> geodetic_origin;
  std::uint64_t file_bytes = 0;  ///< total size on disk
  /// The header's CRC-32 (bytes 76..79), which covers the cells' CRC: it names the content
  /// (filled by read_map_file; write_map_file returns it).
  std::uint32_t checksum = 0;
};

/// A symmetric covariance as its upper triangle xx xy xz yy yz zz in floats (the stored layout),
/// and back.
inline std::array<float, 6> pack_cov(const Eigen::Matrix3d& P) {
  return {static_cast<float>(P(0, 0)), static_cast<float>(P(0, 1)), static_cast<float>(P(0, 2)),
          static_cast<float>(P(1, 1)), static_cast<float>(P(1, 2)), static_cast<float>(P(2, 2))};
}
inline Eigen::Matrix3d unpack_cov(const std::array<float, 6>& c) {
  Eigen::Matrix3d P;
  P << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
  return P;
}

/// One cell as stored (values already in float precision).
struct StoredCell {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  ///< map frame (origin added back on read)
  float intensity = 0.0f;
  std::array<float, 6> cov{};  ///< xx xy xz yy yz zz
  std::uint32_t count = 0;
  std::uint32_t label = 0;  ///< EA-NDT only
};

struct MapFileContent {
  MapFileInfo info;
  std::vector<StoredCell> cells;
};

/// Writes atomically (temporary file + rename). `info.cells`, `cell_bytes` and `file_bytes` are
/// filled from the content. Returns the file's checksum (MapFileInfo::checksum).
std::uint32_t write_map_file(const std::filesystem::path& path, const MapFileContent& content);

/// Reads and checks a map file of version 1 to 4: magic, version, type, label space, encoding,
/// sizes, both checksums, every cell. FormatError names the file and the problem.
MapFileContent read_map_file(const std::filesystem::path& path);

/// Saves the cells of `map` that have at least min_points_per_cell points; with a geodetic
/// origin, where the map's frame lies on Earth.
void save_ndt_map(const std::filesystem::path& path, const NdtMap& map,
                  const MapEncoding& encoding = {},
                  const std::optional<io::Geodetic>& geodetic_origin = std::nullopt);
NdtMap load_ndt_map(const std::filesystem::path& path);

/// Converts an in-memory NDT map into stored records (cells below min_points dropped).
MapFileContent to_map_file_content(const NdtMap& map);
NdtMap from_map_file_content(const MapFileContent& content);

}  // namespace ndtkit::map
