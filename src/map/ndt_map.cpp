// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/ndt_map.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ndtkit/core/error.hpp"

namespace ndtkit::map {

void NdtMapConfig::validate() const {
  if (!(cell_size_m > 0.0) || !std::isfinite(cell_size_m)) {
    throw ConfigError(fmt::format("cell_size_m: must be a positive number, got {}", cell_size_m));
  }
  if (min_points_per_cell < 3) {
    throw ConfigError(
        fmt::format("min_points_per_cell: must be >= 3 for a full-rank covariance, got {}",
                    min_points_per_cell));
  }
  if (!(min_eigen_ratio > 0.0 && min_eigen_ratio <= 1.0)) {
    throw ConfigError(fmt::format("min_eigen_ratio: must be in (0, 1], got {}", min_eigen_ratio));
  }
  if (!(sample_voxel_m >= 0.0) || !std::isfinite(sample_voxel_m)) {
    throw ConfigError(fmt::format("sample_voxel_m: must be 0 (off) or a positive number, got {}",
                                  sample_voxel_m));
  }
}

NdtMap::NdtMap(NdtMapConfig config, std::string frame) : config_(config), frame_(std::move(frame)) {
  config_.validate();
  inv_cell_ = 1.0 / config_.cell_size_m;
}

CellStats& NdtMap::cell_at(const Eigen::Vector3d& p_map) {
  const VoxelCoord c = voxel_coord(p_map, inv_cell_);
  if (!voxel_in_range(c)) {
    // Keys pack 21 bits per axis (core/voxel_key.hpp): 2^20 cells either side of the origin.
    throw InvalidArgument(fmt::format(
        "NDT map: point ({}, {}, {}) is outside the addressable grid: cells of {} m reach "
        "+-{:.6g} m from the map origin",
        p_map.x(), p_map.y(), p_map.z(), config_.cell_size_m, config_.cell_size_m * (1 << 20)));
  }
  return cell_of_key(pack_voxel(c));
}

CellStats& NdtMap::cell_of_key(std::uint64_t key) {
  if (key == last_key_) return cells_[last_index_];
  auto [it, inserted] = index_.try_emplace(key, static_cast<std::uint32_t>(cells_.size()));
  if (inserted) {
    keys_.push_back(key);
    cells_.emplace_back();
  }
  last_key_ = key;
  last_index_ = it->second;
  return cells_[last_index_];
}

void NdtMap::insert_point(const Eigen::Vector3d& p_map, double intensity) {
  cell_at(p_map).add(p_map, intensity);
}

void NdtMap::insert(const PointCloud& cloud, const Isometry3d& T_map_cloud) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = T_map_cloud * cloud.xyz[i].cast<double>();
    if (!p.allFinite()) continue;
    insert_point(p, cloud.intensity[i]);
  }
}

NdtMap NdtMap::coarsened(int factor) const {
  if (factor < 1) throw InvalidArgument(fmt::format("NDT map coarsened: factor {} < 1", factor));
  NdtMapConfig c = config_;
  c.cell_size_m *= factor;
  NdtMap out(c, frame_);
  const auto floor_div = [factor](int v) {
    return v >= 0 ? v / factor : -((-v + factor - 1) / factor);
  };
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    const VoxelCoord v = unpack_voxel(keys_[i]);
    out.cell_of_key(pack_voxel(VoxelCoord(floor_div(v[0]), floor_div(v[1]), floor_div(v[2]))))
        .merge(cells_[i]);
  }
  return out;
}

void NdtMap::merge_cell(const CellStats& stats) {
  if (stats.count == 0) return;
  cell_at(stats.mean).merge(stats);
}

void NdtMap::subtract(const NdtMap& part) {
  if (part.cell_size() != cell_size()) {
    throw InvalidArgument(fmt::format("NDT map subtract: cell sizes differ ({} m vs {} m)",
                                      cell_size(), part.cell_size()));
  }
  subtract(part.keys_, part.cells_);
}

void NdtMap::subtract(std::span<const std::uint64_t> keys, std::span<const CellStats> part) {
  if (keys.size() != part.size())
    throw InvalidArgument("NDT map subtract: keys and cells differ in number");
  last_key_ = ~std::uint64_t{0};  // cells move below
  for (std::size_t j = 0; j < part.size(); ++j) {
    const auto it = index_.find(keys[j]);
    if (it == index_.end())
      throw InvalidArgument("NDT map subtract: a voxel of the part is not in the map");
    const std::uint32_t i = it->second;
    cells_[i].subtract(part[j]);
    if (cells_[i].count > 0) continue;
    index_.erase(it);
    if (i + 1 != cells_.size()) {  // move the last cell into the hole
      cells_[i] = cells_.back();
      keys_[i] = keys_.back();
      index_[keys_[i]] = i;
    }
    cells_.pop_back();
    keys_.pop_back();
  }
}

void NdtMap::merge_transformed(const NdtMap& other, const Isometry3d& T_this_other) {
  const Eigen::Matrix3d R = T_this_other.linear();
  for (const CellStats& c : other.cells_) {
    CellStats moved = c;
    moved.mean = T_this_other * c.mean;
    moved.scatter = R * c.scatter * R.transpose();
    merge_cell(moved);
  }
}

std::size_t NdtMap::memory_bytes() const {
  return cells_.capacity() * sizeof(CellStats) + keys_.capacity() * sizeof(std::uint64_t) +
         index_.bucket_count() * 16;
}

void NdtMap::merge(const NdtMap& other) {
  if (other.cell_size() != cell_size()) {
    throw InvalidArgument(fmt::format("NDT map merge: cell sizes differ ({} m vs {} m)",
                                      cell_size(), other.cell_size()));
  }
  for (std::size_t i = 0; i < other.cells_.size(); ++i) {
    const std::uint64_t key = other.keys_[i];
    auto [it, inserted] = index_.try_emplace(key, static_cast<std::uint32_t>(cells_.size()));
    if (inserted) {
      keys_.push_back(key);
      cells_.push_back(other.cells_[i]);
    } else {
      cells_[it->second].merge(other.cells_[i]);
    }
  }
}

std::size_t NdtMap::usable_size() const {
  std::size_t n = 0;
  for (const auto& c : cells_) n += c.count >= config_.min_points_per_cell;
  return n;
}

std::int64_t NdtMap::find(const Eigen::Vector3d& p_map) const {
  const VoxelCoord c = voxel_coord(p_map, inv_cell_);
  if (!voxel_in_range(c)) return -1;
  const auto it = index_.find(pack_voxel(c));
  return it == index_.end() ? -1 : static_cast<std::int64_t>(it->second);
}

NdtMap build_ndt_map(const PointCloud& cloud, const NdtMapConfig& config) {
  NdtMap m(config, cloud.frame);
  m.insert(cloud, Isometry3d::Identity());
  return m;
}

}  // namespace ndtkit::map
