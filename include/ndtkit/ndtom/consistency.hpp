// SPDX-License-Identifier: BSD-3-Clause
// Consistency scores of NDT occupancy maps (Saarinen et al. (IROS 2013) §V-A, Eq. 9-11).
#pragma once

#include <Eigen/Geometry>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"

namespace ndtkit::ndtom {

struct ConsistencyScore {
  double score = 0.0;        ///< Eq. 9, in [-1, 1]
  std::size_t gt_cells = 0;  ///< observed cells of the ground-truth map
  std::size_t both_occupied = 0, both_free = 0, disagree = 0, unobserved = 0;
  double mean_l2 = 0.0;  ///< mean L2 similarity over the both-occupied cells
};

/// Eq. 9-10: sum over the observed cells of `gt` of s(c_gt, c) (L2 similarity if both are
/// occupied, +1 if both free, -1 otherwise, a cell unobserved in `map` included), divided by
/// the same sum of `gt` with itself. Both maps must have the same resolution.
ConsistencyScore consistency_score(const NdtOmMap& gt, const NdtOmMap& map);

/// Eq. 11, the dynamic self-test: the mean over the Gaussians of a scan's NDT (map frame, the
/// map's grid, cells with >= min_points points) of the L2 similarity with the map's Gaussian in
/// the same voxel (0 where the map has none occupied). Evaluate before inserting the scan.
double scan_consistency(const NdtOmMap& map, const PointCloud& scan_lidar,
                        const Eigen::Isometry3d& T_map_lidar, std::uint32_t min_points = 5);

}  // namespace ndtkit::ndtom
