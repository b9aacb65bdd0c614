// SPDX-License-Identifier: BSD-3-Clause
// Building an NDT map from a posed scan sequence.
#pragma once

#include <cstddef>
#include <vector>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/map/ndt_map.hpp"

namespace ndtkit::map {

/// Inserts the selected scans of `seq` with their lidar poses (map frame = first lidar frame),
/// loaded and filtered as load_map_scan does with `filter` (range gate, motion compensation,
/// transient classes dropped unless filter.drop_transient is false; labels are not kept). Scans
/// are voxelised in parallel (num_threads) and merged in frame order, so the map is the same for
/// any thread count.
NdtMap build_ndt_map(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                     const NdtMapConfig& config, const ScanFilter& filter, int num_threads,
                     BuildReport* report = nullptr, const Progress& progress = {});

}  // namespace ndtkit::map
