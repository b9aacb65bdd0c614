// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/ndtom/occupancy_map.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/ndtom/sensor_model.hpp"
#include "ndtkit/ndtom/traversal.hpp"

namespace ndtkit::ndtom {
namespace {

int rank_below(std::uint64_t mask, int i) {
  return __builtin_popcountll(mask & ((std::uint64_t{1} << i) - 1));
}

}  // namespace

map::CellStats NdtOmMap::cell_stats(const ScanCell& c, double res) {
  map::CellStats s;
  s.count = c.n;
  const Eigen::Vector3d local_mean = c.s1 / c.n;
  s.mean = c.coord.cast<double>() * res + local_mean;
  s.scatter = c.s2 - c.n * local_mean * local_mean.transpose();
  return s;
}

void NdtOmConfig::validate() const {
  const auto bad = [](const char* field, const std::string& why) {
    throw ConfigError(fmt::format("ndtom.{}: {}", field, why));
  };
  if (!(resolution_m > 0.0)) bad("resolution_m", "must be > 0");
  if (!(max_points >= 2.0)) bad("max_points", "must be >= 2");
  if (!(clamp_logodds > 0.0)) bad("clamp_logodds", "must be > 0");
  if (!(p_hit > 0.5 && p_hit < 1.0)) bad("p_hit", "must be in (0.5, 1)");
  if (!(beta > 0.0 && beta < 0.5)) bad("beta", "must be in (0, 0.5)");
  if (!(eta > 0.0 && eta <= 0.5)) bad("eta", "must be in (0, 0.5]");
  if (!(sensor_sigma_m > 0.0)) bad("sensor_sigma_m", "must be > 0");
  if (!(max_range_m >= 0.0)) bad("max_range_m", "must be >= 0");
  if (!(end_guard_m >= 0.0)) bad("end_guard_m", "must be >= 0");
  if (!(reset_logodds < clamp_logodds)) bad("reset_logodds", "must be below clamp_logodds");
}

NdtOmMap::NdtOmMap(NdtOmConfig config) : config_(config) {
  config_.validate();
  clear_cache();
  inv_res_ = 1.0 / config_.resolution_m;
  l_hit_ = logit(config_.p_hit);
  l_free_ = logit(config_.beta);
  clamp_min_ = static_cast<float>(-config_.clamp_logodds);
}

void NdtOmMap::clear_cache() { cache_.assign(kCacheSize, {~std::uint64_t{0}, 0}); }

std::uint32_t NdtOmMap::lookup(std::uint64_t key) {
  auto& slot = cache_[VoxelKeyHash{}(key) & (kCacheSize - 1)];
  if (slot.first == key) return slot.second;
  const auto [it, inserted] = index_.try_emplace(key, static_cast<std::uint32_t>(blocks_.size()));
  if (inserted) {
    blocks_.emplace_back();
    block_keys_.push_back(key);
  }
  slot = {key, it->second};
  return it->second;
}

NdtOmMap::Block& NdtOmMap::block_at(const VoxelCoord& bc) { return blocks_[block_index(bc)]; }

void NdtOmMap::begin_dense_blocks(const Eigen::Vector3d& origin) {
  // The box of the sensor, the scan's end cells and its clipped far returns, in blocks.
  VoxelCoord lo_voxel = voxel_coord(origin, inv_res_), hi_voxel = lo_voxel;
  for (const ScanCell& c : scratch_.cells) {
    lo_voxel = lo_voxel.cwiseMin(c.coord);
    hi_voxel = hi_voxel.cwiseMax(c.coord);
  }
  for (const Eigen::Vector3d& z : scratch_.far_ends) {
    const VoxelCoord c = voxel_coord(z, inv_res_);
    if (!voxel_in_range(c)) continue;
    lo_voxel = lo_voxel.cwiseMin(c);
    hi_voxel = hi_voxel.cwiseMax(c);
  }
  if (!voxel_in_range(lo_voxel) || !voxel_in_range(hi_voxel)) {
    dense_.active = false;
    return;
  }
  const VoxelCoord lo(lo_voxel.x() >> kBlockBits, lo_voxel.y() >> kBlockBits,
                      lo_voxel.z() >> kBlockBits);
  const VoxelCoord hi(hi_voxel.x() >> kBlockBits, hi_voxel.y() >> kBlockBits,
                      hi_voxel.z() >> kBlockBits);
  const VoxelCoord n = hi - lo + VoxelCoord::Ones();
  const double count = static_cast<double>(n.x()) * n.y() * n.z();
  if (count > static_cast<double>(kMaxDenseSlots)) {
    dense_.active = false;
    return;
  }
  // Block indices stay valid until remove_outside() compacts the blocks, so the slots of the
  // previous scan's box that overlap this one are carried over instead of looked up again.
  std::vector<std::uint32_t>& next = dense_.spare;
  next.assign(static_cast<std::size_t>(count), kNoBlock);
  if (dense_.active) {
    const VoxelCoord a = lo.cwiseMax(dense_.lo);
    const VoxelCoord b =
        hi.cwiseMin(dense_.lo + VoxelCoord(dense_.nx - 1, dense_.ny - 1, dense_.nz - 1));
    for (int z = a.z(); z <= b.z(); ++z) {
      for (int y = a.y(); y <= b.y(); ++y) {
        if (a.x() > b.x()) break;
        const std::uint32_t* from =
            &dense_.slots[dense_slot(VoxelCoord(a.x(), y, z) - dense_.lo, dense_.nx, dense_.ny)];
        std::copy(from, from + (b.x() - a.x() + 1),
                  &next[dense_slot(VoxelCoord(a.x(), y, z) - lo, n.x(), n.y())]);
      }
    }
  }
  dense_.slots.swap(next);
  dense_.lo = lo;
  dense_.nx = n.x();
  dense_.ny = n.y();
  dense_.nz = n.z();
  dense_.active = true;
}

const NdtOmMap::Block* NdtOmMap::find_block(const VoxelCoord& bc) const {
  if (!voxel_in_range(bc)) return nullptr;
  const auto it = index_.find(pack_voxel(bc));
  return it == index_.end() ? nullptr : &blocks_[it->second];
}

void NdtOmMap::drop_gaussian(Block& b, int i) {
  const std::uint64_t bit = std::uint64_t{1} << i;
  if (!(b.gaussian & bit)) return;
  b.gaussians.erase(b.gaussians.begin() + rank_below(b.gaussian, i));
  b.gaussian &= ~bit;
}

void NdtOmMap::gaussian_free_update(Block& b, int i, const Eigen::Vector3d& origin,
                                    const Eigen::Vector3d& dir, const Eigen::Vector3d& z,
                                    double weight, InsertStats& st) {
  ++st.gaussian_visits;
  const Gaussian& g = b.gaussians[rank_below(b.gaussian, i)];
  const Eigen::Vector3d mu(g.mean[0], g.mean[1], g.mean[2]);
  // A small isotropic floor keeps one- and two-point cells and flat planes invertible.
  const Eigen::Matrix3d P = map::unpack_cov(g.cov) + covariance_floor(config_.resolution_m);
  const RayLikelihood r = ray_likelihood(origin, dir, z, mu, P.inverse(), config_.sensor_sigma_m);
  if (config_.end_guard_m > 0 && (z - origin).dot(dir) - r.t_hat < config_.end_guard_m) return;
  const double p = std::max(1e-3, occupied_cell_evidence(r, config_.eta));  // Eq. 8
  float& lo = b.logodds[i];
  lo = std::max(static_cast<float>(lo + weight * logit(p)), clamp_min_);
  if (lo <= config_.reset_logodds) {
    drop_gaussian(b, i);
    ++st.gaussians_reset;
  }
}

void NdtOmMap::merge_gaussian(Block& b, int i, const map::CellStats& add) {
  const std::uint64_t bit = std::uint64_t{1} << i;
  const int slot = rank_below(b.gaussian, i);
  map::CellStats merged = add;
  if (b.gaussian & bit) {
    const Gaussian& g = b.gaussians[slot];
    merged = map::CellStats::from_moments(static_cast<std::uint32_t>(g.count),
                                          Eigen::Vector3d(g.mean[0], g.mean[1], g.mean[2]),
                                          map::unpack_cov(g.cov), 0.0);
    merged.merge(add);  // Eq. 1-2
  } else {
    b.gaussians.insert(b.gaussians.begin() + slot, Gaussian{});
    b.gaussian |= bit;
  }
  Gaussian& g = b.gaussians[slot];
  for (int k = 0; k < 3; ++k) g.mean[k] = static_cast<float>(merged.mean[k]);
  g.cov = map::pack_cov(merged.covariance());
  // Eq. 3: the mean and covariance stay, the weight of T and S is capped at M points.
  g.count = static_cast<float>(std::min<double>(merged.count, config_.max_points));
}

InsertStats NdtOmMap::insert_scan(const PointCloud& scan, const Eigen::Isometry3d& T_map_lidar) {
  std::vector<Eigen::Vector3d> pts = std::move(scratch_.points);
  pts.clear();
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3d p = scan.xyz[i].cast<double>();
    if (p.allFinite()) pts.push_back(T_map_lidar * p);
  }
  const InsertStats st = insert_points(pts, T_map_lidar.translation());
  scratch_.points = std::move(pts);
  return st;
}

InsertStats NdtOmMap::insert_points(std::span<const Eigen::Vector3d> points,
                                    const Eigen::Vector3d& origin) {
  InsertStats st;
  build_scan_cells(points, origin, st);
  begin_dense_blocks(origin);
  mark_end_cells();
  cast_rays(points, origin, st);
  fuse_end_cells();
  return st;
}

// 1. The scan's temporary NDT on the map's grid (§III-D): its statistics are exactly what RCU
//    would get from the points one by one.
void NdtOmMap::build_scan_cells(std::span<const Eigen::Vector3d> points,
                                const Eigen::Vector3d& origin, InsertStats& st) {
  const double res = config_.resolution_m, max_r2 = config_.max_range_m * config_.max_range_m;
  auto& cell_index = scratch_.index;
  auto& cells = scratch_.cells;
  auto& far_ends = scratch_.far_ends;
  cell_index.clear();
  cells.clear();
  far_ends.clear();
  std::uint64_t last_key = ~std::uint64_t{0};
  ScanCell* sc = nullptr;
  constexpr std::size_t kRecent = 1024;
  std::array<std::pair<std::uint64_t, std::uint32_t>, kRecent> recent;
  recent.fill({~std::uint64_t{0}, 0});
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    if (max_r2 > 0 && (p - origin).squaredNorm() > max_r2) {
      far_ends.push_back(origin + (p - origin).normalized() * config_.max_range_m);
      continue;
    }
    const VoxelCoord c = voxel_coord(p, inv_res_);
    if (!voxel_in_range(c)) continue;
    ++st.points;
    const std::uint64_t key = pack_voxel(c);
    if (key != last_key) {
      // A spinning lidar's neighbouring returns (same ring, or the ring before) often share a
      // voxel: a small direct-mapped cache answers most lookups before the hash index.
      auto& slot = recent[(key ^ (key >> 21) ^ (key >> 42)) & (kRecent - 1)];
      if (slot.first != key) {
        const auto [it, inserted] =
            cell_index.try_emplace(key, static_cast<std::uint32_t>(cells.size()));
        if (inserted) cells.push_back({c});
        slot = {key, it->second};
      }
      sc = &cells[slot.second];
      last_key = key;
    }
    // Scalars, not Eigen temporaries: mixing 8- and 16-byte accesses to a spilled vector
    // stalls store forwarding in this loop (measured).
    const double qx = p.x() - c.x() * res, qy = p.y() - c.y() * res, qz = p.z() - c.z() * res;
    ++sc->n;
    sc->s1.x() += qx;
    sc->s1.y() += qy;
    sc->s1.z() += qz;
    // Upper triangle of sum q q' (completed below).
    sc->s2(0, 0) += qx * qx;
    sc->s2(0, 1) += qx * qy;
    sc->s2(0, 2) += qx * qz;
    sc->s2(1, 1) += qy * qy;
    sc->s2(1, 2) += qy * qz;
    sc->s2(2, 2) += qz * qz;
  }
  for (ScanCell& c : cells) c.s2 = c.s2.selfadjointView<Eigen::Upper>();
}

// 2. Mark this scan's end cells: a voxel hit in this scan gets no free evidence from it
//    (occupied wins, as in occupancy grids).
void NdtOmMap::mark_end_cells() {
  ++scan_counter_;
  for (const ScanCell& c : scratch_.cells) {
    VoxelCoord bc;
    int i;
    split_voxel(c.coord, bc, i);
    Block& b = block_at(bc);
    if (b.hit_scan != scan_counter_) {
      b.hit = 0;
      b.hit_scan = scan_counter_;
    }
    b.hit |= std::uint64_t{1} << i;
  }
}

// 3. Ray casting with the NDT sensor model (Eq. 4-8): one ray per cluster mean weighted by its
//    point count, or one per point; returns beyond max_range only clear space, up to max_range.
void NdtOmMap::cast_rays(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& origin,
                         InsertStats& st) {
  const double res = config_.resolution_m, max_r2 = config_.max_range_m * config_.max_range_m;
  const std::uint32_t scan = scan_counter_;
  const auto cast = [&](const Eigen::Vector3d& z, double weight) {
    ++st.rays;
    const Eigen::Vector3d dir = (z - origin).normalized();
    if (!dir.allFinite()) return;
    const auto free_delta = static_cast<float>(weight * l_free_);
    constexpr int m = kBlockEdge - 1;
    Block* b = nullptr;
    std::size_t visits = 0;
    traverse_segment(origin, z, inv_res_, [&](const VoxelCoord& c, int axis) {
      // The block changes only when the stepped coordinate wraps around the block edge.
      const int local =
          (c.x() & m) | ((c.y() & m) << kBlockBits) | ((c.z() & m) << (2 * kBlockBits));
      if (axis < 0 || (c[axis] & m) == (dir[axis] > 0 ? 0 : m)) {
        const VoxelCoord bc(c.x() >> kBlockBits, c.y() >> kBlockBits, c.z() >> kBlockBits);
        b = &block_at(bc);
      }
      ++visits;
      if (b->hit_scan == scan && ((b->hit >> local) & 1)) return;
      free_update(*b, local, origin, dir, z, weight, free_delta, st);
    });
    st.visits += visits;
  };
  if (config_.cluster_means) {
    for (const ScanCell& c : scratch_.cells) cast(c.coord.cast<double>() * res + c.s1 / c.n, c.n);
  } else {
    for (const Eigen::Vector3d& p : points) {
      if (p.allFinite() && !(max_r2 > 0 && (p - origin).squaredNorm() > max_r2)) cast(p, 1.0);
    }
  }
  for (const Eigen::Vector3d& z : scratch_.far_ends) {
    traverse_segment(origin, z, inv_res_, [&](const VoxelCoord& c, int) {
      VoxelCoord bc;
      int i;
      split_voxel(c, bc, i);
      Block& b = block_at(bc);
      ++st.visits;
      if (b.hit_scan == scan && ((b.hit >> i) & 1)) return;
      free_update(b, i, origin, (z - origin).normalized(), z, 1.0, static_cast<float>(l_free_), st);
    });
    ++st.rays;
  }
}

// 4. End cells: the occupancy-grid hit update, then the cluster statistics fused by RCU.
void NdtOmMap::fuse_end_cells() {
  const double res = config_.resolution_m;
  for (const ScanCell& c : scratch_.cells) {
    VoxelCoord bc;
    int i;
    split_voxel(c.coord, bc, i);
    Block& b = block_at(bc);
    b.observed |= std::uint64_t{1} << i;
    float& lo = b.logodds[i];
    lo = static_cast<float>(std::min(config_.clamp_logodds, lo + c.n * l_hit_));
    merge_gaussian(b, i, cell_stats(c, res));
  }
}

void NdtOmMap::seed(const map::CellStats& stats, float logodds) {
  VoxelCoord bc;
  int i;
  split_voxel(voxel_coord(stats.mean, inv_res_), bc, i);
  if (!voxel_in_range(bc)) return;
  Block& b = block_at(bc);
  b.observed |= std::uint64_t{1} << i;
  b.logodds[i] = static_cast<float>(
      std::clamp<double>(logodds, -config_.clamp_logodds, config_.clamp_logodds));
  drop_gaussian(b, i);
  if (stats.count > 0) merge_gaussian(b, i, stats);
}

std::size_t NdtOmMap::remove_outside(const Eigen::Vector3d& center, double radius_m) {
  const double block_m = kBlockEdge * config_.resolution_m;
  const double r2 = radius_m * radius_m;
  std::size_t removed = 0;
  clear_cache();
  dense_.active = false;
  for (std::size_t k = 0; k < blocks_.size();) {
    const VoxelCoord bc = unpack_voxel(block_keys_[k]);
    const Eigen::Vector2d mid = (bc.head<2>().cast<double>().array() + 0.5).matrix() * block_m;
    if ((mid - center.head<2>()).squaredNorm() <= r2) {
      ++k;
      continue;
    }
    removed += __builtin_popcountll(blocks_[k].observed);
    index_.erase(block_keys_[k]);
    if (k + 1 != blocks_.size()) {
      blocks_[k] = std::move(blocks_.back());
      block_keys_[k] = block_keys_.back();
      index_[block_keys_[k]] = static_cast<std::uint32_t>(k);
    }
    blocks_.pop_back();
    block_keys_.pop_back();
  }
  return removed;
}

float NdtOmMap::logodds(const Eigen::Vector3d& p) const {
  VoxelCoord bc;
  int i;
  split_voxel(voxel_coord(p, inv_res_), bc, i);
  const Block* b = find_block(bc);
  return b ? b->logodds[i] : 0.0f;
}

CellView NdtOmMap::view(const Block& b, const VoxelCoord& bc, int i) {
  CellView v;
  constexpr int m = kBlockEdge - 1;
  v.coord = VoxelCoord(bc.x() * kBlockEdge + (i & m), bc.y() * kBlockEdge + ((i >> kBlockBits) & m),
                       bc.z() * kBlockEdge + (i >> (2 * kBlockBits)));
  v.logodds = b.logodds[i];
  v.has_gaussian = (b.gaussian >> i) & 1;
  if (v.has_gaussian) {
    const Gaussian& g = b.gaussians[rank_below(b.gaussian, i)];
    v.mean = Eigen::Vector3d(g.mean[0], g.mean[1], g.mean[2]);
    v.cov = map::unpack_cov(g.cov);
    v.count = g.count;
  }
  return v;
}

bool NdtOmMap::cell(const VoxelCoord& c, CellView& out) const {
  VoxelCoord bc;
  int i;
  split_voxel(c, bc, i);
  const Block* b = find_block(bc);
  if (!b || !((b->observed >> i) & 1)) return false;
  out = view(*b, bc, i);
  return true;
}

std::size_t NdtOmMap::num_cells() const {
  std::size_t n = 0;
  for (const Block& b : blocks_) n += __builtin_popcountll(b.observed);
  return n;
}

std::size_t NdtOmMap::num_gaussians() const {
  std::size_t n = 0;
  for (const Block& b : blocks_) n += b.gaussians.size();
  return n;
}

std::size_t NdtOmMap::scratch_bytes() const {
  return scratch_.index.bucket_count() * 16 + scratch_.cells.capacity() * sizeof(ScanCell) +
         (scratch_.far_ends.capacity() + scratch_.points.capacity()) * sizeof(Eigen::Vector3d) +
         (dense_.slots.capacity() + dense_.spare.capacity()) * sizeof(std::uint32_t);
}

std::size_t NdtOmMap::memory_bytes() const {
  std::size_t bytes =
      blocks_.capacity() * sizeof(Block) + block_keys_.capacity() * sizeof(std::uint64_t);
  for (const Block& b : blocks_) {
    if (b.gaussians.capacity() > 0) bytes += b.gaussians.capacity() * sizeof(Gaussian) + 16;
  }
  // robin_map stores (key, value) buckets plus one distance byte each, padded to 16 bytes.
  bytes += index_.bucket_count() * 16 + cache_.capacity() * sizeof(cache_[0]);
  return bytes;
}

}  // namespace ndtkit::ndtom
