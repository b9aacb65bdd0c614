// SPDX-License-Identifier: BSD-3-Clause
// How well a map explains the data: held-out log-likelihood under the map's Gaussians and the
// point-cloud entropy (ROADVIEW D5.7 Eq. 1), used to compare NDT and EA-NDT maps at equal size.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "ndtkit/registration/target.hpp"

namespace ndtkit::eval {

struct MapLikelihood {
  /// Mean over the points of log p(x), p the map as a Gaussian mixture with weights n_j / sum n
  /// (covariances regularised as for registration), summed over the cells in the 27 search
  /// leaves around x, floored at kLikelihoodFloor. Nats; higher explains the points better.
  double mean_log_likelihood = 0.0;
  /// Share of points with a cell in the 27 leaves around them.
  double coverage = 0.0;
  /// Mean log p(x) over the covered points only (the floor excluded).
  double mean_log_likelihood_covered = 0.0;
  std::size_t points = 0;
};

/// Density floor, 1/m^3: a point no cell explains counts as log(1e-9).
inline constexpr double kLikelihoodFloor = 1e-9;

MapLikelihood map_log_likelihood(const registration::NdtTarget& map,
                                 std::span<const Eigen::Vector3d> points, int num_threads = 1);

/// `n` points drawn from the map's Gaussian mixture (cell j with probability n_j / sum n,
/// regularised covariance), deterministic for a seed.
std::vector<Eigen::Vector3d> sample_map(const registration::NdtTarget& map, std::size_t n,
                                        std::uint64_t seed);

struct EntropyConfig {
  int neighbours = 80;    ///< the k nearest neighbours each point is summed over (ROADVIEW D5.7)
  double sigma_m = 0.04;  ///< sigma of Eq. 1, metres
  /// Query points: in clouds larger than this, every point is a neighbour candidate but only a
  /// uniform deterministic stride of max_points points is summed over; the metric is reported
  /// per query point, so it compares clouds of any size (and the same points of one cloud under
  /// different poses).
  std::size_t max_points = 200000;
  int num_threads = 1;
};

/// ROADVIEW D5.7 Eq. 1, E = -sum_i sum_j exp(-|x_i - x_j|^2 / sigma^2) over the k nearest
/// neighbours j != i of each point, divided by the number of points evaluated (lower = crisper
/// cloud).
double point_cloud_entropy(std::span<const Eigen::Vector3d> points, const EntropyConfig& cfg = {});

struct MapQualityConfig {
  double radius_m = 0.3;            ///< neighbourhood radius, m (Razlaw et al. 2015 use 0.3 m)
  int min_neighbours = 5;           ///< points with fewer neighbours are skipped
  std::size_t max_points = 200000;  ///< query points, chosen as in EntropyConfig
  int num_threads = 1;
};

struct MapQuality {
  /// Mean map entropy: mean over the query points of 1/2 ln det(2 pi e Sigma) of the points
  /// within the radius (nats; lower = crisper).
  double mean_map_entropy = 0.0;
  /// Mean plane variance: mean smallest eigenvalue of the same covariances, m^2.
  double mean_plane_variance = 0.0;
  std::size_t points_evaluated = 0;
};

MapQuality map_quality(std::span<const Eigen::Vector3d> points, const MapQualityConfig& cfg = {});

}  // namespace ndtkit::eval
