// SPDX-License-Identifier: BSD-3-Clause
// Mapping and tracking on an NDT occupancy map (Saarinen et al. (IROS 2013) §V-B): every scan is
// registered by D2D to the growing map at the most likely pose, then inserted there.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/local_map_tracker.hpp"

namespace ndtkit::ndtom {

/// Registration target from the occupied voxels of `map` within `radius_m` (horizontally) of
/// `center` with at least `min_points` points, regularised with `min_eigen_ratio`.
registration::NdtTarget make_local_target(const NdtOmMap& map, const Eigen::Vector3d& center,
                                          double radius_m, std::uint32_t min_points = 5,
                                          double min_eigen_ratio = 0.01);

struct TrackingConfig {
  double target_radius_m = 60.0;      ///< map Gaussians within this radius form the target, m
  registration::SourceConfig source;  ///< D2D source cells (cell_size_m; default 2 m)
  registration::RegistrationSettings registration;
  double sweep_period_s = 0.1;   ///< lidar sweep, s, for deskewing scans with point times (0 = off)
  double scan_interval_s = 0.1;  ///< time between tracked scans, s (a stride of 2: 0.2)
  double velocity_gain = 0.5;    ///< se(3) smoothing of the velocity (tracking::MotionModel)
  double max_correction_m = 2.0;  ///< registrations moving the prediction further are rejected
  double max_correction_deg = 10.0;
};

/// One tracked scan (the scan-to-local-map result type; insertion is its update_ms).
using TrackedScan = tracking::TrackedScan;

class NdtOmTracker {
 public:
  NdtOmTracker(NdtOmConfig map_config, TrackingConfig config,
               const Eigen::Isometry3d& T_map_lidar0 = Eigen::Isometry3d::Identity());
  /// Deskews the scan (lidar frame) by the predicted motion, registers it from the prediction,
  /// then inserts it. `T_prev_curr` (another sensor's motion since the last scan) replaces the
  /// smoothed constant velocity when given.
  TrackedScan track(const PointCloud& scan_lidar,
                    const std::optional<Eigen::Isometry3d>& T_prev_curr = std::nullopt);
  /// Replaces the last tracked pose (a relocalisation, e.g. from GNSS): the next scan is
  /// predicted from it with the current velocity. InvalidArgument before the first scan.
  void relocalize(const Eigen::Isometry3d& T_map_lidar_last);
  const NdtOmMap& map() const { return map_->om; }
  const std::vector<Eigen::Isometry3d>& poses() const { return tracker_.poses(); }
  /// The smoothed motion T_prev_curr the next scan is predicted with (a gyro-aided caller
  /// replaces its rotation and passes it to track()).
  const Eigen::Isometry3d& prediction() const { return tracker_.prediction(); }

 private:
  /// The occupancy map as the tracking loop's map: targets of its occupied voxels around the
  /// prediction, scans inserted by ray casting.
  class Map final : public tracking::LocalMap {
   public:
    Map(NdtOmConfig config, double target_radius_m) : om(config), radius_m(target_radius_m) {}
    registration::NdtTarget target(const Eigen::Isometry3d& T_map_lidar) override;
    void add(const PointCloud& scan, const Eigen::Isometry3d& T_map_lidar) override;
    std::size_t cells() override { return om.num_cells(); }
    std::size_t memory_bytes() const override { return om.memory_bytes(); }
    NdtOmMap om;
    double radius_m;
  };
  std::unique_ptr<Map> map_;  // the tracker refers to it: not moved with this object
  tracking::LocalMapTracker tracker_;
};

}  // namespace ndtkit::ndtom
