// SPDX-License-Identifier: BSD-3-Clause
// Folding a new drive into an existing NDT or EA-NDT map with an NDT occupancy map (Saarinen et al.
// (IROS 2013)): the old map's voxels are seeded as occupied Gaussians, the new drive is ray cast
// through them with the NDT sensor model (Eq. 4-8), and at the end
//   - old cells whose voxel was observed free enough are removed (demolished buildings, moved
//     cars, cut vegetation);
//   - voxels that became occupied, hold enough points, were hit over a long enough time span and
//     that no old cell explains (mean within 3 sigma) are added as new cells (new structure).
//     Moving objects pass through a voxel in well under a second and then leave free space behind,
//     so they never qualify, labelled or not;
//   - kept NDT cells take the fused Gaussian (RCU, Eq. 1-3); kept EA-NDT cells keep their
//     primitive-fitted shape and label, and count as "changed" when the drive's Gaussian in their
//     voxel no longer resembles them (L2 similarity, Eq. 10).
// On labelled scans transient classes are dropped before insertion (semantic_kitti::is_transient).
#pragma once

#include <filesystem>
#include <functional>
#include <vector>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"

namespace ndtkit::update {

struct MapUpdateConfig {
  ndtom::NdtOmConfig ndtom;      ///< its resolution is replaced by the map's cell size
  double prior_logodds = 20.0;   ///< log-odds an old map voxel starts with (> 0)
  double remove_logodds = -5.0;  ///< old voxels ending at or below this are removed (< 0)
  double add_logodds = 10.0;     ///< new voxels need at least this log-odds at the end (> 0)
  std::uint32_t min_points = 0;  ///< points a new cell needs; 0 = the map's min_points_per_cell
  double min_static_s = 2.0;     ///< a new voxel must be hit over at least this time span, s
  double changed_l2 = 0.5;       ///< kept voxels below this L2 similarity count as changed
  int num_threads = 2;           ///< scan loading threads (insertion is sequential)
  /// Labelled scans: classes new cells may have (EA-NDT maps model only some); empty = all.
  std::function<bool(std::uint16_t)> keep_class;
  void validate() const;  ///< throws ConfigError naming the field
};

struct MapUpdateReport {
  std::size_t scans = 0, points = 0;
  std::size_t cells_before = 0, cells_after = 0;
  std::size_t kept = 0, removed = 0, added = 0, changed = 0;
  /// Voxels occupied at the end but hit over less than min_static_s (moving objects).
  std::size_t rejected_transient = 0;
  /// Voxels occupied at the end that an old cell nearby already explains (within 3 sigma).
  std::size_t explained = 0;
  std::size_t ndtom_cells = 0, ndtom_bytes = 0;
  double seconds = 0.0;
  std::vector<Eigen::Vector3d> removed_at, added_at, changed_at, kept_at;  ///< cell means
};

/// Updates `old` with the scans `frames` of `seq` at its reference poses (in the map frame). The
/// result has the old map's type, cell size, frame and origin.
map::MapFileContent update_map(const map::MapFileContent& old, const io::ScanSource& seq,
                               const std::vector<std::size_t>& frames, const MapUpdateConfig& cfg,
                               const map::ScanFilter& filter, MapUpdateReport* report = nullptr,
                               const map::Progress& progress = {});

/// Top-down change image: kept cells grey, removed red, added green, changed orange.
void write_change_png(const std::filesystem::path& png, const MapUpdateReport& report,
                      double pixel_m = 0.5);

}  // namespace ndtkit::update
