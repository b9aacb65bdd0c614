// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localmap/local_odometry.hpp"

#include <fmt/format.h>

#include <chrono>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/motion.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/target.hpp"

namespace ndtkit::localmap {

const char* to_string(LocalMapKind k) {
  return k == LocalMapKind::keyframes ? "keyframes" : "sliding_window";
}

LocalMapKind local_map_kind_from_string(const std::string& s) {
  if (s == "sliding_window") return LocalMapKind::sliding_window;
  if (s == "keyframes") return LocalMapKind::keyframes;
  throw ConfigError(fmt::format("kind: must be sliding_window or keyframes, got '{}'", s));
}

void LocalOdometryConfig::validate() const {
  window.validate();
  keyframes.validate();
  registration.validate();
  if (!(source.cell_size_m > 0.0)) throw ConfigError("source.cell_size_m: must be positive");
  if (!(period_s >= 0.0))
    throw ConfigError(fmt::format("period_s: must be >= 0, got {}", period_s));
  if (!(velocity_gain > 0.0 && velocity_gain <= 1.0)) {
    throw ConfigError(fmt::format("velocity_gain: must be in (0, 1], got {}", velocity_gain));
  }
  if (!(max_correction_m > 0.0) || !(max_correction_deg > 0.0)) {
    throw ConfigError("max_correction_m, max_correction_deg: must be positive");
  }
}

namespace {
std::variant<SlidingWindowMap, KeyframeSubmaps> make_map(const LocalOdometryConfig& c) {
  if (c.kind == LocalMapKind::keyframes) return KeyframeSubmaps(c.keyframes);
  return SlidingWindowMap(c.window);
}
}  // namespace

LocalNdtOdometry::LocalNdtOdometry(LocalOdometryConfig config)
    : config_((config.validate(), config)),
      map_(make_map(config_)),
      velocity_(config_.velocity_gain) {}

const map::NdtMap& LocalNdtOdometry::local_map() {
  if (auto* w = std::get_if<SlidingWindowMap>(&map_)) return w->map();
  return std::get<KeyframeSubmaps>(map_).local_map();
}

std::size_t LocalNdtOdometry::memory_bytes() const {
  return std::visit([](const auto& m) { return m.memory_bytes(); }, map_);
}

LocalOdometryStep LocalNdtOdometry::step(const PointCloud& raw,
                                         const std::optional<Isometry3d>& T_prev_curr,
                                         const std::optional<Isometry3d>& T_start_end) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  LocalOdometryStep out;
  // Constant velocity (smoothed), unless another sensor gives the motion.
  const std::size_t n = poses_.size();
  const Isometry3d motion = T_prev_curr ? *T_prev_curr : velocity_.motion();
  const Isometry3d sweep = T_start_end ? *T_start_end : motion;
  // The class filter goes by label, so it may come first: the deskew then works in place on its
  // copy, and the range gate sees the deskewed points.
  PointCloud scan = config_.drop_transient ? map::without_transient(raw) : raw;
  if (config_.period_s > 0.0)
    deskew(scan, sweep, config_.period_s, config_.registration.num_threads);
  const PointCloud kept = registration::range_filtered(scan, config_.source.min_range_m);
  const Isometry3d predicted = n == 0 ? Isometry3d::Identity() : Isometry3d(poses_.back() * motion);
  out.T_odom_lidar = predicted;
  if (n > 0) {
    const registration::NdtTarget target = registration::make_target(local_map());
    const registration::GatedRegistration r = registration::align_d2d_gated(
        target, kept, predicted, config_.source, config_.window.map, config_.registration,
        config_.max_correction_m, config_.max_correction_deg);
    out.registration = r.result;
    out.rejected = r.rejected;
    out.T_odom_lidar = r.T;
    // A rejected scan keeps the velocity (unless there is none yet).
    if (!out.rejected || !velocity_.known())
      velocity_.update(poses_.back().inverse() * out.T_odom_lidar);
  } else if (T_prev_curr) {
    velocity_.update(*T_prev_curr);
  }
  const auto t1 = Clock::now();
  std::visit([&](auto& m) { m.add_scan(kept, out.T_odom_lidar); }, map_);
  poses_.push_back(out.T_odom_lidar);
  out.map_cells = local_map().size();
  out.memory_bytes = memory_bytes();
  const auto t2 = Clock::now();
  out.register_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  out.update_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
  return out;
}

}  // namespace ndtkit::localmap
