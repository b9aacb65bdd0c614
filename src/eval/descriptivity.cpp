// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/eval/descriptivity.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <nanoflann.hpp>
#include <numbers>
#include <random>

namespace ndtkit::eval {

MapLikelihood map_log_likelihood(const registration::NdtTarget& map,
                                 std::span<const Eigen::Vector3d> points, int num_threads) {
  MapLikelihood out;
  out.points = points.size();
  if (points.empty() || map.size() == 0) return out;
  double total = 0.0;
  for (const auto& g : map.cells()) total += g.count;
  // Per cell: log weight - 0.5 log det(2 pi Sigma).
  std::vector<double> log_norm(map.size());
  const auto* base = map.cells().data();
  for (std::size_t j = 0; j < map.size(); ++j) {
    const auto& g = map.cells()[j];
    log_norm[j] = std::log(g.count / total) -
                  0.5 * std::log((2.0 * std::numbers::pi) * (2.0 * std::numbers::pi) *
                                 (2.0 * std::numbers::pi) * g.cov.determinant());
  }
  const auto view = map.neighbours(registration::Neighbourhood::k27);
  struct Acc {
    double all = 0.0, covered = 0.0;
    std::size_t n_covered = 0;
  };
  tbb::task_arena arena(std::max(1, num_threads));
  const Acc acc = arena.execute([&] {
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, points.size(), 1024), Acc{},
        [&](const tbb::blocked_range<std::size_t>& r, Acc a) {
          for (std::size_t i = r.begin(); i < r.end(); ++i) {
            double p = 0.0;
            bool any = false;
            view.for_each(points[i], [&](const registration::Gaussian& g) {
              const Eigen::Vector3d e = points[i] - g.mean;
              p +=
                  std::exp(log_norm[static_cast<std::size_t>(&g - base)] - 0.5 * e.dot(g.icov * e));
              any = true;
            });
            const double ll = std::log(std::max(p, kLikelihoodFloor));
            a.all += ll;
            if (any) {
              a.covered += ll;
              ++a.n_covered;
            }
          }
          return a;
        },
        [](Acc a, const Acc& b) {
          return Acc{a.all + b.all, a.covered + b.covered, a.n_covered + b.n_covered};
        });
  });
  out.mean_log_likelihood = acc.all / static_cast<double>(points.size());
  out.coverage = static_cast<double>(acc.n_covered) / static_cast<double>(points.size());
  if (acc.n_covered > 0) {
    out.mean_log_likelihood_covered = acc.covered / static_cast<double>(acc.n_covered);
  }
  return out;
}

std::vector<Eigen::Vector3d> sample_map(const registration::NdtTarget& map, std::size_t n,
                                        std::uint64_t seed) {
  std::vector<Eigen::Vector3d> out;
  if (map.size() == 0 || n == 0) return out;
  std::vector<double> w(map.size());
  std::vector<Eigen::Matrix3d> L(map.size());
  for (std::size_t j = 0; j < map.size(); ++j) {
    w[j] = map.cells()[j].count;
    L[j] = map.cells()[j].cov.llt().matrixL();
  }
  std::mt19937_64 rng(seed);
  std::discrete_distribution<std::size_t> pick(w.begin(), w.end());
  std::normal_distribution<double> normal;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = pick(rng);
    const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
    out.push_back(map.cells()[j].mean + L[j] * z);
  }
  return out;
}

namespace {

struct Cloud {  // nanoflann dataset adaptor
  std::span<const Eigen::Vector3d> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud,
                                                 3, std::size_t>;

}  // namespace

namespace {

/// Indices of the query points: all, or a deterministic uniform stride of max_points.
std::vector<std::size_t> query_indices(std::size_t n, std::size_t max_points) {
  const std::size_t m = std::min(n, std::max<std::size_t>(1, max_points));
  std::vector<std::size_t> idx(m);
  const double stride = static_cast<double>(n) / static_cast<double>(m);
  for (std::size_t i = 0; i < m; ++i)
    idx[i] = static_cast<std::size_t>(static_cast<double>(i) * stride);
  return idx;
}

}  // namespace

double point_cloud_entropy(std::span<const Eigen::Vector3d> points, const EntropyConfig& cfg) {
  if (points.size() < 2) return 0.0;
  const Cloud cloud{points};
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  const std::vector<std::size_t> queries = query_indices(points.size(), cfg.max_points);
  const std::size_t k =
      std::min<std::size_t>(static_cast<std::size_t>(cfg.neighbours) + 1, points.size());
  const double inv_s2 = 1.0 / (cfg.sigma_m * cfg.sigma_m);
  tbb::task_arena arena(std::max(1, cfg.num_threads));
  const double sum = arena.execute([&] {
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, queries.size(), 512), 0.0,
        [&](const tbb::blocked_range<std::size_t>& r, double s) {
          std::vector<std::size_t> idx(k);
          std::vector<double> d2(k);
          for (std::size_t q = r.begin(); q < r.end(); ++q) {
            const std::size_t i = queries[q];
            const std::size_t found = tree.knnSearch(points[i].data(), k, idx.data(), d2.data());
            for (std::size_t m = 0; m < found; ++m) {
              if (idx[m] != i) s += std::exp(-d2[m] * inv_s2);
            }
          }
          return s;
        },
        [](double a, double b) { return a + b; });
  });
  return -sum / static_cast<double>(queries.size());
}

MapQuality map_quality(std::span<const Eigen::Vector3d> points, const MapQualityConfig& cfg) {
  MapQuality out;
  if (points.size() < 2) return out;
  const Cloud cloud{points};
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  const std::vector<std::size_t> queries = query_indices(points.size(), cfg.max_points);
  const double r2 = cfg.radius_m * cfg.radius_m;  // nanoflann's L2_Simple radius is squared
  struct Acc {
    double entropy = 0.0, plane_variance = 0.0;
    std::size_t n = 0;
  };
  tbb::task_arena arena(std::max(1, cfg.num_threads));
  const Acc acc = arena.execute([&] {
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, queries.size(), 256), Acc{},
        [&](const tbb::blocked_range<std::size_t>& r, Acc a) {
          std::vector<std::pair<std::size_t, double>> found;
          for (std::size_t q = r.begin(); q < r.end(); ++q) {
            const Eigen::Vector3d& x = points[queries[q]];
            found.clear();
            tree.radiusSearch(x.data(), r2, found, nanoflann::SearchParams(32, 0.0f, false));
            if (found.size() < static_cast<std::size_t>(cfg.min_neighbours)) continue;
            Eigen::Vector3d mu = Eigen::Vector3d::Zero();
            for (const auto& f : found) mu += points[f.first];
            mu /= static_cast<double>(found.size());
            Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
            for (const auto& f : found) {
              const Eigen::Vector3d d = points[f.first] - mu;
              C.noalias() += d * d.transpose();
            }
            C /= static_cast<double>(found.size());
            const double det = (2.0 * std::numbers::pi * std::numbers::e * C).determinant();
            if (!(det > 0.0)) continue;
            a.entropy += 0.5 * std::log(det);
            a.plane_variance +=
                Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C, Eigen::EigenvaluesOnly)
                    .eigenvalues()(0);
            ++a.n;
          }
          return a;
        },
        [](Acc a, const Acc& b) {
          a.entropy += b.entropy;
          a.plane_variance += b.plane_variance;
          a.n += b.n;
          return a;
        });
  });
  out.points_evaluated = acc.n;
  if (acc.n) {
    out.mean_map_entropy = acc.entropy / static_cast<double>(acc.n);
    out.mean_plane_variance = acc.plane_variance / static_cast<double>(acc.n);
  }
  return out;
}

}  // namespace ndtkit::eval
