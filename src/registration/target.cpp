// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/target.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <mutex>
#include <numeric>

#include "ndtkit/core/error.hpp"

namespace ndtkit::registration {

bool make_gaussian(const Eigen::Vector3d& mean, const Eigen::Matrix3d& cov, double min_eigen_ratio,
                   std::uint32_t count, std::uint32_t label, Gaussian& out) {
  if (!mean.allFinite() || !cov.allFinite()) return false;
  out.mean = mean;
  out.cov = map::regularize_covariance(cov, min_eigen_ratio);
  bool invertible = false;
  double det = 0.0;
  out.cov.computeInverseAndDetWithCheck(out.icov, det, invertible, 0.0);
  out.count = count;
  out.label = label;
  return invertible && det > 0.0 && out.icov.allFinite();
}

struct NdtTarget::Lazy {
  std::once_flag once[3];
  NeighbourIndex index[3];
};

NdtTarget::NdtTarget(std::vector<Gaussian> cells, double leaf_size_m)
    : leaf_size_(leaf_size_m), inv_leaf_(1.0 / leaf_size_m), lazy_(std::make_unique<Lazy>()) {
  if (!(leaf_size_m > 0.0)) throw InvalidArgument("NdtTarget: leaf size must be > 0");
  std::vector<std::uint64_t> keys(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) {
    keys[i] = pack_voxel(voxel_coord(cells[i].mean, inv_leaf_));
  }
  std::vector<std::uint32_t> order(cells.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
  cells_.reserve(cells.size());
  for (std::uint32_t i : order) cells_.push_back(cells[i]);
}

NdtTarget::~NdtTarget() = default;
NdtTarget::NdtTarget(NdtTarget&&) noexcept = default;
NdtTarget& NdtTarget::operator=(NdtTarget&&) noexcept = default;

namespace {

std::vector<VoxelCoord> offsets(Neighbourhood nb) {
  std::vector<VoxelCoord> out = {VoxelCoord(0, 0, 0)};
  if (nb == Neighbourhood::k7) {
    for (int a = 0; a < 3; ++a)
      for (int s : {-1, 1}) {
        VoxelCoord o(0, 0, 0);
        o[a] = s;
        out.push_back(o);
      }
  } else if (nb == Neighbourhood::k27) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          if (dx || dy || dz) out.emplace_back(dx, dy, dz);
  }
  return out;
}

/// For every leaf within the neighbourhood of an occupied leaf, the cells of its neighbour
/// leaves, visited in the fixed offset order (so sums are deterministic).
NeighbourIndex build_index(const std::vector<Gaussian>& cells, double inv_leaf, Neighbourhood nb) {
  tsl::robin_map<std::uint64_t, std::uint64_t, VoxelKeyHash> occupied;  // leaf -> range in cells
  for (std::size_t i = 0; i < cells.size();) {
    const VoxelCoord c = voxel_coord(cells[i].mean, inv_leaf);
    std::size_t j = i;
    while (j < cells.size() && voxel_coord(cells[j].mean, inv_leaf) == c) ++j;
    occupied.emplace(pack_voxel(c), (static_cast<std::uint64_t>(i) << 32) | j);
    i = j;
  }
  const std::vector<VoxelCoord> offs = offsets(nb);
  std::vector<std::uint64_t> query_leaves;
  {
    tsl::robin_map<std::uint64_t, char, VoxelKeyHash> seen;
    for (const auto& [key, range] : occupied) {
      const VoxelCoord c = unpack_voxel(key);
      for (const VoxelCoord& o : offs) {
        const VoxelCoord q = c + o;
        if (voxel_in_range(q) && seen.emplace(pack_voxel(q), 0).second) {
          query_leaves.push_back(pack_voxel(q));
        }
      }
    }
  }
  std::sort(query_leaves.begin(), query_leaves.end());
  NeighbourIndex index;
  index.ranges.reserve(query_leaves.size());
  for (std::uint64_t key : query_leaves) {
    const VoxelCoord q = unpack_voxel(key);
    const auto begin = static_cast<std::uint64_t>(index.cells.size());
    for (const VoxelCoord& o : offs) {
      const VoxelCoord n = q + o;
      if (!voxel_in_range(n)) continue;
      const auto it = occupied.find(pack_voxel(n));
      if (it == occupied.end()) continue;
      for (std::uint64_t k = it->second >> 32; k < (it->second & 0xFFFFFFFFu); ++k) {
        index.cells.push_back(static_cast<std::uint32_t>(k));
      }
    }
    index.ranges.emplace(key, (begin << 32) | index.cells.size());
  }
  return index;
}

int slot(Neighbourhood nb) { return nb == Neighbourhood::k1 ? 0 : nb == Neighbourhood::k7 ? 1 : 2; }

}  // namespace

NeighbourView NdtTarget::neighbours(Neighbourhood nb) const {
  const int k = slot(nb);
  std::call_once(lazy_->once[k], [&] { lazy_->index[k] = build_index(cells_, inv_leaf_, nb); });
  return NeighbourView(*this, lazy_->index[k]);
}

namespace {

std::vector<Gaussian> usable_gaussians(const map::NdtMap& map) {
  std::vector<Gaussian> out;
  out.reserve(map.usable_size());
  for (const map::CellStats& c : map.cells()) {
    if (c.count < map.config().min_points_per_cell) continue;
    Gaussian g;
    if (make_gaussian(c.mean, c.covariance(), map.config().min_eigen_ratio, c.count, 0, g)) {
      out.push_back(g);
    }
  }
  return out;
}

}  // namespace

NdtTarget make_target(const map::NdtMap& map) {
  return NdtTarget(usable_gaussians(map), map.cell_size());
}

NdtTarget make_target(const map::MapFileContent& content) {
  std::vector<Gaussian> cells;
  cells.reserve(content.cells.size());
  for (const map::StoredCell& c : content.cells) {
    if (c.count < content.info.min_points_per_cell) continue;
    Gaussian g;
    if (make_gaussian(c.mean, map::unpack_cov(c.cov), content.info.min_eigen_ratio, c.count,
                      c.label, g)) {
      cells.push_back(g);
    }
  }
  return NdtTarget(std::move(cells), content.info.cell_size_m);
}

std::vector<Gaussian> make_source_gaussians(const map::NdtMap& map) {
  return usable_gaussians(map);
}

}  // namespace ndtkit::registration
