// SPDX-License-Identifier: BSD-3-Clause
// Turning a scan into a registration source: P2D points or D2D source Gaussians.
#pragma once

#include <span>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/target.hpp"

namespace ndtkit::registration {

struct SourceConfig {
  double voxel_m = 0.1;  ///< averaging voxel filter for P2D source points, m (0 = off)
  double cell_size_m =
      2.0;  ///< D2D source NDT cell size, m (ROADVIEW D5.7: 1, 2 or 4 on a 1 m map)
  double min_range_m = 0.5;  ///< points closer to the sensor are dropped, m
  /// D2D on labelled scans: one source NDT per semantic class, each cell labelled with its class
  /// (the class-matched D2D of ROADVIEW D5.7 §3.3.2). Off: one NDT of all points, unlabelled cells.
  bool split_by_class = false;
  void validate() const;  ///< throws ConfigError naming the field
};

/// Drops points closer than min_range_m (and non-finite ones).
PointCloud range_filtered(const PointCloud& scan, double min_range_m);

/// Range filter, then the averaging voxel filter: the P2D source points.
std::vector<Eigen::Vector3d> prepare_p2d_source(const PointCloud& scan, const SourceConfig& cfg);

/// Range filter, then an NDT of the scan at cfg.cell_size_m (min points and eigenvalue floor of
/// `cells`): the D2D source Gaussians. With split_by_class and a labelled scan, one NDT per class
/// (classes 1..255 labelled one-hot, others unlabelled), in class order. The NDT is built in
/// parts of 32 768 points on num_threads and the parts merged in order (Saarinen et al. (IROS 2013)
/// Eq. 1-2): the cells are the same for any thread count.
std::vector<Gaussian> prepare_d2d_source(const PointCloud& scan, const SourceConfig& cfg,
                                         const map::NdtMapConfig& cells, int num_threads = 1);

/// prepare_d2d_source() at cfg.cell_size_m, then at each of `sizes` (metres). A size that is a
/// whole multiple of cfg.cell_size_m is merged from the first NDT (map::NdtMap::coarsened), not
/// built from the points again; any other is built from the points. Returns 1 + sizes.size()
/// sets of cells.
std::vector<std::vector<Gaussian>> prepare_d2d_source_pyramid(const PointCloud& scan,
                                                              const SourceConfig& cfg,
                                                              const map::NdtMapConfig& cells,
                                                              std::span<const double> sizes,
                                                              int num_threads = 1);

}  // namespace ndtkit::registration
