// SPDX-License-Identifier: BSD-3-Clause
// A hashed voxel grid of Gaussian cells (classic NDT map) that grows scan by scan.
#pragma once

#include <tsl/robin_map.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/map/cell_stats.hpp"

namespace ndtkit::map {

struct NdtMapConfig {
  double cell_size_m = 1.0;               ///< voxel edge length, metres (> 0)
  std::uint32_t min_points_per_cell = 5;  ///< cells with fewer points are not used as Gaussians
  double min_eigen_ratio = 0.01;          ///< eigenvalue floor relative to the largest (Magnusson)
  /// Maps built from a scan sequence (build_ndt_map of a sequence): the surface is sampled once
  /// per voxel of this edge, metres, over all scans together (the first scan to see a voxel gives
  /// its points' mean), so a cell weighs surfaces by area, not by how often or how close the
  /// drive passed them (0 = off: every point counts).
  double sample_voxel_m = 0.0;
  void validate() const;  ///< throws ConfigError naming the bad field
};

class NdtMap {
 public:
  explicit NdtMap(NdtMapConfig config = {}, std::string frame = "map");

  /// Adds every finite point of `cloud`, mapped into the map frame by T_map_cloud.
  void insert(const PointCloud& cloud, const Isometry3d& T_map_cloud);
  /// Adds one point (map frame).
  void insert_point(const Eigen::Vector3d& p_map, double intensity);
  /// Exact merge of another map with the same cell size (Saarinen et al. (IROS 2013) Eq. 1-2 per
  /// cell).
  void merge(const NdtMap& other);
  /// Adds (merges) prepared statistics into the voxel that contains `stats.mean`.
  void merge_cell(const CellStats& stats);
  /// Exact inverse of merge(): removes, voxel by voxel, the statistics of a map merged in before
  /// (CellStats::subtract); voxels left without points are erased. InvalidArgument if the cell
  /// sizes differ or `part` holds a voxel this map does not.
  void subtract(const NdtMap& part);
  /// The same for statistics kept as (voxel key, cell) pairs, e.g. a scan's cells() and keys().
  void subtract(std::span<const std::uint64_t> keys, std::span<const CellStats> cells);
  /// Merges every cell of `other` moved by the rigid transform T_this_other (mean R mu + t,
  /// scatter R S R^T) into the voxel of its moved mean: submaps re-anchored after a pose update.
  void merge_transformed(const NdtMap& other, const Isometry3d& T_this_other);
  /// The map of voxels `factor` (>= 1) times as large, each cell merged from the cells of this
  /// map's voxels inside it (exact, Saarinen et al. (IROS 2013) Eq. 1-2): the map the same points
  /// build at that size, up to rounding, without visiting the points again.
  NdtMap coarsened(int factor) const;
  /// Heap bytes held (cells, keys and the hash index).
  std::size_t memory_bytes() const;

  const NdtMapConfig& config() const { return config_; }
  const std::string& frame() const { return frame_; }
  double cell_size() const { return config_.cell_size_m; }
  /// Number of voxels with at least one point.
  std::size_t size() const { return cells_.size(); }
  /// Number of voxels with at least min_points_per_cell points.
  std::size_t usable_size() const;
  const std::vector<CellStats>& cells() const { return cells_; }
  const std::vector<std::uint64_t>& keys() const { return keys_; }
  /// Index into cells() of the voxel containing p, or -1.
  std::int64_t find(const Eigen::Vector3d& p_map) const;

 private:
  CellStats& cell_at(const Eigen::Vector3d& p_map);
  CellStats& cell_of_key(std::uint64_t key);

  NdtMapConfig config_;
  std::string frame_;
  double inv_cell_;
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index_;
  std::vector<std::uint64_t> keys_;
  std::vector<CellStats> cells_;
  // The voxel of the last cell_at(): a scan's consecutive points mostly share one, and skipping
  // their hash lookups takes 10-15 % off a source NDT's build (KITTI). ~0 is no key (keys use 63
  // bits); subtract() reorders cells and resets it.
  std::uint64_t last_key_ = ~std::uint64_t{0};
  std::uint32_t last_index_ = 0;
};

/// Builds one map from a cloud in its own frame (the source NDT of a scan).
NdtMap build_ndt_map(const PointCloud& cloud, const NdtMapConfig& config);

}  // namespace ndtkit::map
