// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localmap/keyframe_submaps.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ndtkit/core/error.hpp"

namespace ndtkit::localmap {

void KeyframeConfig::validate() const {
  map.validate();
  const auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw ConfigError(fmt::format("{}: must be a positive number, got {}", name, v));
    }
  };
  positive(keyframe_distance_m, "keyframe_distance_m");
  positive(keyframe_angle_deg, "keyframe_angle_deg");
  positive(active_radius_m, "active_radius_m");
  if (max_submaps < 1) throw ConfigError("max_submaps: must be >= 1, got 0");
}

KeyframeSubmaps::KeyframeSubmaps(KeyframeConfig config) : config_(config), composed_(config.map) {
  config_.validate();
}

bool KeyframeSubmaps::needs_keyframe(const Isometry3d& T_map_lidar) const {
  if (submaps_.empty()) return true;
  const Isometry3d T_kf_lidar = submaps_.back().T_map_keyframe.inverse() * T_map_lidar;
  const double angle_deg = Eigen::AngleAxisd(T_kf_lidar.linear()).angle() * 180.0 / M_PI;
  return T_kf_lidar.translation().norm() >= config_.keyframe_distance_m ||
         angle_deg >= config_.keyframe_angle_deg;
}

std::size_t KeyframeSubmaps::drop_submaps(const Isometry3d& T_map_lidar) {
  const Eigen::Vector3d p = T_map_lidar.translation();
  const double r2 = config_.active_radius_m * config_.active_radius_m;
  const std::size_t before = submaps_.size();
  // The current submap (back) always stays; others go when far away.
  std::vector<Submap> kept;
  kept.reserve(submaps_.size());
  for (std::size_t i = 0; i < submaps_.size(); ++i) {
    const bool current = i + 1 == submaps_.size();
    if (current || (submaps_[i].T_map_keyframe.translation() - p).squaredNorm() <= r2) {
      kept.push_back(std::move(submaps_[i]));
    }
  }
  submaps_ = std::move(kept);
  if (submaps_.size() > config_.max_submaps) {
    submaps_.erase(submaps_.begin(), submaps_.begin() + static_cast<std::ptrdiff_t>(
                                                            submaps_.size() - config_.max_submaps));
  }
  return before - submaps_.size();
}

SubmapUpdate KeyframeSubmaps::add_scan(const PointCloud& scan, const Isometry3d& T_map_lidar) {
  SubmapUpdate out;
  if (needs_keyframe(T_map_lidar)) {
    Submap s{next_id_++, T_map_lidar, map::NdtMap(config_.map, "keyframe"), 0};
    submaps_.push_back(std::move(s));
    out.new_keyframe = true;
    out.dropped = drop_submaps(T_map_lidar);
    composed_valid_ = false;
  }
  Submap& cur = submaps_.back();
  cur.cells.insert(scan, cur.T_map_keyframe.inverse() * T_map_lidar);
  ++cur.num_scans;
  if (composed_valid_) composed_.insert(scan, T_map_lidar);  // incremental until the next rebuild
  out.submap_id = cur.id;
  return out;
}

bool KeyframeSubmaps::set_keyframe_pose(std::uint64_t id, const Isometry3d& T_map_keyframe) {
  for (auto& s : submaps_) {
    if (s.id != id) continue;
    s.T_map_keyframe = T_map_keyframe;
    composed_valid_ = false;
    return true;
  }
  return false;
}

const map::NdtMap& KeyframeSubmaps::local_map() {
  if (composed_valid_) return composed_;
  composed_ = map::NdtMap(config_.map);
  for (const auto& s : submaps_) composed_.merge_transformed(s.cells, s.T_map_keyframe);
  composed_valid_ = true;
  return composed_;
}

std::size_t KeyframeSubmaps::memory_bytes() const {
  std::size_t bytes = composed_.memory_bytes();
  for (const auto& s : submaps_) bytes += s.cells.memory_bytes();
  return bytes;
}

}  // namespace ndtkit::localmap
