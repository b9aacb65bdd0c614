// SPDX-License-Identifier: BSD-3-Clause
// How well a scan placed at a pose agrees with the map, judged from the points themselves and
// not from the registration that placed it: the share of the scan's points that lie on a map
// surface, and the nearest-voxel transformation likelihood (the mean, over points, of the best
// cell's Gaussian exp(-d^2 / 2); the figure Autoware's NDT localiser gates on). A scan at its
// true pose on a map of the same place keeps most of its static points on map surfaces; metres
// off, or a scan of junk, it does not, whatever the fit's own cost says.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::localization {

struct AgreementConfig {
  std::size_t max_points = 2000;  ///< points checked, evenly spread over the scan
  /// A point lies on a map surface when its squared Mahalanobis distance to a nearby cell is at
  /// most this (11.34: the 99 % bound of a 3-D Gaussian).
  double inlier_d2 = 11.34;
  registration::Neighbourhood neighbourhood = registration::Neighbourhood::k27;
};

struct MapAgreement {
  std::size_t points = 0;     ///< points checked
  double inlier_share = 0.0;  ///< share of them on a map surface, [0, 1]
  double nvtl = 0.0;          ///< mean of the best cell's exp(-d^2 / 2) per point, [0, 1]
};

/// The agreement of `scan` (lidar frame) placed at `T_map_lidar` with `map`. Points in no map
/// cell's neighbourhood count as disagreeing (a scan beyond the map's edge scores low).
MapAgreement map_agreement(const registration::NdtTarget& map, const PointCloud& scan,
                           const Eigen::Isometry3d& T_map_lidar,
                           const AgreementConfig& config = {});

}  // namespace ndtkit::localization
