// SPDX-License-Identifier: BSD-3-Clause
// Exact voxel traversal of a segment (Amanatides & Woo 1987, "A fast voxel traversal algorithm
// for ray tracing"). Written here because the packaged voxel libraries (OctoMap's computeRayKeys)
// work on their own key types and allocate a key list per ray.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::ndtom {

/// Calls visit(const VoxelCoord& c, int axis) for every voxel the segment from `a` to `b` (metres)
/// passes through, in order, starting with the voxel of `a` and stopping *before* the voxel of `b`
/// (the end cell is the caller's: Saarinen et al. (IROS 2013) §III-C treats it as a hit). The
/// number of visits is exactly the Manhattan distance between the two voxels, so rounding can never
/// skip the end voxel or loop: each step moves one axis that still has steps left, the one whose
/// next boundary is nearest (ties go to x, then y, then z). Segments with an end outside the voxel
/// key space (voxel_in_range) visit nothing; otherwise every visited voxel is inside it.
/// `axis` is the axis (0, 1, 2) stepped to reach c from the previous voxel, -1 for the first, so
/// that a caller can update per-voxel state incrementally.
template <typename Visit>
void traverse_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double inv_cell,
                      Visit&& visit) {
  const Eigen::Vector3d pa = a * inv_cell, pb = b * inv_cell;
  const VoxelCoord c0 = voxel_coord(a, inv_cell);
  const VoxelCoord end = voxel_coord(b, inv_cell);
  if (!voxel_in_range(c0) || !voxel_in_range(end)) return;  // outside the key space
  const Eigen::Vector3d d = pb - pa;
  constexpr double inf = std::numeric_limits<double>::infinity();
  // Per axis: step sign, steps left, parameter of the next boundary and between boundaries.
  // Scalars rather than arrays so the loop state stays in registers.
  const auto setup = [&](int k, int& step, int& left, double& t_max, double& t_delta) {
    left = std::abs(end[k] - c0[k]);
    step = end[k] >= c0[k] ? 1 : -1;
    if (d[k] == 0.0) {
      t_max = t_delta = inf;
    } else {
      const double boundary = step > 0 ? c0[k] + 1.0 : static_cast<double>(c0[k]);
      t_max = (boundary - pa[k]) / d[k];
      t_delta = step / d[k];
    }
  };
  int sx, sy, sz, lx, ly, lz;
  double tx, ty, tz, dtx, dty, dtz;
  setup(0, sx, lx, tx, dtx);
  setup(1, sy, ly, ty, dty);
  setup(2, sz, lz, tz, dtz);
  int x = c0.x(), y = c0.y(), z = c0.z();
  int n = lx + ly + lz;
  int axis = -1;
  // An axis without steps left gets t = inf, so the nearest boundary alone picks the axis.
  if (lx == 0) tx = inf;
  if (ly == 0) ty = inf;
  if (lz == 0) tz = inf;
  while (n-- > 0) {
    visit(VoxelCoord(x, y, z), axis);
    if (tx <= ty && tx <= tz) {
      x += sx;
      tx = --lx > 0 ? tx + dtx : inf;
      axis = 0;
    } else if (ty <= tz) {
      y += sy;
      ty = --ly > 0 ? ty + dty : inf;
      axis = 1;
    } else {
      z += sz;
      tz = --lz > 0 ? tz + dtz : inf;
      axis = 2;
    }
  }
}

}  // namespace ndtkit::ndtom
