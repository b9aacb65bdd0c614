// SPDX-License-Identifier: BSD-3-Clause
// The scan-to-local-map tracking loop that the local-map odometry (localmap/local_odometry.hpp)
// and the NDT-OM tracker (ndtom/tracking.hpp) are configurations of: predict by the motion
// model, preprocess the scan, register it by D2D from the prediction with a gate, and let the
// map learn it at the estimated pose.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/motion_model.hpp"
#include "ndtkit/tracking/preprocess.hpp"

namespace ndtkit::tracking {

/// What a scan-to-local-map tracker registers to and grows (a sliding window, keyframe submaps,
/// an NDT occupancy map). Its frame is the tracker's map frame.
class LocalMap {
 public:
  virtual ~LocalMap() = default;
  /// The registration target for a scan predicted at `T_map_lidar`.
  virtual registration::NdtTarget target(const Eigen::Isometry3d& T_map_lidar) = 0;
  /// Adds a preprocessed scan (lidar frame) at its estimated pose.
  virtual void add(const PointCloud& scan, const Eigen::Isometry3d& T_map_lidar) = 0;
  virtual std::size_t cells() = 0;               ///< map cells (voxels)
  virtual std::size_t memory_bytes() const = 0;  ///< heap bytes the map holds
};

struct LocalTrackerConfig {
  PreprocessConfig preprocess;        ///< its min_range_m gates the scan for both uses
  registration::SourceConfig source;  ///< D2D source cells
  map::NdtMapConfig source_cells;     ///< how the source cells are built
  registration::RegistrationSettings registration;
  double velocity_gain = 0.5;    ///< MotionModel
  double scan_interval_s = 0.1;  ///< time between tracked scans, s (> 0)
  /// A registration that moves the prediction further than this is not trusted: the scan keeps
  /// the prediction (dead reckoning). Metres and degrees.
  double max_correction_m = 2.0;
  double max_correction_deg = 10.0;
  void validate() const;  ///< ConfigError naming the field
};

/// One tracked scan: the result type of every scan-to-local-map configuration.
struct TrackedScan {
  Eigen::Isometry3d T_map_lidar = Eigen::Isometry3d::Identity();  ///< at the sweep start
  registration::RegistrationResult registration;  ///< default (not run) for the first scan
  bool rejected = false;  ///< the registration moved too far; the prediction was kept
  std::size_t map_cells = 0, memory_bytes = 0;  ///< of the map after the update
  /// Prediction, preprocessing, target and registration; the map update. Milliseconds.
  double register_ms = 0.0, update_ms = 0.0;
};

class LocalMapTracker {
 public:
  /// `map` must outlive the tracker; the first scan is placed at `T_map_lidar0`.
  LocalMapTracker(LocalTrackerConfig config, LocalMap& map,
                  const Eigen::Isometry3d& T_map_lidar0 = Eigen::Isometry3d::Identity());
  /// Tracks the next scan (lidar frame). `T_prev_curr`, the motion since the previous scan from
  /// another sensor (a GNSS velocity, a gyro), replaces the prediction when given; `T_start_end`,
  /// the motion over this scan's own sweep, deskews it when given (else the prediction scaled to
  /// one sweep does).
  TrackedScan step(const PointCloud& scan,
                   const std::optional<Eigen::Isometry3d>& T_prev_curr = std::nullopt,
                   const std::optional<Eigen::Isometry3d>& T_start_end = std::nullopt);
  /// Replaces the last tracked pose (a relocalisation, e.g. from GNSS): the next scan is
  /// predicted from it with the current velocity. InvalidArgument before the first scan.
  void relocalize(const Eigen::Isometry3d& T_map_lidar_last);
  const std::vector<Eigen::Isometry3d>& poses() const { return poses_; }
  /// The smoothed motion T_prev_curr the next scan is predicted with (a gyro-aided caller
  /// replaces its rotation and passes it to step()).
  const Eigen::Isometry3d& prediction() const { return motion_.per_scan(); }

 private:
  LocalTrackerConfig config_;
  LocalMap* map_;
  Eigen::Isometry3d T_first_;
  MotionModel motion_;
  std::vector<Eigen::Isometry3d> poses_;
};

}  // namespace ndtkit::tracking
