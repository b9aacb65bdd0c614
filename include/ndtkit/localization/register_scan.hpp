// SPDX-License-Identifier: BSD-3-Clause
// One scan registered to a target, judged as `ndtkit register` and the Python module judge it:
// the fit, how well it fits (Autoware's transform probability, the nearest-voxel likelihood, the
// share of points on a target surface), whether it is a minimum, and the verdict.
#pragma once

#include <Eigen/Geometry>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::localization {

struct RegisterConfig {
  registration::Method method = registration::Method::p2d;
  registration::RegistrationSettings settings;
  registration::SourceConfig source;  ///< P2D points and D2D source cells
  map::NdtMapConfig source_cells;     ///< how D2D source cells are built
  /// D2D from a rough start: source cells of this size first, then source.cell_size_m's, m
  /// (0: one stage).
  double coarse_cell_m = 0.0;
  /// A converged minimum with fewer of the scan's points on the target's surfaces is a wrong
  /// optimum (LocalizerConfig::min_inlier_share).
  double min_inlier_share = 0.6;
};

/// The verdict on a fit, worst first.
enum class Verdict { not_converged, no_minimum, poor_fit, ok };
const char* to_string(Verdict v);  ///< "not_converged", "no_minimum", "poor_fit", "ok"

struct ScanRegistration {
  registration::RegistrationResult result;
  double transform_probability = 0.0;  ///< NDT score per source element (Autoware's)
  double nvtl = 0.0;                   ///< mean best-cell exp(-m^2 / 2) of the scan's points
  double inlier_share = 0.0;           ///< share of the scan's points on a target surface
  bool minimum = false;                ///< the cost's Hessian is positive definite at the result
  Verdict verdict = Verdict::not_converged;
  bool accepted() const { return verdict == Verdict::ok; }
};

/// Registers `scan` (source frame) to `target` from T_target_source `init`. InvalidArgument for an
/// empty scan or a target without cells.
ScanRegistration register_scan(const registration::NdtTarget& target, const PointCloud& scan,
                               const Eigen::Isometry3d& init, const RegisterConfig& config);

}  // namespace ndtkit::localization
