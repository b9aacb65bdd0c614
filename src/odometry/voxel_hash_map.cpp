// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/odometry/voxel_hash_map.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "ndtkit/core/error.hpp"

namespace ndtkit::odometry {

VoxelHashMap::VoxelHashMap(double voxel_m, int max_points_per_voxel)
    : voxel_m_(voxel_m),
      inv_voxel_(1.0 / voxel_m),
      max_points_(std::size_t(max_points_per_voxel)),
      min_spacing2_(static_cast<float>(voxel_m * voxel_m / std::max(1, max_points_per_voxel))) {
  if (!(voxel_m > 0.0)) throw InvalidArgument("VoxelHashMap: voxel size must be > 0");
  if (max_points_per_voxel < 1 || max_points_per_voxel > 255)
    throw InvalidArgument("VoxelHashMap: max points per voxel must be in [1, 255]");
}

void VoxelHashMap::add(std::span<const Eigen::Vector3d> points_map, std::uint32_t stamp) {
  for (const Eigen::Vector3d& p : points_map) {
    const VoxelCoord c = voxel_coord(p, inv_voxel_);
    if (!voxel_in_range(c)) continue;
    const auto [it, inserted] =
        index_.try_emplace(pack_voxel(c), static_cast<std::uint32_t>(keys_.size()));
    if (inserted) {
      keys_.push_back(it->first);
      counts_.push_back(0);
      last_seen_.push_back(stamp);
      points_.resize(points_.size() + max_points_);
    }
    const std::uint32_t b = it->second;
    last_seen_[b] = stamp;
    if (counts_[b] >= max_points_) continue;
    // A point joins its voxel only if it is at least min_spacing from the voxel's points
    // (KISS-ICP's later map update): the voxel then holds an even sample of the surface, not
    // the beam rings of the first scans that saw it.
    const Eigen::Vector3f pf = p.cast<float>();
    const Eigen::Vector3f* pts = block(b);
    bool far = true;
    for (std::uint8_t i = 0; i < counts_[b] && far; ++i)
      far = (pts[i] - pf).squaredNorm() >= min_spacing2_;
    if (far) block(b)[counts_[b]++] = pf;
  }
}

void VoxelHashMap::remove_far(const Eigen::Vector3d& origin, double max_distance_m,
                              std::uint32_t min_stamp) {
  const double d2 = max_distance_m * max_distance_m;
  for (std::uint32_t b = 0; b < keys_.size();) {
    if (last_seen_[b] >= min_stamp && (block(b)[0].cast<double>() - origin).squaredNorm() <= d2) {
      ++b;
      continue;
    }
    // Swap-remove block b with the last block.
    const std::uint32_t last = static_cast<std::uint32_t>(keys_.size() - 1);
    index_.erase(keys_[b]);
    if (b != last) {
      std::copy(block(last), block(last) + max_points_, block(b));
      counts_[b] = counts_[last];
      last_seen_[b] = last_seen_[last];
      keys_[b] = keys_[last];
      index_[keys_[b]] = b;
    }
    keys_.pop_back();
    counts_.pop_back();
    last_seen_.pop_back();
    points_.resize(points_.size() - max_points_);
  }
}

bool VoxelHashMap::nearest(const Eigen::Vector3d& q, Eigen::Vector3d& out, double& dist2) const {
  const Eigen::Vector3f qf = q.cast<float>();
  const VoxelCoord c = voxel_coord(q, inv_voxel_);
  // Offsets of q inside its voxel, for the distance to each neighbour's box.
  const Eigen::Vector3d lo = q - c.cast<double>() * voxel_m_;  // in [0, voxel)
  const Eigen::Vector3d hi = Eigen::Vector3d::Constant(voxel_m_) - lo;
  float best = std::numeric_limits<float>::infinity();
  const Eigen::Vector3f* found = nullptr;
  // The centre voxel first, so most neighbours are pruned by their box distance.
  static constexpr std::array<int, 3> kOrder = {0, -1, 1};
  for (const int dx : kOrder) {
    const double ex = dx < 0 ? lo.x() : (dx > 0 ? hi.x() : 0.0);
    for (const int dy : kOrder) {
      const double ey = dy < 0 ? lo.y() : (dy > 0 ? hi.y() : 0.0);
      for (const int dz : kOrder) {
        const double ez = dz < 0 ? lo.z() : (dz > 0 ? hi.z() : 0.0);
        if (ex * ex + ey * ey + ez * ez >= best) continue;
        const auto it = index_.find(pack_voxel(VoxelCoord(c.x() + dx, c.y() + dy, c.z() + dz)));
        if (it == index_.end()) continue;
        const Eigen::Vector3f* pts = block(it->second);
        const std::uint8_t n = counts_[it->second];
        for (std::uint8_t i = 0; i < n; ++i) {
          const float d = (pts[i] - qf).squaredNorm();
          if (d < best) {
            best = d;
            found = pts + i;
          }
        }
      }
    }
  }
  if (!found) return false;
  out = found->cast<double>();
  dist2 = (out - q).squaredNorm();
  return true;
}

std::size_t VoxelHashMap::num_points() const {
  std::size_t n = 0;
  for (const std::uint8_t c : counts_) n += c;
  return n;
}

std::vector<Eigen::Vector3d> VoxelHashMap::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(num_points());
  for (std::uint32_t b = 0; b < keys_.size(); ++b)
    for (std::uint8_t i = 0; i < counts_[b]; ++i) out.push_back(block(b)[i].cast<double>());
  return out;
}

}  // namespace ndtkit::odometry
