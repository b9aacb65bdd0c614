// SPDX-License-Identifier: BSD-3-Clause
// Parameters of EA-NDT map building (ROADVIEW D5.7 §3.2; defaults from its Table 1).
#pragma once

#include <cstdint>
#include <vector>

#include "ndtkit/core/semantic_kitti.hpp"

namespace ndtkit::eandt {

/// How a semantic class is modelled (ROADVIEW D5.7 §3.2.3).
enum class Group : std::uint8_t { dropped = 0, ground = 1, planar = 2, cylindrical = 3 };
const char* to_string(Group g);

/// Class-to-group table (SemanticKITTI ids). A class in no list is dropped: it never enters the
/// map. Classes of the three modelled groups must be below 256 (the label vector stores a byte).
struct ClassGroups {
  std::vector<std::uint16_t> ground{semantic_kitti::road,         semantic_kitti::parking,
                                    semantic_kitti::sidewalk,     semantic_kitti::other_ground,
                                    semantic_kitti::lane_marking, semantic_kitti::terrain};
  std::vector<std::uint16_t> planar{semantic_kitti::building,        semantic_kitti::fence,
                                    semantic_kitti::other_structure, semantic_kitti::vegetation,
                                    semantic_kitti::traffic_sign,    semantic_kitti::other_object};
  std::vector<std::uint16_t> cylindrical{semantic_kitti::trunk, semantic_kitti::pole};
  Group group_of(std::uint16_t semantic) const;
};

/// Two readings of the seed's "normal distance weight alpha = pi/4" (ROADVIEW D5.7 Table 1):
/// pcl_weight: PCL's SACMODEL_NORMAL_PLANE distance w * angle + (1 - w) * euclidean < d_l with
///   w = alpha (PCL takes any value; pi/4 = 0.785 lets the angle dominate);
/// max_angle: inlier when euclidean < d_l and the angle between the point's normal and the plane
///   normal is below alpha (45 deg).
enum class AlphaReading : std::uint8_t { pcl_weight = 0, max_angle = 1 };

struct EaNdtConfig {
  ClassGroups groups;
  double cell_size_m = 1.0;  ///< target cell edge: cells cover about cell_size^2 of surface, m
  /// Cell edge on ground primitives, m; 0 = cell_size_m (the seed sizes every primitive's cells
  /// alike). A flat ground cell holds the same plane whatever its extent: 1.5 m is the largest
  /// measured size that positions as the seed's 1 m ground does (docs/map_file.md).
  double ground_cell_size_m = 1.5;
  double cell_size_for(Group g) const {
    return g == Group::ground && ground_cell_size_m > 0.0 ? ground_cell_size_m : cell_size_m;
  }
  double voxel_m = 0.1;  ///< averaging voxel grid before primitive extraction, m (§3.2.3)
  double cluster_distance_m = 0.30;                    ///< d_o, instance clustering, non-ground, m
  std::uint32_t cluster_min_points = 10;               ///< n_p, non-ground
  double ground_cluster_distance_m = 0.50;             ///< d_o, ground, m
  std::uint32_t ground_cluster_min_points = 3000;      ///< n_p, ground
  double normal_distance_weight = 0.7853981633974483;  ///< alpha (pi/4)
  AlphaReading alpha_reading = AlphaReading::pcl_weight;
  double plane_distance_m = 0.15;         ///< d_l, non-ground, m
  double ground_plane_distance_m = 0.30;  ///< d_l, ground, m
  double ground_area_m2 = 100.0;  ///< ground instances are split into areas of about this size
  int ransac_iterations = 100;    ///< plane hypotheses per RANSAC round at most
  /// A plane needs this many points to become a primitive; what is left of an instance after its
  /// planes is one more (scattered) primitive if it has at least cluster_min_points. Ours (the
  /// seed gives no minimum); chosen on KITTI, where smaller planes made the map both larger and
  /// less descriptive (docs/eandt.md).
  std::uint32_t min_plane_points = 200;
  /// ...and this many voxels (100 voxels of 10 cm: one 1 m cell's area).
  std::uint32_t min_plane_voxels = 100;
  double raster_m = 0.1;  ///< raster cell for the observed-area estimate, m
  int kmeans_iterations = 10;
  std::uint32_t min_points_per_cell = 5;  ///< EA-NDT cells with fewer points are dropped
  double min_eigen_ratio = 0.01;          ///< covariance eigenvalue floor for registration
  std::uint64_t seed = 1;  ///< RANSAC and k-means++ seeding (deterministic for a given seed)
  void validate() const;   ///< throws ConfigError naming the field
};

}  // namespace ndtkit::eandt
