// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localization/register_scan.hpp"

#include <Eigen/Eigenvalues>

#include "ndtkit/core/error.hpp"
#include "ndtkit/localization/integrity.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::localization {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::not_converged:
      return "not_converged";
    case Verdict::no_minimum:
      return "no_minimum";
    case Verdict::poor_fit:
      return "poor_fit";
    case Verdict::ok:
      return "ok";
  }
  return "?";
}

ScanRegistration register_scan(const registration::NdtTarget& target, const PointCloud& scan,
                               const Eigen::Isometry3d& init, const RegisterConfig& cfg) {
  if (scan.empty()) throw InvalidArgument("register: the source cloud is empty");
  if (target.size() == 0) throw InvalidArgument("register: the target has no usable NDT cell");
  ScanRegistration out;
  registration::RegistrationResult& r = out.result;
  if (cfg.method == registration::Method::p2d) {
    const auto pts = registration::prepare_p2d_source(scan, cfg.source);
    r = registration::align_p2d(target, pts, init, cfg.settings);
  } else {
    r = registration::align_d2d_coarse_to_fine(target, scan, cfg.source, cfg.source_cells, init,
                                               cfg.settings, cfg.coarse_cell_m);
  }
  out.transform_probability = r.num_source ? r.score / double(r.num_source) : 0.0;
  const MapAgreement a = map_agreement(
      target, registration::range_filtered(scan, cfg.source.min_range_m), r.T_target_source);
  out.nvtl = a.nvtl;
  out.inlier_share = a.inlier_share;
  const Eigen::SelfAdjointEigenSolver<registration::Matrix6d> eig(r.H);
  out.minimum = eig.eigenvalues().minCoeff() > 0.0;
  // An optimum where most of the scan lies off the target's surfaces (from a start 120 degrees
  // off, say) is a wrong one.
  out.verdict = !r.converged                              ? Verdict::not_converged
                : !out.minimum                            ? Verdict::no_minimum
                : out.inlier_share < cfg.min_inlier_share ? Verdict::poor_fit
                                                          : Verdict::ok;
  return out;
}

}  // namespace ndtkit::localization
