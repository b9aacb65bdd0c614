// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/types.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/threads.hpp"

namespace ndtkit::registration {

void RegistrationSettings::validate() const {
  const auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw ConfigError(fmt::format("{}: must be a positive number, got {}", name, v));
    }
  };
  if (max_iterations < 1) {
    throw ConfigError(fmt::format("max_iterations: must be >= 1, got {}", max_iterations));
  }
  positive(translation_tolerance_m, "translation_tolerance_m");
  positive(rotation_tolerance_rad, "rotation_tolerance_rad");
  positive(max_step_m, "max_step_m");
  positive(max_step_rad, "max_step_rad");
  if (!(outlier_ratio > 0.0 && outlier_ratio < 1.0)) {
    throw ConfigError(fmt::format("outlier_ratio: must be in (0, 1), got {}", outlier_ratio));
  }
  if (!(armijo_c1 > 0.0 && armijo_c1 < 0.5)) {
    throw ConfigError(fmt::format("armijo_c1: must be in (0, 0.5), got {}", armijo_c1));
  }
  if (max_line_search_steps < 1) {
    throw ConfigError(
        fmt::format("max_line_search_steps: must be >= 1, got {}", max_line_search_steps));
  }
  if (coarse_stride < 1) {
    throw ConfigError(fmt::format("coarse_stride: must be >= 1, got {}", coarse_stride));
  }
  if (!valid_thread_count(num_threads)) {
    throw ConfigError(
        fmt::format("num_threads: must be in [1, {}], got {}", kMaxThreads, num_threads));
  }
}

const char* to_string(ClassMatch m) {
  switch (m) {
    case ClassMatch::off:
      return "off";
    case ClassMatch::hard:
      return "hard";
    case ClassMatch::soft:
      break;
  }
  return "soft";
}

const char* to_string(D2dMatch m) {
  switch (m) {
    case D2dMatch::sum:
      return "sum";
    case D2dMatch::best:
      return "best";
    case D2dMatch::soft:
      break;
  }
  return "soft";
}

D2dMatch d2d_match_from_string(const std::string& s) {
  if (s == "sum") return D2dMatch::sum;
  if (s == "best") return D2dMatch::best;
  if (s == "soft") return D2dMatch::soft;
  throw ConfigError(fmt::format("d2d_match: must be sum, best or soft, got {}", s));
}

const char* to_string(Method m) { return m == Method::p2d ? "p2d" : "d2d"; }

Method method_from_string(const std::string& s) {
  if (s == "p2d") return Method::p2d;
  if (s == "d2d") return Method::d2d;
  throw ConfigError(fmt::format("method: must be p2d or d2d, got {}", s));
}

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::converged:
      return "converged";
    case StopReason::max_iterations:
      return "max_iterations";
    case StopReason::no_correspondences:
      return "no_correspondences";
    case StopReason::line_search_failed:
      return "line_search_failed";
  }
  return "unknown";
}

GaussConstants gauss_constants(double cell_size_m, double outlier_ratio) {
  // Magnusson 2009 Eq. 6.8: c1, c2 from the outlier ratio and the cell volume.
  const double c1 = 10.0 * (1.0 - outlier_ratio);
  const double c2 = outlier_ratio / (cell_size_m * cell_size_m * cell_size_m);
  const double d3 = -std::log(c2);
  GaussConstants g;
  g.d1 = -std::log(c1 + c2) - d3;
  g.d2 = -2.0 * std::log((-std::log(c1 * std::exp(-0.5) + c2) - d3) / g.d1);
  return g;
}

Eigen::Isometry3d apply_perturbation(const Eigen::Isometry3d& T, const Vector6d& delta) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = lie::so3_exp(delta.tail<3>()) * T.linear();
  out.translation() = T.translation() + delta.head<3>();
  return out;
}

}  // namespace ndtkit::registration
