// SPDX-License-Identifier: BSD-3-Clause
// The preprocessing stage every scan-by-scan estimator runs before a registration (the
// localizer, the local-map odometry, the NDT-OM tracker): precipitation out, dynamic classes
// out, the sweep's motion undone, the near points gated.
#pragma once

#include <optional>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/filters/weather.hpp"

namespace ndtkit::tracking {

struct PreprocessConfig {
  /// Remove snow and rain returns first (DROR, filters/weather.hpp), in the sensor frame.
  bool weather_filter = false;
  filters::DrorConfig dror;
  /// Labelled scans: drop the points of transient classes (semantic_kitti::is_transient).
  bool drop_transient = true;
  /// Deskew scans that have per-point times by the motion over their sweep (see below).
  bool deskew = true;
  double sweep_period_s = 0.1;  ///< lidar revolution time, s (> 0)
  /// Points closer to the sensor are dropped last, m (0 = none: the registration's source
  /// preparation gates them too).
  double min_range_m = 0.0;
  void validate() const;  ///< ConfigError naming the field
};

/// `raw` through the stages in this order: DROR, the class filter, the deskew by `T_start_end`
/// (the motion from the sweep start to its end; none: no deskew), the range gate. Returns `raw`
/// itself when no stage changes it, else `work`, which holds the result: the scan is copied at
/// most once, by the first stage that changes it. The deskew and the DROR test run on
/// `num_threads` with the same result for any count.
const PointCloud& preprocess_scan(const PointCloud& raw, const PreprocessConfig& config,
                                  const std::optional<Eigen::Isometry3d>& T_start_end,
                                  int num_threads, PointCloud& work);

}  // namespace ndtkit::tracking
