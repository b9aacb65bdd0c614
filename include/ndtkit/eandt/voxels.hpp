// SPDX-License-Identifier: BSD-3-Clause
// The aggregated, labelled point cloud of a map drive as averaging voxels per semantic class:
// the input of EA-NDT building. Each voxel keeps the exact statistics of its points (Saarinen et
// al. (IROS 2013) Eq. 1-2), so cells computed from voxels equal cells computed from the points.
#pragma once

#include <tbb/task_arena.h>
#include <tsl/robin_map.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/map/cell_stats.hpp"
#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::eandt {

/// Voxels of one semantic class.
struct ClassVoxels {
  std::vector<std::uint64_t> keys;    ///< packed voxel coordinates
  std::vector<map::CellStats> stats;  ///< same order
  /// key -> position; may be empty after VoxelAccumulator::take() (add() rebuilds it)
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index;
  std::size_t points() const;
  void add(std::uint64_t key, const map::CellStats& s);
};

class SemanticVoxels {
 public:
  explicit SemanticVoxels(double voxel_m = 0.1);

  double voxel_size() const { return voxel_m_; }
  /// Adds every point of a map-frame cloud under its semantic class (0 if unlabelled).
  void insert(const PointCloud& cloud_map);
  /// Adds the points `indices` of `cloud_map` whose voxel keys are `keys[i]`.
  void insert_indexed(const PointCloud& cloud_map, std::span<const std::uint64_t> keys,
                      std::span<const std::uint32_t> indices);
  /// Exact merge (voxel by voxel); same voxel size required.
  void merge(SemanticVoxels&& other);
  /// Adds a prepared voxel (used when relabelling).
  void add(std::uint16_t semantic, std::uint64_t key, const map::CellStats& s);

  const std::map<std::uint16_t, ClassVoxels>& classes() const { return classes_; }
  std::map<std::uint16_t, ClassVoxels>& mutable_classes() { return classes_; }
  std::size_t points() const;
  std::size_t voxels() const;
  /// What the classes mean: semantic (the scans' labels) unless relabel_geometric made them.
  map::LabelSpace label_space() const { return label_space_; }
  void set_label_space(map::LabelSpace s) { label_space_ = s; }

 private:
  double voxel_m_;
  double inv_;
  map::LabelSpace label_space_ = map::LabelSpace::semantic;
  std::map<std::uint16_t, ClassVoxels> classes_;
};

/// Parallel, deterministic accumulation of many clouds: voxels are split into a fixed number of
/// shards by key, each shard filled by one task in cloud order, so the result does not depend on
/// the thread count and no per-scan partial maps are merged.
class VoxelAccumulator {
 public:
  static constexpr int kShards = 16;
  /// A cloud with its voxel keys computed and its points grouped by shard (thread-safe to make).
  struct Prepared {
    PointCloud cloud;
    std::vector<std::uint64_t> keys;                 ///< per point (valid where the point is used)
    std::vector<std::uint32_t> order;                ///< point indices grouped by shard
    std::array<std::uint32_t, kShards + 1> begin{};  ///< shard s: order[begin[s], begin[s+1])
  };
  VoxelAccumulator(double voxel_m, int num_threads);
  ~VoxelAccumulator();
  Prepared prepare(PointCloud cloud_map) const;
  /// Adds a prepared map-frame cloud (labels as in SemanticVoxels::insert).
  void insert(const Prepared& cloud);
  /// The accumulated voxels (shards concatenated in shard order per class).
  SemanticVoxels take();

 private:
  double voxel_m_;
  std::vector<SemanticVoxels> shards_;
  std::unique_ptr<tbb::task_arena> arena_;
};

}  // namespace ndtkit::eandt
