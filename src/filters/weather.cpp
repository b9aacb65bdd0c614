// SPDX-License-Identifier: BSD-3-Clause
// Hand-written: PCL has only the fixed-radius outlier removal, whose radius cannot follow the
// range. A grid of the largest radius answers the few exact queries the shortcut leaves; a k-d
// tree (nanoflann) cost 5x more here, its build dominating.
#include "ndtkit/filters/weather.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <numbers>

#include <tsl/robin_map.h>

#include <algorithm>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::filters {
namespace {

/// Near points sorted by grid cell, one hash lookup per visited cell.
class Grid {
 public:
  Grid(const std::vector<Eigen::Vector3f>& pts, float cell) : pts_(pts), inv_(1.0f / cell) {
    std::vector<std::uint64_t> key(pts.size());
    order_.resize(pts.size());
    for (std::uint32_t i = 0; i < pts.size(); ++i) {
      key[i] = pack_voxel(voxel_coord(pts[i].cast<double>(), inv_));
      order_[i] = i;
    }
    std::sort(order_.begin(), order_.end(),
              [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
    for (std::uint32_t i = 0; i < order_.size();) {
      std::uint32_t j = i;
      while (j < order_.size() && key[order_[j]] == key[order_[i]]) ++j;
      cells_.emplace(key[order_[i]], (static_cast<std::uint64_t>(i) << 32) | j);
      i = j;
    }
  }
  /// Number of points within `radius` of p, counting up to `enough`.
  int count_within(const Eigen::Vector3f& p, float radius, int enough) const {
    const VoxelCoord c = voxel_coord(p.cast<double>(), inv_);
    const float r2 = radius * radius;
    const int reach = static_cast<int>(std::ceil(radius * inv_));
    int n = 0;
    // Nearest cells first: most neighbours are there, and counting stops at `enough`.
    for (int ring = 0; ring <= reach; ++ring) {
      for (int dx = -ring; dx <= ring; ++dx)
        for (int dy = -ring; dy <= ring; ++dy)
          for (int dz = -ring; dz <= ring; ++dz) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != ring) continue;
            const auto it = cells_.find(pack_voxel(c + VoxelCoord(dx, dy, dz)));
            if (it == cells_.end()) continue;
            const auto b = static_cast<std::uint32_t>(it->second >> 32);
            const auto e = static_cast<std::uint32_t>(it->second);
            for (std::uint32_t k = b; k < e; ++k) {
              if ((pts_[order_[k]] - p).squaredNorm() < r2 && ++n >= enough) return n;
            }
          }
    }
    return n;
  }

 private:
  const std::vector<Eigen::Vector3f>& pts_;
  float inv_;
  std::vector<std::uint32_t> order_;
  tsl::robin_map<std::uint64_t, std::uint64_t, VoxelKeyHash> cells_;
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
                                    DrorReport* report) {
  cfg.validate();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::uint8_t> keep(scan.size(), 1);
  // The tree holds the near points only: far ones are kept and cannot be neighbours of near
  // ones beyond a radius.
  std::vector<Eigen::Vector3f> near;
  std::vector<std::uint32_t> near_index;
  const float max_r = static_cast<float>(cfg.max_range_m);
  const float margin = max_r + 1.0f;
  for (std::uint32_t i = 0; i < scan.size(); ++i) {
    if (!scan.xyz[i].allFinite()) {
      keep[i] = 0;
      continue;
    }
    if (scan.xyz[i].norm() < margin) {
      near.push_back(scan.xyz[i]);
      near_index.push_back(i);
    }
  }
  DrorReport rep;
  const double alpha = cfg.azimuth_resolution_deg * std::numbers::pi / 180.0;
  const auto radius_at = [&](double range) {
    return static_cast<float>(std::max(cfg.min_radius_m, cfg.radius_multiplier * range * alpha));
  };
  if (!near.empty()) {
    const Grid grid(near, radius_at(cfg.max_range_m));
    for (std::size_t k = 0; k < near.size(); ++k) {
      const float range = near[k].norm();
      if (range >= max_r) continue;
      ++rep.tested;
      const float radius = radius_at(range);
      // Shortcut, exact for keeping: points stored next to each other are neighbouring beams or
      // firings; enough of them within the radius already prove that DROR keeps the point.
      int quick = 0;
      for (const std::ptrdiff_t d : {-2, -1, 1, 2}) {
        const std::ptrdiff_t j = static_cast<std::ptrdiff_t>(k) + d;
        if (j >= 0 && j < static_cast<std::ptrdiff_t>(near.size()) &&
            (near[static_cast<std::size_t>(j)] - near[k]).squaredNorm() < radius * radius) {
          ++quick;
        }
      }
      if (quick >= cfg.min_neighbours) continue;
      ++rep.exact_queries;
      const int enough = cfg.min_neighbours + 1;  // the point finds itself
      if (grid.count_within(near[k], radius, enough) < enough) {
        keep[near_index[k]] = 0;
        ++rep.removed;
      }
    }
  }
  rep.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return keep;
}

PointCloud dror_filter(const PointCloud& scan, const DrorConfig& cfg, DrorReport* report) {
  return select(scan, dror_keep(scan, cfg, report));
}

}  // namespace ndtkit::filters
