// SPDX-License-Identifier: BSD-3-Clause
// Hand-written: PCL has only the fixed-radius outlier removal, whose radius cannot follow the
// range. A grid of the largest radius answers the exact queries the shortcut leaves (most of
// them in column-major scans, whose stored neighbours are other beams); a k-d tree (nanoflann)
// cost 5x more here, its build dominating.
#include "ndtkit/filters/weather.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>
#include <tsl/robin_map.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::filters {
namespace {

/// Near points grouped by grid cell (a counting sort through the cell table, stable: storage
/// order within a cell). A query finds its own cell without a lookup and hashes only the others.
class Grid {
 public:
  Grid(const std::vector<Eigen::Vector3f>& pts, float cell) : inv_(1.0f / cell) {
    const std::size_t n = pts.size();
    cell_of_.resize(n);
    std::vector<std::uint32_t> count;
    cells_.reserve(n / 2 + 1);
    for (std::size_t i = 0; i < n; ++i) {
      const auto [it, inserted] =
          cells_.try_emplace(pack_voxel(voxel_coord(pts[i].cast<double>(), inv_)),
                             static_cast<std::uint32_t>(count.size()));
      if (inserted) count.push_back(0);
      cell_of_[i] = it->second;
      ++count[it->second];
    }
    start_.resize(count.size() + 1);
    start_[0] = 0;
    for (std::size_t c = 0; c < count.size(); ++c) start_[c + 1] = start_[c] + count[c];
    std::copy(start_.begin(), start_.end() - 1, count.begin());  // next free slot per cell
    pts_.resize(n);
    for (std::size_t i = 0; i < n; ++i) pts_[count[cell_of_[i]]++] = pts[i];
  }
  /// Number of points within `radius` of point `k` (at `p`), counting up to `enough`. Only the
  /// cells that the sphere's bounding box touches are visited, the point's own cell first (most
  /// neighbours are there, and counting stops at `enough`): the count, and so the decision, is
  /// exact.
  int count_within(std::size_t k, const Eigen::Vector3f& p, float radius, int enough) const {
    const float r2 = radius * radius;
    int n = 0;
    const auto scan = [&](std::uint32_t cell) {
      for (std::uint32_t i = start_[cell], e = start_[cell + 1]; i < e; ++i) {
        if ((pts_[i] - p).squaredNorm() < r2 && ++n >= enough) return true;
      }
      return false;
    };
    const std::uint32_t home = cell_of_[k];
    if (scan(home)) return n;
    const Eigen::Vector3d pd = p.cast<double>();
    const double reach = radius * (1.0 + 1e-6) + 1e-6;  // float distances round
    const VoxelCoord lo = voxel_coord(Eigen::Vector3d(pd.array() - reach), inv_);
    const VoxelCoord hi = voxel_coord(Eigen::Vector3d(pd.array() + reach), inv_);
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z) {
          const auto it = cells_.find(pack_voxel(VoxelCoord(x, y, z)));
          if (it != cells_.end() && it->second != home && scan(it->second)) return n;
        }
    return n;
  }

 private:
  float inv_;
  std::vector<Eigen::Vector3f> pts_;    ///< grouped by cell
  std::vector<std::uint32_t> start_;    ///< cell c holds pts_[start_[c], start_[c + 1])
  std::vector<std::uint32_t> cell_of_;  ///< the cell of input point k
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> cells_;  ///< key -> c
};

}  // namespace

void DrorConfig::validate() const {
  if (!(azimuth_resolution_deg > 0.0)) throw ConfigError("azimuth_resolution_deg: must be > 0");
  if (!(radius_multiplier > 0.0)) throw ConfigError("radius_multiplier: must be > 0");
  if (!(min_radius_m > 0.0)) throw ConfigError("min_radius_m: must be > 0");
  if (min_neighbours < 1) throw ConfigError("min_neighbours: must be >= 1");
  if (!(max_range_m > 0.0)) throw ConfigError("max_range_m: must be > 0");
}

std::vector<std::uint8_t> dror_keep(const PointCloud& scan, const DrorConfig& cfg,
                                    DrorReport* report, int num_threads) {
  cfg.validate();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::uint8_t> keep(scan.size(), 1);
  // The grid holds the near points only: far ones are kept and cannot be neighbours of near
  // ones beyond a radius.
  const double alpha = cfg.azimuth_resolution_deg * std::numbers::pi / 180.0;
  const auto radius_at = [&](double range) {
    return static_cast<float>(std::max(cfg.min_radius_m, cfg.radius_multiplier * range * alpha));
  };
  std::vector<Eigen::Vector3f> near;
  std::vector<std::uint32_t> near_index;
  std::vector<float> near_range;  // |p|, m
  const float max_r = static_cast<float>(cfg.max_range_m);
  const float margin = max_r + 1.01f * radius_at(cfg.max_range_m);  // the farthest neighbours
  near.reserve(scan.size());
  near_index.reserve(scan.size());
  near_range.reserve(scan.size());
  for (std::uint32_t i = 0; i < scan.size(); ++i) {
    if (!scan.xyz[i].allFinite()) {
      keep[i] = 0;
      continue;
    }
    const float r2 = scan.xyz[i].squaredNorm();
    if (r2 < margin * margin) {
      near.push_back(scan.xyz[i]);
      near_index.push_back(i);
      near_range.push_back(std::sqrt(r2));
    }
  }
  struct Counts {
    std::size_t tested = 0, removed = 0, exact = 0;
  };
  Counts total;
  if (!near.empty()) {
    const Grid grid(near, radius_at(cfg.max_range_m));
    // Each point's test reads the grid only: the decisions are the same for any thread count.
    const auto test = [&](const tbb::blocked_range<std::size_t>& range, Counts acc) {
      for (std::size_t k = range.begin(); k != range.end(); ++k) {
        const float r = near_range[k];
        if (r >= max_r) continue;
        ++acc.tested;
        const float radius = radius_at(r);
        // Shortcut, exact for keeping: points stored next to each other are neighbouring beams
        // or firings; enough of them within the radius already prove that DROR keeps the point.
        int quick = 0;
        for (const std::ptrdiff_t d : {-2, -1, 1, 2}) {
          const std::ptrdiff_t j = static_cast<std::ptrdiff_t>(k) + d;
          if (j >= 0 && j < static_cast<std::ptrdiff_t>(near.size()) &&
              (near[static_cast<std::size_t>(j)] - near[k]).squaredNorm() < radius * radius) {
            ++quick;
          }
        }
        if (quick >= cfg.min_neighbours) continue;
        ++acc.exact;
        const int enough = cfg.min_neighbours + 1;  // the point finds itself
        if (grid.count_within(k, near[k], radius, enough) < enough) {
          keep[near_index[k]] = 0;
          ++acc.removed;
        }
      }
      return acc;
    };
    const auto sum = [](Counts a, const Counts& b) {
      a.tested += b.tested;
      a.removed += b.removed;
      a.exact += b.exact;
      return a;
    };
    tbb::task_arena arena(std::max(1, num_threads));
    total = arena.execute([&] {
      return tbb::parallel_reduce(tbb::blocked_range<std::size_t>(0, near.size(), 4096), Counts{},
                                  test, sum);
    });
  }
  DrorReport rep;
  rep.tested = total.tested;
  rep.removed = total.removed;
  rep.exact_queries = total.exact;
  rep.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return keep;
}

PointCloud dror_filter(const PointCloud& scan, const DrorConfig& cfg, DrorReport* report,
                       int num_threads) {
  return select(scan, dror_keep(scan, cfg, report, num_threads));
}

}  // namespace ndtkit::filters
