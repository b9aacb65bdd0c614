// SPDX-License-Identifier: BSD-3-Clause
// Keyframe submaps (the local-NDT survey, "keyframe pose graphs"): scans are merged into the NDT
// submap of the current keyframe, in that keyframe's frame; a new keyframe starts after a set
// distance or turn. Submaps far from the vehicle are dropped (bounded memory), and a pose-graph
// correction moves a submap by its keyframe pose without touching its cell statistics.
#pragma once

#include <cstdint>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/ndt_map.hpp"

namespace ndtkit::localmap {

struct KeyframeConfig {
  double keyframe_distance_m = 10.0;  ///< new keyframe after this travel from the current one, m
  double keyframe_angle_deg = 30.0;   ///< ... or this much heading change, degrees
  double active_radius_m = 60.0;      ///< submaps whose keyframe is further away are dropped, m
  std::size_t max_submaps = 12;       ///< at most this many submaps (oldest dropped first); >= 1
  map::NdtMapConfig map;              ///< cells of every submap and of the composed local map
  void validate() const;              ///< throws ConfigError naming the bad field
};

struct Submap {
  std::uint64_t id = 0;                                ///< 0, 1, 2, ... in creation order
  Isometry3d T_map_keyframe = Isometry3d::Identity();  ///< the keyframe's pose
  map::NdtMap cells;                                   ///< statistics, keyframe frame
  std::size_t num_scans = 0;
};

struct SubmapUpdate {
  std::uint64_t submap_id = 0;  ///< the submap the scan went into
  bool new_keyframe = false;    ///< that submap was started by this scan
  std::size_t dropped = 0;      ///< submaps dropped by this scan
};

class KeyframeSubmaps {
 public:
  explicit KeyframeSubmaps(KeyframeConfig config = {});

  /// Merges `scan` (lidar frame, at T_map_lidar) into the current submap, starting a new keyframe
  /// at T_map_lidar first when the distance or angle says so, then drops far and surplus submaps.
  SubmapUpdate add_scan(const PointCloud& scan, const Isometry3d& T_map_lidar);

  /// Moves submap `id` to a corrected keyframe pose (after loop closure); false if it is gone.
  bool set_keyframe_pose(std::uint64_t id, const Isometry3d& T_map_keyframe);

  /// All kept submaps composed in the map frame (NdtMap::merge_transformed). Rebuilt lazily when
  /// the submap set or a pose changed; scans added in between are merged in incrementally.
  const map::NdtMap& local_map();

  const std::vector<Submap>& submaps() const { return submaps_; }
  /// Heap bytes of the submaps and of the composed local map.
  std::size_t memory_bytes() const;
  const KeyframeConfig& config() const { return config_; }

 private:
  bool needs_keyframe(const Isometry3d& T_map_lidar) const;
  std::size_t drop_submaps(const Isometry3d& T_map_lidar);

  KeyframeConfig config_;
  std::vector<Submap> submaps_;  // oldest first; back() is the current one
  std::uint64_t next_id_ = 0;
  map::NdtMap composed_;
  bool composed_valid_ = false;
};

}  // namespace ndtkit::localmap
