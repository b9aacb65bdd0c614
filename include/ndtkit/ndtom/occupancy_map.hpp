// SPDX-License-Identifier: BSD-3-Clause
// NDT occupancy map (NDT-OM, Saarinen et al. (IROS 2013) §III): voxels with occupancy log-odds, and
// in occupied voxels a Gaussian (mean, covariance, point count) kept by the adaptive recursive
// covariance update. Updated from scans by ray casting, with the NDT-aware sensor model (Eq. 4-8)
// and cluster-mean ray casting (§III-D).
//
// Storage (the 11 parameters of §III-A in 44 bytes, stored sparsely): voxels live in hashed
// blocks of 4x4x4. A block holds a float log-odds per voxel, a bit mask of observed voxels and
// the Gaussians of its occupied voxels, packed in voxel order (a voxel's slot is the popcount
// of the mask below it). A free voxel thus costs 4 bytes plus its share of the block; an occupied
// one adds 40 (float mean, float upper covariance, point count).
#pragma once

#include <tsl/robin_map.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/map/cell_stats.hpp"

namespace ndtkit::ndtom {

struct NdtOmConfig {
  double resolution_m = 0.4;     ///< voxel edge, metres (> 0)
  double max_points = 1e4;       ///< adaptation cap M of Eq. 3 (>= 2; 1e9 = plain RCU)
  double clamp_logodds = 250.0;  ///< occupancy clamping: |log-odds| <= this (> 0)
  double p_hit = 0.6;            ///< occupancy probability of an end-point cell, per point
  double beta = 0.45;            ///< Eq. 8: evidence for a cell without Gaussian, per point
  double eta = 0.3;              ///< Eq. 8 scaling, in (0, 0.5]
  double sensor_sigma_m = 0.1;   ///< sigma_s of Eq. 7, metres
  double max_range_m = 0.0;      ///< longer rays only clear space up to this; 0 = no limit
  /// Voxels holding a Gaussian whose most likely ray point (Eq. 6) lies within this distance
  /// before the end point get no free evidence: a ray grazing a surface (the ground far away)
  /// passes within the Gaussian's thickness over the last metres before it hits, which Eq. 7's
  /// isotropic sigma_s does not cover. 0 = the paper's model. Metres (the default is ours,
  /// measured on the map-update experiment, docs/ndtom.md).
  double end_guard_m = 3.0;
  bool cluster_means = true;  ///< §III-D: one ray per scan-cluster mean, weighted by its count
  /// false: every passed voxel gets beta, as in an occupancy grid and the original NDT-OM [10]
  /// (the baseline of Saarinen et al. (IROS 2013) §V).
  bool ndt_sensor_model = true;
  /// A Gaussian whose voxel's log-odds falls to or below this is dropped (the structure has gone;
  /// the next hit starts a fresh one, Saarinen et al. (IROS 2013) Fig. 1 case D).
  double reset_logodds = 0.0;
  void validate() const;  ///< throws ConfigError naming the field
};

/// One voxel as seen from outside.
struct CellView {
  VoxelCoord coord;
  float logodds = 0.0f;
  bool has_gaussian = false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double count = 0.0;  ///< N_p of Eq. 3 (capped at M)
  bool occupied() const { return has_gaussian && logodds > 0.0f; }
};

/// What one insertion did.
struct InsertStats {
  std::size_t points = 0;           ///< finite points inserted
  std::size_t rays = 0;             ///< rays cast (clusters with cluster_means, else points)
  std::size_t visits = 0;           ///< voxels passed through (not counting end cells)
  std::size_t gaussian_visits = 0;  ///< of which held a Gaussian (Eq. 5-8 evaluated)
  std::size_t gaussians_reset = 0;  ///< Gaussians dropped because their voxel became free
};

class NdtOmMap {
 public:
  static constexpr int kBlockBits = 2;  ///< 4 voxels per block edge
  static constexpr int kBlockEdge = 1 << kBlockBits;
  static constexpr int kBlockVoxels = kBlockEdge * kBlockEdge * kBlockEdge;

  explicit NdtOmMap(NdtOmConfig config = {});

  /// Inserts a scan given in the lidar frame, rays from the lidar origin (T_map_lidar).
  InsertStats insert_scan(const PointCloud& scan_lidar, const Eigen::Isometry3d& T_map_lidar);
  /// Inserts map-frame points observed from `origin_map`.
  InsertStats insert_points(std::span<const Eigen::Vector3d> points_map,
                            const Eigen::Vector3d& origin_map);

  /// Sets a voxel's Gaussian and log-odds directly (seeding from an existing map).
  void seed(const map::CellStats& stats, float logodds);
  /// Removes every voxel farther than `radius_m` (horizontally) from `center` (bounded memory).
  std::size_t remove_outside(const Eigen::Vector3d& center, double radius_m);

  const NdtOmConfig& config() const { return config_; }
  double resolution() const { return config_.resolution_m; }
  /// Log-odds of the voxel containing p; 0 if never observed.
  float logodds(const Eigen::Vector3d& p) const;
  /// The voxel at integer coordinate c; has_value() false if it was never observed.
  bool cell(const VoxelCoord& c, CellView& out) const;
  /// Calls fn(const CellView&) for every observed voxel (block order, deterministic).
  template <typename Fn>
  void for_each_cell(Fn&& fn) const;

  std::size_t num_cells() const;      ///< observed voxels
  std::size_t num_gaussians() const;  ///< voxels holding a Gaussian
  std::size_t num_blocks() const { return blocks_.size(); }
  /// Heap bytes held: blocks, packed Gaussians (capacity, plus the allocator's 16 B per
  /// allocation) and the hash index, not the per-scan workspace (scratch_bytes()).
  std::size_t memory_bytes() const;
  /// The workspace kept between insertions (the scan's temporary NDT), bytes.
  std::size_t scratch_bytes() const;

  /// Point sums of one voxel of the scan's temporary NDT (§III-D), relative to the voxel corner
  /// so that the second moments keep their precision far from the origin.
  struct ScanCell {
    VoxelCoord coord;
    std::uint32_t n = 0;
    Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
  };
  /// The temporary NDT of the last inserted scan (its end cells), valid until the next insert.
  std::span<const ScanCell> last_scan_cells() const { return scratch_.cells; }
  /// Mean, scatter and count of a scan cell in the map frame.
  map::CellStats cell_stats(const ScanCell& c) const { return cell_stats(c, config_.resolution_m); }

  /// Packed Gaussian of an occupied voxel (40 bytes).
  struct Gaussian {
    std::array<float, 3> mean;
    std::array<float, 6> cov;  ///< xx xy xz yy yz zz
    float count;
  };

 private:
  struct Block {
    std::uint64_t observed = 0;  ///< bit i: voxel i observed
    std::uint64_t gaussian = 0;  ///< bit i: voxel i holds a Gaussian (slot = rank in this mask)
    std::uint64_t hit = 0;       ///< bit i: voxel i is an end cell of the scan `hit_scan`
    std::uint32_t hit_scan = 0;
    std::array<float, kBlockVoxels> logodds{};
    std::vector<Gaussian> gaussians;
  };

  Block& block_at(const VoxelCoord& block_coord);
  const Block* find_block(const VoxelCoord& block_coord) const;
  /// The phases of insert_points: the scan's temporary NDT into scratch_ (returns beyond
  /// max_range into far_ends), the end cells marked as hit, the rays cast, the end cells fused.
  void build_scan_cells(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& origin,
                        InsertStats& st);
  void mark_end_cells();
  void cast_rays(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& origin,
                 InsertStats& st);
  void fuse_end_cells();
  /// Free evidence for voxel i of b from one ray (Eq. 8); `free_delta` = weight * logit(beta).
  void free_update(Block& b, int i, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                   const Eigen::Vector3d& z, double weight, float free_delta, InsertStats& st) {
    const std::uint64_t bit = std::uint64_t{1} << i;
    b.observed |= bit;
    if ((b.gaussian & bit) && config_.ndt_sensor_model) {
      gaussian_free_update(b, i, origin, dir, z, weight, st);
    } else {
      b.logodds[i] = std::max(b.logodds[i] + free_delta, clamp_min_);
      if ((b.gaussian & bit) && b.logodds[i] <= config_.reset_logodds) {
        drop_gaussian(b, i);
        ++st.gaussians_reset;
      }
    }
  }
  void gaussian_free_update(Block& b, int i, const Eigen::Vector3d& origin,
                            const Eigen::Vector3d& dir, const Eigen::Vector3d& z, double weight,
                            InsertStats& st);
  void merge_gaussian(Block& b, int i, const map::CellStats& stats);
  void drop_gaussian(Block& b, int i);
  static CellView view(const Block& b, const VoxelCoord& block_coord, int i);

  /// Direct-mapped cache in front of the hash index: the blocks near the sensor are passed by
  /// nearly every ray. Entries are (key, block index); cleared when blocks are removed.
  static constexpr std::size_t kCacheSize = 4096;
  std::uint32_t lookup(std::uint64_t key);
  void clear_cache();

  /// Dense index of the blocks inside the box spanned by the sensor and the scan's end cells,
  /// which holds every voxel a ray of that scan can pass (a segment stays in its box). Moved
  /// with each scan; slots are filled on first use; a box over kMaxDenseSlots falls back to
  /// lookup(). Written here because the hash index plus cache cost ~14 % of a 1 m insertion.
  struct DenseBlocks {
    VoxelCoord lo = VoxelCoord::Zero();
    int nx = 0, ny = 0, nz = 0;
    bool active = false;
    std::vector<std::uint32_t> slots, spare;
  };
  static std::size_t dense_slot(const VoxelCoord& d, int nx, int ny) {
    return (static_cast<std::size_t>(d.z()) * ny + d.y()) * nx + d.x();
  }
  static constexpr std::size_t kMaxDenseSlots = std::size_t{1} << 20;
  /// Moves the dense index to the box of the scan in scratch_ (its cells and far ends) seen from
  /// `origin`; called once per insertion, before any block of the scan is touched.
  void begin_dense_blocks(const Eigen::Vector3d& origin);
  std::uint32_t block_index(const VoxelCoord& block_coord) {
    if (dense_.active) {
      const VoxelCoord d = block_coord - dense_.lo;
      if (static_cast<unsigned>(d.x()) < static_cast<unsigned>(dense_.nx) &&
          static_cast<unsigned>(d.y()) < static_cast<unsigned>(dense_.ny) &&
          static_cast<unsigned>(d.z()) < static_cast<unsigned>(dense_.nz)) {
        std::uint32_t& slot = dense_.slots[dense_slot(d, dense_.nx, dense_.ny)];
        if (slot == kNoBlock) slot = lookup(pack_voxel(block_coord));
        return slot;
      }
    }
    return lookup(pack_voxel(block_coord));
  }
  static constexpr std::uint32_t kNoBlock = ~std::uint32_t{0};

  /// Reused between scans so that insertion allocates nothing in steady state.
  struct Scratch {
    tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index;
    std::vector<ScanCell> cells;
    std::vector<Eigen::Vector3d> far_ends, points;
  };
  static map::CellStats cell_stats(const ScanCell& c, double res);

  NdtOmConfig config_;
  Scratch scratch_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> cache_;
  DenseBlocks dense_;
  double inv_res_;
  double l_hit_, l_free_;
  float clamp_min_;
  std::uint32_t scan_counter_ = 0;
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index_;
  std::vector<std::uint64_t> block_keys_;
  std::vector<Block> blocks_;
};

/// Voxel coordinate -> (block coordinate, index inside the block).
inline void split_voxel(const VoxelCoord& c, VoxelCoord& block, int& local) {
  constexpr int b = NdtOmMap::kBlockBits, m = NdtOmMap::kBlockEdge - 1;
  block = VoxelCoord(c.x() >> b, c.y() >> b, c.z() >> b);  // arithmetic shift = floor division
  local = (c.x() & m) | ((c.y() & m) << b) | ((c.z() & m) << (2 * b));
}

template <typename Fn>
void NdtOmMap::for_each_cell(Fn&& fn) const {
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    const Block& b = blocks_[k];
    const VoxelCoord bc = unpack_voxel(block_keys_[k]);
    for (std::uint64_t m = b.observed; m != 0; m &= m - 1) {
      fn(view(b, bc, __builtin_ctzll(m)));
    }
  }
}

}  // namespace ndtkit::ndtom
