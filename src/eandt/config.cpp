// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/eandt/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ndtkit/core/error.hpp"

namespace ndtkit::eandt {

const char* to_string(Group g) {
  switch (g) {
    case Group::ground:
      return "ground";
    case Group::planar:
      return "planar";
    case Group::cylindrical:
      return "cylindrical";
    case Group::dropped:
      break;
  }
  return "dropped";
}

Group ClassGroups::group_of(std::uint16_t c) const {
  const auto has = [c](const std::vector<std::uint16_t>& v) {
    return std::find(v.begin(), v.end(), c) != v.end();
  };
  if (has(ground)) return Group::ground;
  if (has(cylindrical)) return Group::cylindrical;
  if (has(planar)) return Group::planar;
  return Group::dropped;
}

void EaNdtConfig::validate() const {
  const auto positive = [](const char* name, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw ConfigError(fmt::format("{}: must be > 0, got {}", name, v));
    }
  };
  positive("cell_size_m", cell_size_m);
  if (!(ground_cell_size_m >= 0.0) || !std::isfinite(ground_cell_size_m)) {
    throw ConfigError(fmt::format("ground_cell_size_m: must be >= 0 (0 = cell_size_m), got {}",
                                  ground_cell_size_m));
  }
  positive("voxel_m", voxel_m);
  positive("cluster_distance_m", cluster_distance_m);
  positive("ground_cluster_distance_m", ground_cluster_distance_m);
  positive("plane_distance_m", plane_distance_m);
  positive("ground_plane_distance_m", ground_plane_distance_m);
  positive("ground_area_m2", ground_area_m2);
  positive("raster_m", raster_m);
  if (!(normal_distance_weight > 0.0 && normal_distance_weight <= 1.5707963267948966)) {
    throw ConfigError(fmt::format("normal_distance_weight: must be in (0, pi/2], got {}",
                                  normal_distance_weight));
  }
  if (alpha_reading == AlphaReading::pcl_weight && normal_distance_weight > 1.0) {
    throw ConfigError("normal_distance_weight: PCL's weight reading needs a value in (0, 1]");
  }
  if (ransac_iterations < 1) throw ConfigError("ransac_iterations: must be >= 1");
  if (kmeans_iterations < 0) throw ConfigError("kmeans_iterations: must be >= 0");
  if (!(min_eigen_ratio > 0.0 && min_eigen_ratio < 1.0)) {
    throw ConfigError(fmt::format("min_eigen_ratio: must be in (0, 1), got {}", min_eigen_ratio));
  }
  for (const auto* list : {&groups.ground, &groups.planar, &groups.cylindrical}) {
    for (const auto c : *list) {
      if (c == 0 || c > 255) {
        throw ConfigError(fmt::format(
            "groups: class {} cannot be mapped (ids 1..255; the label vector stores a byte)", c));
      }
    }
  }
}

}  // namespace ndtkit::eandt
