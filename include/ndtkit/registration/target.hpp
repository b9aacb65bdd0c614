// SPDX-License-Identifier: BSD-3-Clause
// Registration-ready Gaussians with a search grid. A leaf of the grid holds every Gaussian whose
// mean lies inside it, so the same structure serves voxel NDT maps (one cell per leaf) and EA-NDT
// maps (several per leaf, seed 001 §3.2.6).
#pragma once

#include <tsl/robin_map.h>

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::registration {

struct Gaussian {
  Eigen::Vector3d mean;
  Eigen::Matrix3d cov;   ///< regularised covariance
  Eigen::Matrix3d icov;  ///< its inverse
  std::uint32_t count = 0;
  std::uint32_t label = 0;
};

/// Regularises `cov` (eigenvalue floor) and fills icov. Returns false if not invertible.
bool make_gaussian(const Eigen::Vector3d& mean, const Eigen::Matrix3d& cov, double min_eigen_ratio,
                   std::uint32_t count, std::uint32_t label, Gaussian& out);

class NdtTarget {
 public:
  NdtTarget(std::vector<Gaussian> cells, double leaf_size_m);

  double leaf_size() const { return leaf_size_; }
  const std::vector<Gaussian>& cells() const { return cells_; }
  std::size_t size() const { return cells_.size(); }

  /// Calls fn(const Gaussian&) for every cell in the leaves around p (1, 7 or 27 leaves).
  template <typename Fn>
  void for_each_near(const Eigen::Vector3d& p, Neighbourhood nb, Fn&& fn) const;

 private:
  void visit_leaf(const VoxelCoord& c, auto& fn) const {
    if (!voxel_in_range(c)) return;
    const auto it = leaves_.find(pack_voxel(c));
    if (it == leaves_.end()) return;
    const std::uint32_t begin = static_cast<std::uint32_t>(it->second >> 32);
    const std::uint32_t end = static_cast<std::uint32_t>(it->second);
    for (std::uint32_t i = begin; i < end; ++i) fn(cells_[i]);
  }

  double leaf_size_;
  double inv_leaf_;
  std::vector<Gaussian> cells_;  // sorted by leaf
  tsl::robin_map<std::uint64_t, std::uint64_t, VoxelKeyHash> leaves_;  // key -> begin<<32 | end
};

template <typename Fn>
void NdtTarget::for_each_near(const Eigen::Vector3d& p, Neighbourhood nb, Fn&& fn) const {
  const VoxelCoord c = voxel_coord(p, inv_leaf_);
  visit_leaf(c, fn);
  if (nb == Neighbourhood::k1) return;
  if (nb == Neighbourhood::k7) {
    for (int a = 0; a < 3; ++a) {
      VoxelCoord m = c, q = c;
      --m[a];
      ++q[a];
      visit_leaf(m, fn);
      visit_leaf(q, fn);
    }
    return;
  }
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz)
        if (dx || dy || dz) visit_leaf(VoxelCoord(c.x() + dx, c.y() + dy, c.z() + dz), fn);
}

/// Target from an NDT map: every cell with >= min_points_per_cell points, regularised by the
/// map's min_eigen_ratio; leaves are the map's voxels.
NdtTarget make_target(const map::NdtMap& map);

/// Source Gaussians of D2D registration: the usable cells of a (source-frame) NDT map.
std::vector<Gaussian> make_source_gaussians(const map::NdtMap& map);

}  // namespace ndtkit::registration
