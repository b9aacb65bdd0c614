// SPDX-License-Identifier: BSD-3-Clause
// Registration-ready Gaussians with a search grid. A leaf of the grid holds every Gaussian whose
// mean lies inside it, so the same structure serves voxel NDT maps (one cell per leaf) and EA-NDT
// maps (several per leaf, ROADVIEW D5.7 §3.2.6).
#pragma once

#include <tsl/robin_map.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::registration {

struct Gaussian {
  Eigen::Vector3d mean;
  Eigen::Matrix3d cov;   ///< regularised covariance
  Eigen::Matrix3d icov;  ///< its inverse
  std::uint32_t count = 0;
  std::uint32_t label = 0;  ///< packed label vector (map/label_vector.hpp); 0 = unlabelled
};

/// Regularises `cov` (eigenvalue floor) and fills icov. Returns false if not invertible.
bool make_gaussian(const Eigen::Vector3d& mean, const Eigen::Matrix3d& cov, double min_eigen_ratio,
                   std::uint32_t count, std::uint32_t label, Gaussian& out);

/// The cells near each leaf for one neighbourhood, flattened: one hash lookup per query.
struct NeighbourIndex {
  tsl::robin_map<std::uint64_t, std::uint64_t, VoxelKeyHash> ranges;  ///< key -> begin<<32 | end
  std::vector<std::uint32_t> cells;                                   ///< indices into cells()
};

class NdtTarget;

/// A view for queries with one neighbourhood; cheap to copy, valid while the target lives.
class NeighbourView {
 public:
  /// Calls fn(const Gaussian&) for every cell in the 1, 7 or 27 leaves around p, in a fixed order.
  template <typename Fn>
  void for_each(const Eigen::Vector3d& p, Fn&& fn) const;

 private:
  friend class NdtTarget;
  NeighbourView(const NdtTarget& t, const NeighbourIndex& i) : target_(&t), index_(&i) {}
  const NdtTarget* target_;
  const NeighbourIndex* index_;
};

class NdtTarget {
 public:
  NdtTarget(std::vector<Gaussian> cells, double leaf_size_m);
  ~NdtTarget();
  NdtTarget(NdtTarget&&) noexcept;
  NdtTarget& operator=(NdtTarget&&) noexcept;

  double leaf_size() const { return leaf_size_; }
  double inv_leaf_size() const { return inv_leaf_; }
  const std::vector<Gaussian>& cells() const { return cells_; }
  std::size_t size() const { return cells_.size(); }

  /// Query view for a neighbourhood. Its index is built on first use (thread-safe) and kept.
  NeighbourView neighbours(Neighbourhood nb) const;

  /// Convenience: neighbours(nb).for_each(p, fn).
  template <typename Fn>
  void for_each_near(const Eigen::Vector3d& p, Neighbourhood nb, Fn&& fn) const {
    neighbours(nb).for_each(p, fn);
  }

 private:
  struct Lazy;
  double leaf_size_;
  double inv_leaf_;
  std::vector<Gaussian> cells_;  // sorted by leaf
  std::unique_ptr<Lazy> lazy_;
};

template <typename Fn>
void NeighbourView::for_each(const Eigen::Vector3d& p, Fn&& fn) const {
  const VoxelCoord c = voxel_coord(p, target_->inv_leaf_size());
  if (!voxel_in_range(c)) return;
  const auto it = index_->ranges.find(pack_voxel(c));
  if (it == index_->ranges.end()) return;
  const auto begin = static_cast<std::uint32_t>(it->second >> 32);
  const auto end = static_cast<std::uint32_t>(it->second);
  const Gaussian* cells = target_->cells().data();
  for (std::uint32_t i = begin; i < end; ++i) fn(cells[index_->cells[i]]);
}

/// Target from an NDT map: every cell with >= min_points_per_cell points, regularised by the
/// map's min_eigen_ratio; leaves are the map's voxels.
NdtTarget make_target(const map::NdtMap& map);

/// Target from a map file's cells (NDT or EA-NDT; the label vector travels in Gaussian::label);
/// leaves of the file's cell size (the EA-NDT search grid, ROADVIEW D5.7 §3.2.6).
NdtTarget make_target(const map::MapFileContent& content);

/// Source Gaussians of D2D registration: the usable cells of a (source-frame) NDT map.
std::vector<Gaussian> make_source_gaussians(const map::NdtMap& map);

}  // namespace ndtkit::registration
