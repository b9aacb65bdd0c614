// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/ndtom/tracking.hpp"

#include <chrono>

#include "ndtkit/core/error.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::ndtom {

registration::NdtTarget make_local_target(const NdtOmMap& map, const Eigen::Vector3d& center,
                                          double radius_m, std::uint32_t min_points,
                                          double min_eigen_ratio) {
  std::vector<registration::Gaussian> cells;
  const double r2 = radius_m * radius_m;
  map.for_each_cell([&](const CellView& c) {
    if (!c.occupied() || c.count < min_points) return;
    if ((c.mean.head<2>() - center.head<2>()).squaredNorm() > r2) return;
    registration::Gaussian g;
    if (registration::make_gaussian(c.mean, c.cov, min_eigen_ratio,
                                    static_cast<std::uint32_t>(c.count), 0, g)) {
      cells.push_back(g);
    }
  });
  return registration::NdtTarget(std::move(cells), map.resolution());
}

namespace {

/// The tracking loop's configuration: every point kept (the occupancy map keeps moving objects
/// out), the deskew over one sweep, the source's range gate.
tracking::LocalTrackerConfig tracker_config(const TrackingConfig& c) {
  tracking::LocalTrackerConfig t;
  t.preprocess.drop_transient = false;
  t.preprocess.deskew = c.sweep_period_s > 0.0;
  t.preprocess.sweep_period_s = c.sweep_period_s > 0.0 ? c.sweep_period_s : 0.1;
  t.preprocess.min_range_m = c.source.min_range_m;
  t.source = c.source;
  t.registration = c.registration;
  t.velocity_gain = c.velocity_gain;
  t.scan_interval_s = c.scan_interval_s;
  t.max_correction_m = c.max_correction_m;
  t.max_correction_deg = c.max_correction_deg;
  return t;
}

}  // namespace

registration::NdtTarget NdtOmTracker::Map::target(const Eigen::Isometry3d& T_map_lidar) {
  return make_local_target(om, T_map_lidar.translation(), radius_m);
}

void NdtOmTracker::Map::add(const PointCloud& scan, const Eigen::Isometry3d& T_map_lidar) {
  om.insert_scan(scan, T_map_lidar);
}

NdtOmTracker::NdtOmTracker(NdtOmConfig map_config, TrackingConfig config,
                           const Eigen::Isometry3d& T_map_lidar0)
    : map_(std::make_unique<Map>(map_config, config.target_radius_m)),
      tracker_(tracker_config(config), *map_, T_map_lidar0) {}

void NdtOmTracker::relocalize(const Eigen::Isometry3d& T_map_lidar_last) {
  tracker_.relocalize(T_map_lidar_last);
}

TrackedScan NdtOmTracker::track(const PointCloud& scan,
                                const std::optional<Eigen::Isometry3d>& T_prev_curr) {
  return tracker_.step(scan, T_prev_curr);
}

}  // namespace ndtkit::ndtom
