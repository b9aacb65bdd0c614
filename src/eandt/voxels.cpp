// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/eandt/voxels.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>

#include "ndtkit/core/error.hpp"

namespace ndtkit::eandt {

std::size_t ClassVoxels::points() const {
  std::size_t n = 0;
  for (const auto& s : stats) n += s.count;
  return n;
}

void ClassVoxels::add(std::uint64_t key, const map::CellStats& s) {
  if (index.size() != keys.size()) {  // built lazily after VoxelAccumulator::take()
    index.clear();
    index.reserve(keys.size());
    for (std::uint32_t i = 0; i < keys.size(); ++i) index.emplace(keys[i], i);
  }
  const auto [it, inserted] = index.try_emplace(key, static_cast<std::uint32_t>(keys.size()));
  if (inserted) {
    keys.push_back(key);
    stats.push_back(s);
  } else {
    stats[it->second].merge(s);
  }
}

SemanticVoxels::SemanticVoxels(double voxel_m) : voxel_m_(voxel_m), inv_(1.0 / voxel_m) {
  if (!(voxel_m > 0.0)) throw InvalidArgument("SemanticVoxels: voxel size must be > 0");
}

namespace {

int shard_of(std::uint64_t key) {
  return static_cast<int>((VoxelKeyHash{}(key) >> 40) % VoxelAccumulator::kShards);
}

constexpr std::uint64_t kInvalidKey = ~0ull;

}  // namespace

void SemanticVoxels::insert(const PointCloud& cloud) {
  std::vector<std::uint64_t> keys(cloud.size(), kInvalidKey);
  std::vector<std::uint32_t> idx;
  idx.reserve(cloud.size());
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    if (!p.allFinite()) continue;
    const VoxelCoord c = voxel_coord(p, inv_);
    if (!voxel_in_range(c)) continue;
    keys[i] = pack_voxel(c);
    idx.push_back(i);
  }
  insert_indexed(cloud, keys, idx);
}

void SemanticVoxels::insert_indexed(const PointCloud& cloud, std::span<const std::uint64_t> keys,
                                    std::span<const std::uint32_t> indices) {
  const bool labels = cloud.has_labels();
  ClassVoxels* cur = nullptr;
  std::uint16_t cur_class = 0;
  for (const std::uint32_t i : indices) {
    const std::uint16_t cls = labels ? Label::semantic(cloud.label[i]) : 0;
    if (cur == nullptr || cls != cur_class) {
      cur = &classes_[cls];
      cur_class = cls;
    }
    const std::uint64_t key = keys[i];
    const auto [it, inserted] =
        cur->index.try_emplace(key, static_cast<std::uint32_t>(cur->keys.size()));
    if (inserted) {
      cur->keys.push_back(key);
      cur->stats.emplace_back();
    }
    cur->stats[it->second].add(cloud.xyz[i].cast<double>(), cloud.intensity[i]);
  }
}

void SemanticVoxels::merge(SemanticVoxels&& other) {
  if (other.voxel_m_ != voxel_m_)
    throw InvalidArgument("SemanticVoxels::merge: voxel sizes differ");
  for (auto& [cls, cv] : other.classes_) {
    auto it = classes_.find(cls);
    if (it == classes_.end()) {
      classes_.emplace(cls, std::move(cv));
      continue;
    }
    for (std::size_t i = 0; i < cv.keys.size(); ++i) it->second.add(cv.keys[i], cv.stats[i]);
  }
}

void SemanticVoxels::add(std::uint16_t semantic, std::uint64_t key, const map::CellStats& s) {
  classes_[semantic].add(key, s);
}

std::size_t SemanticVoxels::points() const {
  std::size_t n = 0;
  for (const auto& [c, v] : classes_) n += v.points();
  return n;
}

std::size_t SemanticVoxels::voxels() const {
  std::size_t n = 0;
  for (const auto& [c, v] : classes_) n += v.keys.size();
  return n;
}

VoxelAccumulator::VoxelAccumulator(double voxel_m, int num_threads)
    : voxel_m_(voxel_m), arena_(std::make_unique<tbb::task_arena>(std::max(1, num_threads))) {
  shards_.reserve(kShards);
  for (int s = 0; s < kShards; ++s) shards_.emplace_back(voxel_m);
}

VoxelAccumulator::~VoxelAccumulator() = default;

VoxelAccumulator::Prepared VoxelAccumulator::prepare(PointCloud cloud) const {
  Prepared p;
  p.cloud = std::move(cloud);
  const std::size_t n = p.cloud.size();
  p.keys.assign(n, kInvalidKey);
  std::vector<std::uint8_t> shard(n, 0xFF);
  std::array<std::uint32_t, kShards> count{};
  const double inv = 1.0 / voxel_m_;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d q = p.cloud.xyz[i].cast<double>();
    if (!q.allFinite()) continue;
    const VoxelCoord c = voxel_coord(q, inv);
    if (!voxel_in_range(c)) continue;
    p.keys[i] = pack_voxel(c);
    shard[i] = static_cast<std::uint8_t>(shard_of(p.keys[i]));
    ++count[shard[i]];
  }
  for (int s = 0; s < kShards; ++s) p.begin[s + 1] = p.begin[s] + count[s];
  p.order.resize(p.begin[kShards]);
  std::array<std::uint32_t, kShards> at{};
  for (int s = 0; s < kShards; ++s) at[s] = p.begin[s];
  for (std::uint32_t i = 0; i < n; ++i) {
    if (shard[i] != 0xFF) p.order[at[shard[i]]++] = i;  // point order kept within a shard
  }
  return p;
}

void VoxelAccumulator::insert(const Prepared& p) {
  arena_->execute([&] {
    tbb::parallel_for(0, kShards, [&](int s) {
      shards_[s].insert_indexed(
          p.cloud, p.keys,
          std::span<const std::uint32_t>(p.order).subspan(p.begin[s], p.begin[s + 1] - p.begin[s]));
    });
  });
}

SemanticVoxels VoxelAccumulator::take() {
  SemanticVoxels out(voxel_m_);
  std::map<std::uint16_t, std::size_t> total;  // voxels per class over all shards
  for (const auto& shard : shards_) {
    for (const auto& [cls, cv] : shard.classes()) total[cls] += cv.keys.size();
  }
  for (auto& shard : shards_) {
    for (auto& [cls, cv] : shard.mutable_classes()) {
      ClassVoxels& dst = out.mutable_classes()[cls];
      // Keys are disjoint across shards; the index is rebuilt lazily by ClassVoxels::add. The
      // first shard of a class is moved, not copied, and the rest appended once reserved.
      if (dst.keys.empty()) {
        dst.keys = std::move(cv.keys);
        dst.stats = std::move(cv.stats);
        dst.keys.reserve(total[cls]);
        dst.stats.reserve(total[cls]);
        continue;
      }
      dst.keys.insert(dst.keys.end(), cv.keys.begin(), cv.keys.end());
      dst.stats.insert(dst.stats.end(), cv.stats.begin(), cv.stats.end());
    }
    shard = SemanticVoxels(voxel_m_);
  }
  return out;
}

}  // namespace ndtkit::eandt
