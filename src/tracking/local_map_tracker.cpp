// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/tracking/local_map_tracker.hpp"

#include <fmt/format.h>

#include <chrono>

#include "ndtkit/core/error.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::tracking {

void LocalTrackerConfig::validate() const {
  preprocess.validate();
  source.validate();
  registration.validate();
  if (!(velocity_gain > 0.0 && velocity_gain <= 1.0)) {
    throw ConfigError(fmt::format("velocity_gain: must be in (0, 1], got {}", velocity_gain));
  }
  if (!(scan_interval_s > 0.0)) {
    throw ConfigError(fmt::format("scan_interval_s: must be > 0, got {}", scan_interval_s));
  }
  if (!(max_correction_m > 0.0) || !(max_correction_deg > 0.0)) {
    throw ConfigError("max_correction_m, max_correction_deg: must be positive");
  }
}

LocalMapTracker::LocalMapTracker(LocalTrackerConfig config, LocalMap& map,
                                 const Eigen::Isometry3d& T_map_lidar0)
    : config_((config.validate(), std::move(config))),
      map_(&map),
      T_first_(T_map_lidar0),
      motion_(config_.velocity_gain, config_.scan_interval_s) {}

void LocalMapTracker::relocalize(const Eigen::Isometry3d& T_map_lidar_last) {
  if (poses_.empty()) throw InvalidArgument("relocalize: no scan tracked yet");
  poses_.back() = T_map_lidar_last;
}

TrackedScan LocalMapTracker::step(const PointCloud& raw,
                                  const std::optional<Eigen::Isometry3d>& T_prev_curr,
                                  const std::optional<Eigen::Isometry3d>& T_start_end) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  TrackedScan out;
  // Constant velocity (smoothed), unless another sensor gives the motion.
  const Eigen::Isometry3d motion = T_prev_curr ? *T_prev_curr : motion_.per_scan();
  const Eigen::Isometry3d sweep =
      T_start_end ? *T_start_end : motion_.scaled(motion, config_.preprocess.sweep_period_s);
  PointCloud work;
  const PointCloud& scan =
      preprocess_scan(raw, config_.preprocess, sweep, config_.registration.num_threads, work);
  const bool first = poses_.empty();
  out.T_map_lidar = first ? T_first_ : Eigen::Isometry3d(poses_.back() * motion);
  if (!first) {
    const registration::NdtTarget target = map_->target(out.T_map_lidar);
    const registration::GatedRegistration r = registration::align_d2d_gated(
        target, scan, out.T_map_lidar, config_.source, config_.source_cells, config_.registration,
        config_.max_correction_m, config_.max_correction_deg);
    out.registration = r.result;
    out.rejected = r.rejected;
    out.T_map_lidar = r.T;
    // A rejected scan keeps the velocity (unless there is none yet).
    if (!out.rejected || !motion_.known()) motion_.update(poses_.back().inverse() * r.T);
  } else if (T_prev_curr) {
    motion_.update(*T_prev_curr);
  }
  const auto t1 = Clock::now();
  map_->add(scan, out.T_map_lidar);
  poses_.push_back(out.T_map_lidar);
  out.map_cells = map_->cells();
  out.memory_bytes = map_->memory_bytes();
  out.register_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  out.update_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
  return out;
}

}  // namespace ndtkit::tracking
