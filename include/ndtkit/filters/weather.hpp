// SPDX-License-Identifier: BSD-3-Clause
// Removing snow and rain returns from a lidar scan: dynamic radius outlier removal (DROR,
// Charron, Phillips and Waslander, CRV 2018). A falling flake is an isolated return; a surface
// return has neighbours. The search radius grows with range like the beam spacing does.
#pragma once

#include <cstdint>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::filters {

struct DrorConfig {
  double azimuth_resolution_deg = 0.2;  ///< alpha: the lidar's horizontal step, degrees
  double radius_multiplier = 3.0;       ///< beta: radius = beta * range * alpha
  double min_radius_m = 0.04;           ///< radius floor near the sensor, m
  int min_neighbours = 3;               ///< fewer neighbours within the radius: an outlier
  /// Only returns closer than this are tested (precipitation returns too little light from
  /// farther away; everything beyond is kept), m.
  double max_range_m = 30.0;
  void validate() const;  ///< throws ConfigError naming the field
};

struct DrorReport {
  std::size_t tested = 0, removed = 0;
  std::size_t exact_queries = 0;  ///< tested points the neighbour shortcut could not settle
  double time_ms = 0.0;
};

/// keep[i] != 0 for the points DROR keeps (non-finite points are removed). The points are tested
/// on `num_threads` threads; the result does not depend on the count.
std::vector<std::uint8_t> dror_keep(const PointCloud& scan, const DrorConfig& cfg,
                                    DrorReport* report = nullptr, int num_threads = 1);

/// The scan without the points DROR removes (all channels follow).
PointCloud dror_filter(const PointCloud& scan, const DrorConfig& cfg, DrorReport* report = nullptr,
                       int num_threads = 1);

}  // namespace ndtkit::filters
