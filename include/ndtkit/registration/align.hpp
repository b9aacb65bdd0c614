// SPDX-License-Identifier: BSD-3-Clause
// Scan registration entry points: P2D-NDT (points to a target NDT) and D2D-NDT (source NDT cells
// to a target NDT, with independent source and target cell sizes, ROADVIEW D5.7 §3.3.2).
#pragma once

#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::registration {

/// Newton's method with an Armijo line search on evaluate_p2d. With settings.coarse_stride > 1 it
/// first converges on every coarse_stride-th point (one leaf per point, half the rotation step,
/// ten times looser tolerances), then refines
/// on all points (iterations, evaluations and time are summed over both stages).
RegistrationResult align_p2d(const NdtTarget& target, std::span<const Eigen::Vector3d> points,
                             const Eigen::Isometry3d& T_target_source_init,
                             const RegistrationSettings& settings = {});

/// Newton's method with an Armijo line search on evaluate_d2d.
RegistrationResult align_d2d(const NdtTarget& target, std::span<const Gaussian> source,
                             const Eigen::Isometry3d& T_target_source_init,
                             const RegistrationSettings& settings = {});

/// D2D of a scan (lidar frame) from a rough start, coarse to fine with ROADVIEW D5.7's asymmetric
/// cells: source cells of coarse_cell_m first, their terms summed (D2dMatch::sum, the widest
/// basin), then `source`'s cells with `settings` from where the coarse stage ends (from `init` if
/// it found no correspondence). With coarse_cell_m <= source.cell_size_m it is one align_d2d.
/// Iterations, evaluations and registration time are summed over both stages. Both sets of cells
/// come from prepare_d2d_source_pyramid (coarse cells of a whole multiple merged, not rebuilt).
/// Measured on 52 simulated scans from 0.3 m / 1 deg (docs/BENCHMARK.md): 4 m then 2 m ends
/// every scan within 2 cm; 2 m cells alone leave 7 of them 0.17-0.89 m along the road.
RegistrationResult align_d2d_coarse_to_fine(const NdtTarget& target, const PointCloud& scan,
                                            const SourceConfig& source,
                                            const map::NdtMapConfig& cells,
                                            const Eigen::Isometry3d& init,
                                            const RegistrationSettings& settings,
                                            double coarse_cell_m);

/// D2D of a scan (lidar frame) to `target` from the prediction, as scan-by-scan estimators use it:
/// the scan's source NDT (prepare_d2d_source with `cells`), align_d2d, and a gate. The result is
/// `rejected`, and T is the prediction, when the target or the source is empty or the estimate
/// moves the prediction by more than max_correction_m / max_correction_deg.
struct GatedRegistration {
  RegistrationResult result;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  bool rejected = false;
};
GatedRegistration align_d2d_gated(const NdtTarget& target, const PointCloud& scan,
                                  const Eigen::Isometry3d& predicted, const SourceConfig& source,
                                  const map::NdtMapConfig& cells,
                                  const RegistrationSettings& settings, double max_correction_m,
                                  double max_correction_deg);

/// Finite points of a cloud as doubles (the P2D source).
std::vector<Eigen::Vector3d> to_points(const PointCloud& cloud);

}  // namespace ndtkit::registration
