// SPDX-License-Identifier: BSD-3-Clause
// The map a localisation runs on: one map file, or the window of a tiled map (map/tiles.hpp)
// that follows the vehicle. Once the vehicle is `reload_m` from the window's centre the next
// window is built on a worker thread; it is swapped in once the vehicle is 1.5 `reload_m` from
// the centre, so a scan waits only if the worker is still building it then (counted as a
// stall). The swap point depends on where the vehicle is, not on the worker's timing: a drive
// gives the same estimates on every run.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstddef>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/tiles.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::tracking {

struct MapWindowConfig {
  double radius_m = 100.0;  ///< tiles within this radius of the centre are loaded (± 100 m)
  double reload_m = 25.0;   ///< the next window once the vehicle is this far from the centre
  /// Each target's neighbour index for this neighbourhood is built where the target is (at
  /// start-up, on the worker thread), not in the first scan registered on it: for a 35 000-cell
  /// map that is about 0.1 s on the localizer's thread otherwise.
  registration::Neighbourhood warm = registration::Neighbourhood::k27;
};

/// What the window did (all zero for a single map file).
struct MapWindowStats {
  std::size_t tiles = 0, reloads = 0, stalls = 0, max_window_cells = 0, tile_reads = 0;
  std::size_t map_cells = 0;  ///< cells of the whole tiled map
};

class MapWindow {
 public:
  /// `path`: a map file (NDT or EA-NDT) or a tile directory (`ndtkit map tile`). InvalidArgument
  /// when reload_m is not below radius_m for a tiled map; IoError for a folder without tiles.
  MapWindow(const std::filesystem::path& path, MapWindowConfig config);
  ~MapWindow();
  MapWindow(const MapWindow&) = delete;
  MapWindow& operator=(const MapWindow&) = delete;

  bool tiled() const { return tiles_.has_value(); }
  map::MapType type() const { return type_; }
  map::LabelSpace label_space() const { return label_space_; }
  const std::string& frame() const { return frame_; }
  /// Where the map frame lies on Earth, if the map says (map::MapFileInfo::geodetic_origin).
  const std::optional<io::Geodetic>& geodetic_origin() const { return geodetic_origin_; }
  const MapWindowConfig& config() const { return config_; }
  /// The target around `position` (blocking; for a tiled map the first window).
  std::shared_ptr<const registration::NdtTarget> initial(const Eigen::Vector3d& position);
  /// After each scan: the next target when the window has moved, else null.
  std::shared_ptr<const registration::NdtTarget> poll(const Eigen::Vector3d& position);
  /// Waits for a window still being built (its reads count too).
  MapWindowStats stats();

 private:
  std::shared_ptr<const registration::NdtTarget> load(const Eigen::Vector2d& center);
  MapWindowConfig config_;
  std::optional<map::MapTiles> tiles_;
  map::MapType type_ = map::MapType::ndt;
  map::LabelSpace label_space_ = map::LabelSpace::unstated;
  std::string frame_;
  std::optional<io::Geodetic> geodetic_origin_;
  std::shared_ptr<const registration::NdtTarget> current_;
  Eigen::Vector2d center_ = Eigen::Vector2d::Zero(), pending_center_ = Eigen::Vector2d::Zero();
  std::future<std::shared_ptr<const registration::NdtTarget>> pending_;
  std::size_t reloads_ = 0, stalls_ = 0;
  std::atomic<std::size_t> max_cells_{0};
};

}  // namespace ndtkit::tracking
