// SPDX-License-Identifier: BSD-3-Clause
// Tiled maps for drives longer than memory (the local-NDT survey §7): a map split into square
// ground tiles, each a checked, atomically written map file (map_file.hpp), with an index
// DIR/tiles.yaml. A vehicle loads only the tiles around it.
//
// Index (YAML): format: ndtkit-map-tiles, version: 2, type: ndt | ea-ndt, cell_size_m,
// tile_size_m, frame, label_space, cells, geodetic_origin (when the map has one: latitude_deg,
// longitude_deg, altitude_m), and tiles: a list of {x, y, cells, file, crc32}, tile
// (x, y) holding the cells whose mean lies in [x, x + 1) * tile_size_m by
// [y, y + 1) * tile_size_m, crc32 its file's checksum (MapFileInfo::checksum). The last line,
// "# crc32: XXXXXXXX", is the CRC-32 of the text before it. Version 1 (still read) has neither
// checksum; its tiles are still checked against the index (cells, each cell inside its tile).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/map/map_file.hpp"

namespace YAML {
class Node;
}

namespace ndtkit::map {

struct MapTile {
  int x = 0, y = 0;
  std::uint64_t cells = 0;
  std::string file;            ///< relative to the tile directory
  std::uint32_t checksum = 0;  ///< the tile file's MapFileInfo::checksum (index version 2)
};

struct MapTilesInfo {
  MapType type = MapType::ndt;
  double cell_size_m = 1.0;
  double tile_size_m = 100.0;
  std::string frame = "map";
  LabelSpace label_space = LabelSpace::unstated;  ///< optional in the index: older ones lack it
  std::uint64_t cells = 0;
  /// Where the map frame lies on Earth (MapFileInfo::geodetic_origin); optional in the index.
  std::optional<io::Geodetic> geodetic_origin;
  std::vector<MapTile> tiles;
};

/// Splits `map` into tiles of `tile_size_m` in the folder `dir`, written beside it and swapped in
/// whole (io::replace_directory): an existing tiling there is replaced, never mixed with the new
/// one. Returns the index. InvalidArgument on a tile size <= 0; IoError if `dir` exists, is not
/// empty and is not a tiled map.
MapTilesInfo write_map_tiles(const std::filesystem::path& dir, const MapFileContent& map,
                             double tile_size_m);

/// True if `path` is a directory with a tiles.yaml index.
bool is_tile_directory(const std::filesystem::path& path);

class MapTiles {
 public:
  /// Reads and checks the index (its checksum, a tile or file listed twice, the cell total);
  /// FormatError naming the file and the problem, IoError if a tile file it names is missing.
  explicit MapTiles(std::filesystem::path dir);
  const MapTilesInfo& info() const { return info_; }
  const std::filesystem::path& dir() const { return dir_; }
  /// The cells of every tile that the disc of `radius_m` around `center` (map x, y) touches,
  /// as one map (each tile file checked as it is read). The tiles of the last window are kept,
  /// so a window that moves on reads only the tiles it newly touches. One caller at a time.
  MapFileContent load_around(const Eigen::Vector2d& center, double radius_m);
  /// Tile files read so far (the I/O that load_around did not save).
  std::size_t tiles_read() const { return tiles_read_; }

 private:
  MapFileContent read_tile(const MapTile& t) const;  ///< read and checked against the index
  void read_tile_list(const YAML::Node& list, const std::filesystem::path& index);
  std::filesystem::path dir_;
  int version_ = 0;
  MapTilesInfo info_;
  std::map<std::size_t, MapFileContent> cache_;  ///< the last window's tiles, by index
  std::size_t tiles_read_ = 0;
};

}  // namespace ndtkit::map
