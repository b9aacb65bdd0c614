// SPDX-License-Identifier: BSD-3-Clause
// Autoware's divided point-cloud map, the layout its pointcloud_map_loader reads (and MAP IV's
// pointcloud_divider writes): a folder of PCD tiles, each holding the points of one square of
// the x-y grid, and pointcloud_map_metadata.yaml:
//   x_resolution: 20.0
//   y_resolution: 20.0
//   0_0.pcd: [0, 0]        # its square's lower corner: 0 <= x < 20, 0 <= y < 20
#pragma once

#include <filesystem>
#include <string>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::interop {

inline constexpr const char* kAutowareMetadata = "pointcloud_map_metadata.yaml";

struct AutowareTiles {
  double tile_size_m = 20.0;
  std::size_t tiles = 0, points = 0;
};

/// Writes `cloud` as tiles of `tile_size_m` (PCD x y z intensity, named "<ix>_<iy>.pcd" by grid
/// index) and the metadata into `dir`, built beside it and swapped in whole. InvalidArgument for a
/// tile size <= 0; IoError if `dir` exists, is not empty and is no such map.
AutowareTiles write_autoware_tiles(const std::filesystem::path& dir, const PointCloud& cloud,
                                   double tile_size_m = 20.0);

/// True if `dir` is a folder holding pointcloud_map_metadata.yaml.
bool is_autoware_tiles(const std::filesystem::path& dir);

/// Every tile the metadata lists, as one cloud in the map frame. FormatError naming the file for
/// malformed metadata (resolutions, a tile's corner), a missing tile or a point outside its square.
PointCloud read_autoware_tiles(const std::filesystem::path& dir);

}  // namespace ndtkit::interop
