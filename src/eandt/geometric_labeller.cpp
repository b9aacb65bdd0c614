// SPDX-License-Identifier: BSD-3-Clause
// Hand-written: no packaged library labels lidar maps without a learned model.
#include "ndtkit/eandt/geometric_labeller.hpp"

#include <tsl/robin_map.h>
#include <tsl/robin_set.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/eandt/cluster.hpp"
#include "ndtkit/eandt/primitives.hpp"

namespace ndtkit::eandt {
namespace {

std::uint64_t key2(const Eigen::Vector3d& p, double inv) {
  return pack_voxel(
      {static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)), 0});
}

/// Ground flags: per tile, a RANSAC plane through the lowest voxel of every column.
std::vector<std::uint8_t> ground_flags(std::span<const Eigen::Vector3d> pos,
                                       const GeometricLabellerConfig& cfg) {
  const double inv_col = 1.0 / cfg.column_m;
  const double inv_tile = 1.0 / cfg.tile_m;
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> lowest;  // column -> voxel
  for (std::uint32_t i = 0; i < pos.size(); ++i) {
    const auto [it, ins] = lowest.try_emplace(key2(pos[i], inv_col), i);
    if (!ins && pos[i].z() < pos[it->second].z()) it.value() = i;
  }
  tsl::robin_map<std::uint64_t, std::vector<std::uint32_t>, VoxelKeyHash> tiles;
  for (const auto& [col, i] : lowest) tiles[key2(pos[i], inv_tile)].push_back(i);
  tsl::robin_map<std::uint64_t, Plane, VoxelKeyHash> planes;
  const double min_nz = std::cos(cfg.ground_max_slope_deg * std::numbers::pi / 180.0);
  PlaneParams pp;
  pp.distance_m = 0.15;
  pp.min_points = 5;
  pp.iterations = 100;
  pp.update_derived();
  for (const auto& [tile, unsorted] : tiles) {
    std::vector<std::uint32_t> members = unsorted;
    std::sort(members.begin(), members.end());  // deterministic regardless of hash order
    InstancePoints inst;
    for (const auto i : members) {
      inst.pos.push_back(pos[i]);
      inst.weight.push_back(1);
      inst.normal.emplace_back(Eigen::Vector3d::Zero());
    }
    std::vector<std::uint32_t> all(members.size());
    for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
    std::mt19937_64 rng(tile);
    // The largest near-horizontal plane among the first few extracted.
    const auto fits = extract_planes(inst, all, pp, rng, nullptr);
    for (const auto& f : fits) {
      if (std::abs(f.plane.normal.z()) >= min_nz) {
        planes.emplace(tile, f.plane);
        break;
      }
    }
  }
  std::vector<std::uint8_t> ground(pos.size(), 0);
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const auto it = planes.find(key2(pos[i], inv_tile));
    if (it == planes.end()) continue;
    const Plane& pl = it->second;
    const double z_plane =
        -(pl.normal.x() * pos[i].x() + pl.normal.y() * pos[i].y() + pl.d) / pl.normal.z();
    ground[i] = std::abs(pos[i].z() - z_plane) < cfg.ground_threshold_m;
  }
  return ground;
}

/// Horizontal shape of weighted points: weighted mean and 4 sigma of the wider principal axis.
struct Footprint {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double width = 0.0;
};
Footprint footprint(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> w,
                    std::span<const std::uint32_t> members) {
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sq = Eigen::Matrix2d::Zero();
  double ws = 0.0;
  for (const auto k : members) {
    const Eigen::Vector2d xy = pos[k].head<2>();
    s += w[k] * xy;
    sq += w[k] * xy * xy.transpose();
    ws += w[k];
  }
  Footprint f;
  f.mean = s / ws;
  const Eigen::Matrix2d cov = sq / ws - f.mean * f.mean.transpose();
  f.width = 4.0 * std::sqrt(std::max(0.0, cov.eigenvalues().real().maxCoeff()));
  return f;
}

/// The poles inside a cluster that is not one as a whole: a trunk under its canopy, a pole
/// against a hedge. The cluster is cut into horizontal slices of slice_m; in each slice its
/// voxels form blobs (Euclidean, pole_cluster_m, in x and y); blobs no wider than
/// pole_max_width_m chain with those of the slice above whose centres lie within pole_cluster_m;
/// a chain at least pole_min_height_m tall is a pole (a vertical linear structure), and the rest
/// of the cluster (the canopy) is left alone.
void mark_pole_runs(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> w,
                    const std::vector<std::uint32_t>& members, const GeometricLabellerConfig& cfg,
                    std::vector<std::uint8_t>& pole) {
  std::map<int, std::vector<std::uint32_t>> slices;  // ordered by height
  for (const auto k : members) {
    slices[static_cast<int>(std::floor(pos[k].z() / cfg.pole_slice_m))].push_back(k);
  }
  struct Blob {
    int slice;
    Footprint f;
    std::vector<std::uint32_t> members;
  };
  std::vector<Blob> blobs;
  for (const auto& [slice, ks] : slices) {
    std::vector<Eigen::Vector3d> flat(ks.size());
    std::vector<std::uint32_t> fw(ks.size());
    for (std::size_t i = 0; i < ks.size(); ++i) {
      flat[i] = {pos[ks[i]].x(), pos[ks[i]].y(), 0.0};
      fw[i] = w[ks[i]];
    }
    const Clusters c = euclidean_clusters(flat, fw, cfg.pole_cluster_m, 1);
    std::vector<std::vector<std::uint32_t>> parts(static_cast<std::size_t>(c.count));
    for (std::size_t i = 0; i < ks.size(); ++i) {
      if (c.id[i] >= 0) parts[static_cast<std::size_t>(c.id[i])].push_back(ks[i]);
    }
    for (auto& part : parts) {
      const Footprint f = footprint(pos, w, part);
      if (f.width <= cfg.pole_max_width_m) blobs.push_back({slice, f, std::move(part)});
    }
  }
  // Union-find over the blobs (sorted by slice): a blob joins each blob of the slice above whose
  // centre lies within pole_cluster_m of its own.
  std::vector<std::size_t> parent(blobs.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  const auto root = [&](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (std::size_t a = 0; a < blobs.size(); ++a) {
    for (std::size_t b = a + 1; b < blobs.size() && blobs[b].slice <= blobs[a].slice + 1; ++b) {
      if (blobs[b].slice == blobs[a].slice + 1 &&
          (blobs[b].f.mean - blobs[a].f.mean).norm() <= cfg.pole_cluster_m) {
        parent[root(b)] = root(a);
      }
    }
  }
  std::map<std::size_t, std::pair<double, double>> extent;  // chain root -> (z min, z max)
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    auto [it, ins] = extent.try_emplace(root(i), 1e300, -1e300);
    for (const auto k : blobs[i].members) {
      it->second.first = std::min(it->second.first, pos[k].z());
      it->second.second = std::max(it->second.second, pos[k].z());
    }
  }
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    const auto& [lo, hi] = extent.at(root(i));
    if (hi - lo < cfg.pole_min_height_m) continue;
    for (const auto k : blobs[i].members) pole[k] = 1;
  }
}

}  // namespace

std::vector<std::uint16_t> label_geometric(std::span<const map::CellStats> stats,
                                           const GeometricLabellerConfig& cfg) {
  const std::size_t n = stats.size();
  std::vector<Eigen::Vector3d> pos(n);
  std::vector<std::uint32_t> w(n);
  for (std::size_t i = 0; i < n; ++i) {
    pos[i] = stats[i].mean;
    w[i] = stats[i].count;
  }
  std::vector<std::uint16_t> cls(n, kGeoScattered);
  const std::vector<std::uint8_t> ground = ground_flags(pos, cfg);
  std::vector<std::uint32_t> rest;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (ground[i]) {
      cls[i] = kGeoGround;
    } else {
      rest.push_back(i);
    }
  }
  // Poles and trunks: thin, tall, vertical clusters of the non-ground voxels.
  std::vector<Eigen::Vector3d> rp(rest.size());
  std::vector<std::uint32_t> rw(rest.size());
  for (std::size_t k = 0; k < rest.size(); ++k) {
    rp[k] = pos[rest[k]];
    rw[k] = w[rest[k]];
  }
  const Clusters cl = euclidean_clusters(rp, rw, cfg.pole_cluster_m, 1);
  std::vector<std::vector<std::uint32_t>> members(static_cast<std::size_t>(cl.count));
  for (std::uint32_t k = 0; k < rest.size(); ++k) {
    if (cl.id[k] >= 0) members[static_cast<std::size_t>(cl.id[k])].push_back(k);
  }
  std::vector<std::uint8_t> pole(rest.size(), 0);
  for (const auto& m : members) {
    if (m.size() < 5) continue;
    double zmin = 1e300, zmax = -1e300;
    for (const auto k : m) {
      zmin = std::min(zmin, rp[k].z());
      zmax = std::max(zmax, rp[k].z());
    }
    if (zmax - zmin < cfg.pole_min_height_m) continue;
    if (footprint(rp, rw, m).width <= cfg.pole_max_width_m) {
      for (const auto k : m) pole[k] = 1;
    } else if (cfg.pole_slice_m > 0.0) {
      mark_pole_runs(rp, rw, m, cfg, pole);
    }
  }
  // Planar versus scattered: the shape of the points in the feature cell around each voxel.
  const double inv_f = 1.0 / cfg.feature_cell_m;
  tsl::robin_map<std::uint64_t, map::CellStats, VoxelKeyHash> feature;
  for (std::size_t k = 0; k < rest.size(); ++k) {
    if (!pole[k]) feature[pack_voxel(voxel_coord(rp[k], inv_f))].merge(stats[rest[k]]);
  }
  // One decision per feature cell (its voxels share it): the keys of the planar ones.
  tsl::robin_set<std::uint64_t, VoxelKeyHash> planar;
  for (const auto& [key, f] : feature) {
    if (f.count < 5) continue;
    const Eigen::Vector3d ev =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(f.covariance(), Eigen::EigenvaluesOnly)
            .eigenvalues();
    if (ev(0) < cfg.planar_ratio * ev(1)) planar.insert(key);
  }
  for (std::size_t k = 0; k < rest.size(); ++k) {
    if (pole[k]) {
      cls[rest[k]] = kGeoPole;
      continue;
    }
    if (planar.contains(pack_voxel(voxel_coord(rp[k], inv_f)))) cls[rest[k]] = kGeoPlanar;
  }
  return cls;
}

}  // namespace ndtkit::eandt
