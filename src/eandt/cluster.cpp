// SPDX-License-Identifier: BSD-3-Clause
// Hand-written: PCL's EuclideanClusterExtraction needs a kd-tree radius search per point and
// copies the cloud into PCL types; on the 10 cm voxel means of a map a grid union-find is exact
// and several times faster. No packaged library offers weighted k-means++.
#include "ndtkit/eandt/cluster.hpp"

#include <tsl/robin_map.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>

#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::eandt {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

/// Elements sorted by grid cell, with each cell's range.
struct Grid {
  std::vector<std::uint32_t> order;
  std::vector<std::uint64_t> cell_keys;                         // per cell
  std::vector<std::pair<std::uint32_t, std::uint32_t>> ranges;  // per cell, into order
};

Grid make_grid(std::span<const Eigen::Vector3d> pos, double cell) {
  Grid g;
  const double inv = 1.0 / cell;
  std::vector<std::uint64_t> key(pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) key[i] = pack_voxel(voxel_coord(pos[i], inv));
  g.order.resize(pos.size());
  std::iota(g.order.begin(), g.order.end(), 0u);
  std::stable_sort(g.order.begin(), g.order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  for (std::uint32_t i = 0; i < g.order.size();) {
    std::uint32_t j = i;
    while (j < g.order.size() && key[g.order[j]] == key[g.order[i]]) ++j;
    g.cell_keys.push_back(key[g.order[i]]);
    g.ranges.emplace_back(i, j);
    i = j;
  }
  return g;
}

}  // namespace

Clusters euclidean_clusters(std::span<const Eigen::Vector3d> pos,
                            std::span<const std::uint32_t> weights, double distance_m,
                            std::uint64_t min_weight) {
  Clusters out;
  out.id.assign(pos.size(), -1);
  if (pos.empty()) return out;
  const double cell = distance_m / std::sqrt(3.0);
  const Grid g = make_grid(pos, cell);
  // Union-find over cells: every pair inside one cell is within distance_m.
  UnionFind uf(g.cell_keys.size());
  const double d2 = distance_m * distance_m;
  constexpr int reach = 2;  // ceil(sqrt(3)): cells farther apart cannot hold a joined pair
  // Each unordered pair of cells once, the later one in key order (keys sort by z, then y, then
  // x): rows (dy, dz) after (0, 0), each a run of keys dx = -2..2, plus dx = 1..2 in row (0, 0).
  // Cells sort by key, so each row's first candidate only moves forward as c does: a sweep with
  // one cursor per row instead of a hash lookup per neighbour.
  struct Row {
    int dy, dz, dx_min;
    std::size_t cursor = 0;
  };
  std::vector<Row> rows;
  for (int dz = 0; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      if (dz > 0 || dy >= 0) rows.push_back({dy, dz, dz == 0 && dy == 0 ? 1 : -reach});
  const std::size_t cells = g.cell_keys.size();
  for (std::uint32_t c = 0; c < cells; ++c) {
    const VoxelCoord vc = unpack_voxel(g.cell_keys[c]);
    for (Row& r : rows) {
      const std::uint64_t lo = pack_voxel(vc + VoxelCoord(r.dx_min, r.dy, r.dz));
      const std::uint64_t hi = pack_voxel(vc + VoxelCoord(reach, r.dy, r.dz));
      if (hi < lo) continue;  // the row wraps the key range (coordinates at the grid's edge)
      if (r.cursor > 0 && g.cell_keys[r.cursor - 1] >= lo) {  // not monotone there: search
        r.cursor = static_cast<std::size_t>(
            std::lower_bound(g.cell_keys.begin(), g.cell_keys.end(), lo) - g.cell_keys.begin());
      }
      while (r.cursor < cells && g.cell_keys[r.cursor] < lo) ++r.cursor;
      for (std::size_t o = r.cursor; o < cells && g.cell_keys[o] <= hi; ++o) {
        const VoxelCoord d = unpack_voxel(g.cell_keys[o]) - vc;
        // (+-2, +-2, +-2): the two boxes are a full distance_m apart.
        if (std::abs(d.x()) == reach && std::abs(d.y()) == reach && std::abs(d.z()) == reach)
          continue;
        if (uf.find(static_cast<int>(c)) == uf.find(static_cast<int>(o))) continue;
        bool joined = false;
        for (std::uint32_t a = g.ranges[c].first; a < g.ranges[c].second && !joined; ++a) {
          for (std::uint32_t b = g.ranges[o].first; b < g.ranges[o].second; ++b) {
            if ((pos[g.order[a]] - pos[g.order[b]]).squaredNorm() <= d2) {
              joined = true;
              break;
            }
          }
        }
        if (joined) uf.unite(static_cast<int>(c), static_cast<int>(o));
      }
    }
  }
  std::vector<std::uint32_t> cell_of(pos.size());
  for (std::uint32_t c = 0; c < g.ranges.size(); ++c)
    for (std::uint32_t a = g.ranges[c].first; a < g.ranges[c].second; ++a) cell_of[g.order[a]] = c;
  std::vector<std::uint64_t> root_weight(g.cell_keys.size(), 0);
  for (std::size_t i = 0; i < pos.size(); ++i) {
    root_weight[uf.find(static_cast<int>(cell_of[i]))] += weights.empty() ? 1 : weights[i];
  }
  std::vector<int> label(g.cell_keys.size(), -1);
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const int r = uf.find(static_cast<int>(cell_of[i]));
    if (root_weight[r] < min_weight) continue;
    if (label[r] < 0) label[r] = out.count++;
    out.id[i] = label[r];
  }
  return out;
}

namespace {

/// Nearest centre of p (exact; see kmeans_pp). Centres sorted by grid cell, one hash lookup per
/// visited cell.
class CentreIndex {
 public:
  CentreIndex(const std::vector<Eigen::Vector3d>& centres, double grid_m)
      : centres_(centres), inv_(1.0 / grid_m), grid2_(grid_m * grid_m) {
    std::vector<std::uint64_t> key(centres.size());
    order_.resize(centres.size());
    for (std::uint32_t i = 0; i < centres.size(); ++i) {
      key[i] = pack_voxel(voxel_coord(centres[i], inv_));
      order_[i] = i;
    }
    std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
      return key[a] < key[b] || (key[a] == key[b] && a < b);
    });
    for (std::uint32_t i = 0; i < order_.size();) {
      std::uint32_t j = i;
      while (j < order_.size() && key[order_[j]] == key[order_[i]]) ++j;
      cells_.emplace(key[order_[i]], (static_cast<std::uint64_t>(i) << 32) | j);
      i = j;
    }
  }
  /// Centres in the 3x3x3 grid cells around grid cell c, appended to `out`.
  void candidates(const VoxelCoord& c, std::vector<std::uint32_t>& out) const {
    out.clear();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(pack_voxel(c + VoxelCoord(dx, dy, dz)));
          if (it == cells_.end()) continue;
          const auto b = static_cast<std::uint32_t>(it->second >> 32);
          const auto e = static_cast<std::uint32_t>(it->second);
          out.insert(out.end(), order_.begin() + b, order_.begin() + e);
        }
  }
  /// Nearest centre of p among `cand` (the candidates of p's grid cell), else among all.
  int nearest(const Eigen::Vector3d& p, const std::vector<std::uint32_t>& cand) const {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (const std::uint32_t i : cand) consider(p, i, best, best_d2);
    if (best_d2 <= grid2_) return best;  // anything outside the 3x3x3 block is farther
    for (std::uint32_t i = 0; i < centres_.size(); ++i) consider(p, i, best, best_d2);
    return best;
  }
  double inv() const { return inv_; }

 private:
  void consider(const Eigen::Vector3d& p, std::uint32_t i, int& best, double& best_d2) const {
    const double d2 = (p - centres_[i]).squaredNorm();
    if (d2 < best_d2 || (d2 == best_d2 && static_cast<int>(i) < best)) {
      best_d2 = d2;
      best = static_cast<int>(i);
    }
  }
  const std::vector<Eigen::Vector3d>& centres_;
  double inv_, grid2_;
  std::vector<std::uint32_t> order_;
  tsl::robin_map<std::uint64_t, std::uint64_t, VoxelKeyHash> cells_;  // key -> begin<<32 | end
};

}  // namespace

KMeans kmeans_pp(std::span<const Eigen::Vector3d> pos, std::span<const double> w, int k,
                 int iterations, double grid_m, std::mt19937_64& rng) {
  KMeans out;
  const std::size_t n = pos.size();
  out.assignment.assign(n, 0);
  if (n == 0) return out;
  k = std::clamp(k, 1, static_cast<int>(n));
  const auto weight = [&](std::size_t i) { return w.empty() ? 1.0 : w[i]; };
  // k-means++ seeding: each new centre drawn with probability ~ weight * D^2, over a fixed
  // stride subsample of at most max(2000, 20 k) elements (the Lloyd iterations use all of them).
  const std::size_t m = std::min(n, std::max<std::size_t>(2000, 20 * static_cast<std::size_t>(k)));
  std::vector<std::size_t> seed_idx(m);
  for (std::size_t j = 0; j < m; ++j) seed_idx[j] = j * n / m;
  std::vector<double> d2(m, std::numeric_limits<double>::infinity());
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::size_t first = 0;
  {
    double total = 0.0;
    for (std::size_t j = 0; j < m; ++j) total += weight(seed_idx[j]);
    double r = uni(rng) * total;
    for (; first + 1 < m && (r -= weight(seed_idx[first])) > 0.0; ++first) {
    }
  }
  out.centres.push_back(pos[seed_idx[first]]);
  for (int c = 1; c < k; ++c) {
    double total = 0.0;
    const Eigen::Vector3d& last = out.centres.back();
    for (std::size_t j = 0; j < m; ++j) {
      d2[j] = std::min(d2[j], (pos[seed_idx[j]] - last).squaredNorm());
      total += weight(seed_idx[j]) * d2[j];
    }
    if (!(total > 0.0)) break;  // fewer distinct positions than k
    double r = uni(rng) * total;
    std::size_t pick = 0;
    for (; pick + 1 < m && (r -= weight(seed_idx[pick]) * d2[pick]) > 0.0; ++pick) {
    }
    out.centres.push_back(pos[seed_idx[pick]]);
  }
  // Lloyd iterations. Elements are visited grouped by grid cell so that each cell's candidate
  // centres are gathered once per iteration.
  const double inv_grid = 1.0 / grid_m;
  std::vector<std::uint64_t> cell_key(n);
  std::vector<std::uint32_t> by_cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell_key[i] = pack_voxel(voxel_coord(pos[i], inv_grid));
    by_cell[i] = static_cast<std::uint32_t>(i);
  }
  std::sort(by_cell.begin(), by_cell.end(), [&](std::uint32_t a, std::uint32_t b) {
    return cell_key[a] < cell_key[b] || (cell_key[a] == cell_key[b] && a < b);
  });
  std::vector<std::uint32_t> cand;
  for (int it = 0; it <= iterations; ++it) {
    const CentreIndex index(out.centres, grid_m);
    std::size_t changed = 0;
    for (std::size_t g = 0; g < n;) {
      std::size_t h = g;
      while (h < n && cell_key[by_cell[h]] == cell_key[by_cell[g]]) ++h;
      index.candidates(unpack_voxel(cell_key[by_cell[g]]), cand);
      for (std::size_t q = g; q < h; ++q) {
        const std::uint32_t i = by_cell[q];
        const int a = index.nearest(pos[i], cand);
        changed += a != out.assignment[i];
        out.assignment[i] = a;
      }
      g = h;
    }
    // Converged when (almost) nothing moves: fewer than 1 in 1000 elements changed cell.
    if (it > 0 && changed * 1000 < n) break;
    if (it == iterations) break;
    std::vector<Eigen::Vector3d> sum(out.centres.size(), Eigen::Vector3d::Zero());
    std::vector<double> ws(out.centres.size(), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      sum[out.assignment[i]] += weight(i) * pos[i];
      ws[out.assignment[i]] += weight(i);
    }
    for (std::size_t c = 0; c < out.centres.size(); ++c) {
      if (ws[c] > 0.0) out.centres[c] = sum[c] / ws[c];
    }
  }
  return out;
}

}  // namespace ndtkit::eandt
