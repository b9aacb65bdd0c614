// SPDX-License-Identifier: BSD-3-Clause
// The local map of KISS-ICP (Vizzo et al. 2023, §III-C): a voxel hash map holding at most N points
// per voxel; nearest neighbours are searched in the 27 voxels around a query, and voxels farther
// than the maximum range from the sensor are dropped. Written by hand: no packaged library keeps
// a bounded, per-voxel point store with this update rule.
#pragma once

#include <tsl/robin_map.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <vector>

#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::odometry {

class VoxelHashMap {
 public:
  /// voxel_m > 0; 1 <= max_points_per_voxel <= 255.
  VoxelHashMap(double voxel_m, int max_points_per_voxel);

  /// Adds points (map frame) observed at `stamp` (any increasing counter, e.g. the scan index).
  /// A point is stored if its voxel holds fewer than max points and none of them lies within
  /// voxel / sqrt(max points) of it; the voxel is marked as seen at `stamp` either way.
  void add(std::span<const Eigen::Vector3d> points_map, std::uint32_t stamp = 0);
  /// Drops every voxel whose first point lies farther than max_distance_m from `origin`, and
  /// every voxel last seen before `min_stamp`.
  void remove_far(const Eigen::Vector3d& origin, double max_distance_m,
                  std::uint32_t min_stamp = 0);

  /// Closest map point within the 27 voxels around `q`; false if there is none. Neighbour voxels
  /// whose box lies farther than the best point found so far are not looked up.
  bool nearest(const Eigen::Vector3d& q, Eigen::Vector3d& out, double& dist2) const;

  bool empty() const { return keys_.empty(); }
  std::size_t num_voxels() const { return keys_.size(); }
  std::size_t num_points() const;
  double voxel_size() const { return voxel_m_; }
  /// Every stored point (for inspection and tests), in no particular order.
  std::vector<Eigen::Vector3d> points() const;

 private:
  Eigen::Vector3f* block(std::uint32_t i) { return points_.data() + std::size_t(i) * max_points_; }
  const Eigen::Vector3f* block(std::uint32_t i) const {
    return points_.data() + std::size_t(i) * max_points_;
  }

  double voxel_m_;
  double inv_voxel_;
  std::size_t max_points_;
  float min_spacing2_;  ///< squared minimum distance between the points of one voxel
  // Voxel key -> block index; block i holds counts_[i] points at points_[i * max_points_ ...]
  // (floats: finer than 1 mm within 16 km of the odometry frame's origin).
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index_;
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint8_t> counts_;
  std::vector<std::uint32_t> last_seen_;
  std::vector<Eigen::Vector3f> points_;
};

}  // namespace ndtkit::odometry
