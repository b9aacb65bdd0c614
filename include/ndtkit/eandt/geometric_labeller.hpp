// SPDX-License-Identifier: BSD-3-Clause
// A geometric labeller for unlabelled map drives: EA-NDT maps without a learned model.
// Ground by plane fitting per tile on the lowest returns, poles and trunks by vertical linear
// clusters or vertical chains of narrow slices inside wider clusters, planar versus scattered
// structure by the local covariance shape. It cannot tell a parked car from a wall: with unlabelled
// input, dynamic objects are not removed.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/map/cell_stats.hpp"
#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::eandt {

struct GeometricLabellerConfig {
  double tile_m = 10.0;                ///< ground plane tiles, m
  double column_m = 1.0;               ///< columns whose lowest voxel is a ground candidate, m
  double ground_threshold_m = 0.25;    ///< voxels this close to the tile plane are ground, m
  double ground_max_slope_deg = 20.0;  ///< steeper tile planes are rejected
  double pole_cluster_m = 0.30;        ///< Euclidean clustering of non-ground voxels, m
  double pole_min_height_m = 1.5;      ///< vertical extent of a pole cluster, m
  double pole_max_width_m = 1.0;       ///< 4 sigma of its horizontal spread, m
  /// A wider cluster is cut into slices this thick, and poles are looked for as chains of
  /// narrow slices (a trunk under its canopy), m; 0 = whole clusters only.
  double pole_slice_m = 0.3;
  double feature_cell_m = 0.5;  ///< neighbourhood of the planarity test, m
  double planar_ratio = 0.1;    ///< planar when lambda_min < ratio * lambda_mid
};

/// SemanticKITTI ids the labeller assigns (map::LabelSpace::geometric).
inline constexpr std::uint16_t kGeoGround = map::kGeometricGround, kGeoPole = map::kGeometricPole,
                               kGeoPlanar = map::kGeometricPlanar,
                               kGeoScattered = map::kGeometricScattered;

/// One class per voxel, from the voxels' point statistics (any voxel size, 0.1 m intended).
std::vector<std::uint16_t> label_geometric(std::span<const map::CellStats> stats,
                                           const GeometricLabellerConfig& cfg = {});

}  // namespace ndtkit::eandt
