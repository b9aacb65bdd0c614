// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/target.hpp"

#include <Eigen/LU>
#include <algorithm>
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

NdtTarget::NdtTarget(std::vector<Gaussian> cells, double leaf_size_m)
    : leaf_size_(leaf_size_m), inv_leaf_(1.0 / leaf_size_m) {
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
  leaves_.reserve(cells.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    const std::uint64_t key = keys[order[i]];
    while (j < order.size() && keys[order[j]] == key) cells_.push_back(cells[order[j++]]);
    leaves_.emplace(key, (static_cast<std::uint64_t>(i) << 32) | static_cast<std::uint64_t>(j));
    i = j;
  }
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

std::vector<Gaussian> make_source_gaussians(const map::NdtMap& map) {
  return usable_gaussians(map);
}

}  // namespace ndtkit::registration
