// SPDX-License-Identifier: BSD-3-Clause
// The motion model of the scan-by-scan estimators: a constant velocity smoothed on se(3)
// (core/motion.hpp), measured per scan interval and scaled to any other time step, so that one
// model predicts the next scan and the motion over a sweep.
#pragma once

#include <Eigen/Geometry>
#include <optional>

#include "ndtkit/core/motion.hpp"

namespace ndtkit::tracking {

class MotionModel {
 public:
  /// `velocity_gain`: weight of the newest motion, (0, 1]; `interval_s`: the scan interval the
  /// velocity is kept over (> 0).
  explicit MotionModel(double velocity_gain = 0.5, double interval_s = 0.1);

  /// Forgets the velocity; `motion_per_scan` (T_prev_curr over `interval_s`) seeds it when given.
  void reset(const std::optional<Eigen::Isometry3d>& motion_per_scan, double interval_s);
  bool known() const { return velocity_.known(); }
  /// The smoothed motion over one scan interval, T_prev_curr (identity while unknown).
  const Eigen::Isometry3d& per_scan() const { return velocity_.motion(); }
  double interval_s() const { return interval_s_; }
  /// The motion over `dt_s` at the smoothed velocity: per_scan() scaled on se(3) by
  /// dt_s / interval_s().
  Eigen::Isometry3d over(double dt_s) const { return scaled(per_scan(), dt_s); }
  /// `motion`, measured over interval_s(), scaled in the same way to `dt_s`.
  Eigen::Isometry3d scaled(const Eigen::Isometry3d& motion, double dt_s) const;
  /// A measured T_prev_curr over `dt_s` (> 0; 0: over interval_s()), scaled to interval_s() on
  /// se(3) before it is smoothed in.
  void update(const Eigen::Isometry3d& T_prev_curr, double dt_s = 0.0);

 private:
  SmoothedVelocity velocity_;
  double gain_;
  double interval_s_;
};

}  // namespace ndtkit::tracking
