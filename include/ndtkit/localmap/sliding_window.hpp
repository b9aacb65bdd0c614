// SPDX-License-Identifier: BSD-3-Clause
// A local NDT map of the last k scans (the local-NDT survey, "sliding-window merge"): every new
// scan is merged into the map cell by cell and the oldest is removed exactly, so the map always
// equals the NDT of the window's points and its memory is bounded by k scans.
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/ndt_map.hpp"

namespace ndtkit::localmap {

struct SlidingWindowConfig {
  std::size_t window_scans = 40;  ///< scans kept (4 s at 10 Hz); 0 = never remove (a growing map)
  map::NdtMapConfig map;          ///< cells of the local map (1 m by default)
  void validate() const;          ///< throws ConfigError naming the bad field
};

class SlidingWindowMap {
 public:
  explicit SlidingWindowMap(SlidingWindowConfig config = {});

  /// Merges the finite points of `scan` (lidar frame) at T_map_lidar; when the window is full,
  /// the oldest scan's statistics are subtracted (Saarinen et al. (IROS 2013) Eq. 1-2 solved for
  /// the rest).
  void add_scan(const PointCloud& scan, const Isometry3d& T_map_lidar);

  const map::NdtMap& map() const { return map_; }
  std::size_t num_scans() const { return scans_.size(); }
  /// Heap bytes of the map and of the per-scan statistics kept for removal.
  std::size_t memory_bytes() const;
  const SlidingWindowConfig& config() const { return config_; }

 private:
  SlidingWindowConfig config_;
  map::NdtMap map_;
  struct ScanCells {  // one scan's map-frame statistics, without a hash index
    std::vector<std::uint64_t> keys;
    std::vector<map::CellStats> cells;
  };
  std::deque<ScanCells> scans_;
};

}  // namespace ndtkit::localmap
