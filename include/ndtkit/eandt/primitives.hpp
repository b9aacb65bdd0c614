// SPDX-License-Identifier: BSD-3-Clause
// Primitive extraction (ROADVIEW D5.7 §3.2.3): normals from the 26 neighbouring voxels, RANSAC
// normal-plane fitting repeated until an instance is exhausted, vertical-ish cylinders for poles
// and trunks, and the observed-area estimates that fix the number of cells (§3.2.4).
#pragma once

#include <tsl/robin_map.h>

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "ndtkit/core/voxel_key.hpp"
#include "ndtkit/eandt/config.hpp"
#include "ndtkit/map/cell_stats.hpp"

namespace ndtkit::eandt {

/// n . x + d = 0 with |n| = 1.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  double distance(const Eigen::Vector3d& p) const { return std::abs(normal.dot(p) + d); }
};

struct CylinderModel {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< a point on the axis
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit direction
  double radius = 0.0;
  double rms_m = 0.0;  ///< RMS radial residual of the fitted elements
};

/// Voxel means of one instance with their point counts and normals.
struct InstancePoints {
  std::vector<Eigen::Vector3d> pos;
  std::vector<std::uint32_t> weight;
  std::vector<Eigen::Vector3d> normal;  ///< zero when a voxel has too few neighbours
};

/// Normal of every voxel from the weighted covariance of itself and its occupied 26 neighbours
/// (3x3x3 voxels, ROADVIEW D5.7 §3.2.3); zero where fewer than three voxels are occupied.
/// `index` maps packed voxel keys to positions in pos/weight.
std::vector<Eigen::Vector3d> voxel_normals(
    std::span<const std::uint64_t> keys, std::span<const Eigen::Vector3d> pos,
    std::span<const std::uint32_t> weight,
    const tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash>& index);

struct PlaneParams {
  double distance_m = 0.15;  ///< d_l
  double alpha = 0.7853981633974483;
  AlphaReading reading = AlphaReading::max_angle;
  int iterations = 200;
  std::uint32_t min_points = 30;   ///< a plane's inlier weight (points) must reach this
  std::size_t min_elements = 3;    ///< and its inlier count (voxels)
  std::size_t score_sample = 500;  ///< hypotheses are scored on this many sampled elements

  /// Cosines derived from alpha and distance_m for the inlier test; call after changing them.
  void update_derived();
  double cos_alpha = 0.7071067811865476;  ///< max_angle: cos(alpha)
  double cos_outer = 0.0;  ///< pcl_weight: angles beyond distance_m / alpha never pass
  double cos_inner = 1.0;  ///< pcl_weight: angles within distance_m always pass (if d < d_l)
};

/// Whether element i with normal n_i (possibly zero) is an inlier of `plane` (see AlphaReading).
bool is_plane_inlier(const Plane& plane, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                     const PlaneParams& params);

struct PlaneFit {
  Plane plane;
  std::vector<std::uint32_t> members;  ///< indices into the instance
  std::uint64_t weight = 0;
};

/// RANSAC normal-plane fitting repeated on what remains until no plane reaches min_points and
/// min_elements
/// (each plane least-squares refined on its inliers); `rest` receives the unexplained elements.
/// Adaptive: a round stops once a better plane is unlikely (99 % confidence).
std::vector<PlaneFit> extract_planes(const InstancePoints& inst,
                                     std::span<const std::uint32_t> subset,
                                     const PlaneParams& params, std::mt19937_64& rng,
                                     std::vector<std::uint32_t>* rest);

/// Weighted least-squares plane through points (PCA); `normal` of the result points to +z or,
/// for vertical planes, has a non-negative first non-zero coordinate.
Plane fit_plane(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> weight,
                std::span<const std::uint32_t> subset);

/// Cylinder along the principal axis of the points of `voxels` (their exact moments): a Kasa
/// circle fit on the voxel moments in the plane orthogonal to the axis, refined by Gauss-Newton
/// on each voxel's RMS radius. Returns false when the points are not elongated or the fit fails.
bool fit_cylinder(std::span<const map::CellStats> voxels, CylinderModel& out);

/// Observed area of elements on a plane: occupied raster cells (edge raster_m) of their
/// projections onto the plane, times raster_m^2.
double plane_area(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> subset,
                  const Plane& plane, double raster_m);

/// Observed area of elements on a cylinder: occupied cells of the unrolled surface (arc length,
/// height) of edge raster_m.
double cylinder_area(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> subset,
                     const CylinderModel& cyl, double raster_m);

}  // namespace ndtkit::eandt
