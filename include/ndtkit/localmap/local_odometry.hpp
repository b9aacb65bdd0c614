// SPDX-License-Identifier: BSD-3-Clause
// D2D-NDT scan-to-local-map odometry on a bounded local NDT map (the local-NDT survey): each scan
// is deskewed with the constant-velocity motion, registered by D2D to the local map from that
// prediction, and merged into the map at the estimated pose.
#pragma once

#include <memory>
#include <optional>
#include <variant>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/localmap/keyframe_submaps.hpp"
#include "ndtkit/localmap/sliding_window.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/local_map_tracker.hpp"

namespace ndtkit::localmap {

enum class LocalMapKind { sliding_window, keyframes };
const char* to_string(LocalMapKind k);
/// "sliding_window" | "keyframes"; ConfigError otherwise.
LocalMapKind local_map_kind_from_string(const std::string& s);

struct LocalOdometryConfig {
  LocalMapKind kind = LocalMapKind::sliding_window;
  SlidingWindowConfig window;
  KeyframeConfig keyframes;
  registration::SourceConfig source;  ///< D2D source cells (2 m on the 1 m local map)
  registration::RegistrationSettings registration;
  /// Labelled scans: points of transient classes (vehicles, people, moving-*, outliers) are
  /// dropped (semantic_kitti::is_transient). A car ahead at the ego's speed looks static and pulls
  /// a short window towards zero motion (measured: a 7 m stall at the suburban block's corner).
  bool drop_transient = true;
  double period_s = 0.1;  ///< sweep period for deskewing scans with per-point times, s (0 = off)
  /// Weight of the newest scan-to-scan motion in the velocity estimate, (0, 1] (1 = none). The
  /// velocity also deskews the next scan; unsmoothed, its error feeds back through the deskew
  /// into an oscillation that grows (measured on the suburban drive: z swings of +-1 m in 3 s).
  double velocity_gain = 0.5;
  /// A registration that moves the prediction further than this is not trusted: the scan keeps
  /// the prediction (dead reckoning). Metres and degrees.
  double max_correction_m = 2.0;
  double max_correction_deg = 10.0;
  void validate() const;  ///< throws ConfigError naming the bad field
};

/// One scan of the odometry (tracking::TrackedScan; its map frame is the odometry frame).
using LocalOdometryStep = tracking::TrackedScan;

class LocalNdtOdometry {
 public:
  explicit LocalNdtOdometry(LocalOdometryConfig config = {});
  /// Registers the next scan (lidar frame) and merges it into the local map. `T_prev_curr`, the
  /// motion since the previous scan from another sensor (an initial velocity from GNSS, wheel
  /// odometry), replaces the constant-velocity prediction and deskew when given: a car that is
  /// already moving at the first scan has no velocity estimate yet. `T_start_end`, the motion
  /// over this scan's own sweep (a gyro integrated over it), deskews the scan when given; else
  /// the motion since the previous scan does, which lags where a turn begins.
  LocalOdometryStep step(const PointCloud& scan,
                         const std::optional<Isometry3d>& T_prev_curr = std::nullopt,
                         const std::optional<Isometry3d>& T_start_end = std::nullopt);
  const std::vector<Isometry3d>& poses() const { return tracker_.poses(); }
  /// The (smoothed) constant-velocity motion T_prev_curr the next scan would be predicted with;
  /// a gyro-aided caller replaces its rotation and passes it to step().
  const Isometry3d& prediction() const { return tracker_.prediction(); }
  /// The local map the next scan is registered to (map frame = odom frame).
  const map::NdtMap& local_map();
  std::size_t memory_bytes() const;

 private:
  /// The window or the submaps as the tracking loop's map.
  class Map final : public tracking::LocalMap {
   public:
    explicit Map(const LocalOdometryConfig& c);
    registration::NdtTarget target(const Isometry3d& T_map_lidar) override;
    void add(const PointCloud& scan, const Isometry3d& T_map_lidar) override;
    std::size_t cells() override;
    std::size_t memory_bytes() const override;
    const map::NdtMap& local_map();

   private:
    std::variant<SlidingWindowMap, KeyframeSubmaps> m_;
  };
  std::unique_ptr<Map> map_;  // the tracker refers to it: not moved with the odometry
  tracking::LocalMapTracker tracker_;
};

}  // namespace ndtkit::localmap
