// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localmap/sliding_window.hpp"

namespace ndtkit::localmap {

void SlidingWindowConfig::validate() const { map.validate(); }

SlidingWindowMap::SlidingWindowMap(SlidingWindowConfig config) : config_(config), map_(config.map) {
  config_.validate();
}

void SlidingWindowMap::add_scan(const PointCloud& scan, const Isometry3d& T_map_lidar) {
  if (config_.window_scans == 0) {  // growing map: nothing is ever removed, nothing kept per scan
    map_.insert(scan, T_map_lidar);
    return;
  }
  map::NdtMap stats(config_.map);
  stats.insert(scan, T_map_lidar);
  map_.merge(stats);
  scans_.push_back({stats.keys(), stats.cells()});
  if (scans_.size() > config_.window_scans) {
    map_.subtract(scans_.front().keys, scans_.front().cells);
    scans_.pop_front();
  }
}

std::size_t SlidingWindowMap::memory_bytes() const {
  std::size_t bytes = map_.memory_bytes();
  for (const auto& s : scans_) {
    bytes +=
        s.keys.capacity() * sizeof(std::uint64_t) + s.cells.capacity() * sizeof(map::CellStats);
  }
  return bytes;
}

}  // namespace ndtkit::localmap
