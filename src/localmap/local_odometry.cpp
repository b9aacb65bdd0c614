// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localmap/local_odometry.hpp"

#include <fmt/format.h>

#include <chrono>

#include "ndtkit/core/error.hpp"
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

/// The tracking loop's configuration: dynamic classes out, the deskew over one period, the
/// source's range gate; one scan per period.
tracking::LocalTrackerConfig tracker_config(const LocalOdometryConfig& c) {
  c.validate();
  tracking::LocalTrackerConfig t;
  t.preprocess.drop_transient = c.drop_transient;
  t.preprocess.deskew = c.period_s > 0.0;
  t.preprocess.sweep_period_s = c.period_s > 0.0 ? c.period_s : 0.1;
  t.preprocess.min_range_m = c.source.min_range_m;
  t.source = c.source;
  t.source_cells = c.window.map;
  t.registration = c.registration;
  t.velocity_gain = c.velocity_gain;
  t.scan_interval_s = t.preprocess.sweep_period_s;
  t.max_correction_m = c.max_correction_m;
  t.max_correction_deg = c.max_correction_deg;
  return t;
}

}  // namespace

LocalNdtOdometry::Map::Map(const LocalOdometryConfig& c) : m_(make_map(c)) {}

const map::NdtMap& LocalNdtOdometry::Map::local_map() {
  if (auto* w = std::get_if<SlidingWindowMap>(&m_)) return w->map();
  return std::get<KeyframeSubmaps>(m_).local_map();
}

registration::NdtTarget LocalNdtOdometry::Map::target(const Isometry3d&) {
  return registration::make_target(local_map());
}

void LocalNdtOdometry::Map::add(const PointCloud& scan, const Isometry3d& T_map_lidar) {
  std::visit([&](auto& m) { m.add_scan(scan, T_map_lidar); }, m_);
}

std::size_t LocalNdtOdometry::Map::cells() { return local_map().size(); }

std::size_t LocalNdtOdometry::Map::memory_bytes() const {
  return std::visit([](const auto& m) { return m.memory_bytes(); }, m_);
}

LocalNdtOdometry::LocalNdtOdometry(LocalOdometryConfig config)
    : map_(std::make_unique<Map>(config)), tracker_(tracker_config(config), *map_) {}

const map::NdtMap& LocalNdtOdometry::local_map() { return map_->local_map(); }

std::size_t LocalNdtOdometry::memory_bytes() const { return map_->memory_bytes(); }

LocalOdometryStep LocalNdtOdometry::step(const PointCloud& scan,
                                         const std::optional<Isometry3d>& T_prev_curr,
                                         const std::optional<Isometry3d>& T_start_end) {
  return tracker_.step(scan, T_prev_curr, T_start_end);
}

}  // namespace ndtkit::localmap
