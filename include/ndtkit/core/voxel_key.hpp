// SPDX-License-Identifier: BSD-3-Clause
// Integer voxel coordinates packed into one 64-bit hash key (21 bits per axis, ±1,048,576 voxels,
// i.e. ±1,048 km at 1 mm or ±104 km at 10 cm cells).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>

namespace ndtkit {

using VoxelCoord = Eigen::Vector3i;

/// floor(x) as an int without a libm call (baseline x86-64 has no SSE4.1 round). Values outside
/// +-2^30, and NaN, give INT_MIN, which voxel_in_range() rejects.
inline int floor_to_int(double x) {
  if (!(x > -1073741824.0 && x < 1073741824.0)) return std::numeric_limits<int>::min();
  const int i = static_cast<int>(x);  // truncation toward zero
  return i - (static_cast<double>(i) > x);
}

inline VoxelCoord voxel_coord(const Eigen::Vector3d& p, double inv_cell) {
  return {floor_to_int(p.x() * inv_cell), floor_to_int(p.y() * inv_cell),
          floor_to_int(p.z() * inv_cell)};
}

inline std::uint64_t pack_voxel(const VoxelCoord& c) {
  constexpr std::uint64_t mask = (1ull << 21) - 1;
  constexpr int bias = 1 << 20;
  return (static_cast<std::uint64_t>(c.x() + bias) & mask) |
         ((static_cast<std::uint64_t>(c.y() + bias) & mask) << 21) |
         ((static_cast<std::uint64_t>(c.z() + bias) & mask) << 42);
}

inline VoxelCoord unpack_voxel(std::uint64_t key) {
  constexpr std::uint64_t mask = (1ull << 21) - 1;
  constexpr int bias = 1 << 20;
  return {static_cast<int>(key & mask) - bias, static_cast<int>((key >> 21) & mask) - bias,
          static_cast<int>((key >> 42) & mask) - bias};
}

/// True if every coordinate fits the 21-bit packing.
inline bool voxel_in_range(const VoxelCoord& c) {
  constexpr int lim = 1 << 20;
  return c.x() >= -lim && c.x() < lim && c.y() >= -lim && c.y() < lim && c.z() >= -lim &&
         c.z() < lim;
}

/// Hash for tsl::robin_map: the packed key is already well spread in its low bits along x, so
/// mix it (splitmix64 finaliser) to avoid clustering of neighbouring voxels.
struct VoxelKeyHash {
  std::size_t operator()(std::uint64_t k) const noexcept {
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ull;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebull;
    k ^= k >> 31;
    return static_cast<std::size_t>(k);
  }
};

}  // namespace ndtkit
