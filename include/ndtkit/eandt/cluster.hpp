// SPDX-License-Identifier: BSD-3-Clause
// Instance clustering (Euclidean region growing, ROADVIEW D5.7 §3.2.2) and weighted k-means++
// (Arthur & Vassilvitskii 2007; ROADVIEW D5.7 §3.2.3-3.2.4) on voxel means.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace ndtkit::eandt {

struct Clusters {
  std::vector<int> id;  ///< per element: cluster index, or -1 (cluster below the minimum weight)
  int count = 0;        ///< clusters kept, numbered in order of their first element
};

/// Euclidean region growing: elements whose positions lie within distance_m of each other are
/// joined, transitively; clusters with a total weight below min_weight are discarded.
/// Exact for the given positions (grid of edge distance_m/sqrt(3): elements sharing a cell are
/// always joined, pairs in nearby cells are tested). Deterministic.
Clusters euclidean_clusters(std::span<const Eigen::Vector3d> positions,
                            std::span<const std::uint32_t> weights, double distance_m,
                            std::uint64_t min_weight);

struct KMeans {
  std::vector<int> assignment;  ///< per element, in [0, centres.size())
  std::vector<Eigen::Vector3d> centres;
};

/// Weighted k-means: k-means++ seeding (D^2 weighting times the element weight, drawn from a
/// stride subsample of at most max(2000, 20 k) elements), then Lloyd
/// iterations (stops early when fewer than 1 in 1000 assignments change). k is capped by the number
/// of elements. Nearest-centre search uses a grid of edge `grid_m` around each element and falls
/// back to all centres when the nearest one found is farther than grid_m, so it is exact.
KMeans kmeans_pp(std::span<const Eigen::Vector3d> positions, std::span<const double> weights, int k,
                 int iterations, double grid_m, std::mt19937_64& rng);

}  // namespace ndtkit::eandt
