// SPDX-License-Identifier: BSD-3-Clause
// Building an NDT map from a posed scan sequence.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/ndt_map.hpp"

namespace ndtkit::map {

struct BuildReport {
  std::size_t scans = 0;
  std::size_t points_in = 0;         ///< points read
  std::size_t points_used = 0;       ///< after range filter and drops
  std::size_t dropped_non_finite = 0;
};

/// Classes that never enter a map when scans are labelled: outliers (1, e.g. snow and rain
/// returns), vehicles and people (10-32) and every moving-* class (252-259).
bool is_transient_class(std::uint16_t semantic);

/// Called after each scan with (done, total); must be cheap. Never called concurrently.
using Progress = std::function<void(std::size_t, std::size_t)>;

/// Inserts the selected scans of `seq` with their lidar poses (map frame = first lidar frame).
/// Scans are voxelised in parallel (num_threads) and merged in frame order, so the map is the
/// same for any thread count. Points closer than min_range_m to the sensor are skipped. Scans
/// with per-point times are motion-compensated with the motion between their pose and the next
/// one (the previous one for the last scan), spread over a sweep of `sweep_period_s`. In labelled
/// scans, points of transient classes are skipped and counted as dropped.
NdtMap build_ndt_map(const io::KittiSequence& seq, const std::vector<std::size_t>& frames,
                     const NdtMapConfig& config, double min_range_m, int num_threads,
                     BuildReport* report = nullptr, const Progress& progress = {},
                     double sweep_period_s = 0.1);

}  // namespace ndtkit::map
