// SPDX-License-Identifier: BSD-3-Clause
// The motion model shared by the scan-by-scan estimators (local-map odometry, NDT-OM tracking):
// a constant velocity smoothed on se(3), and the gate that rejects implausible corrections.
#pragma once

#include <Eigen/Geometry>

#include "ndtkit/core/lie.hpp"

namespace ndtkit {

/// T_prev_curr between consecutive scans, exponentially smoothed on se(3). The velocity also
/// deskews the next scan; an unsmoothed estimate feeds its own error back through the deskew
/// (an oscillation that grows on D2D, measured in docs/localmap.md).
class SmoothedVelocity {
 public:
  explicit SmoothedVelocity(double gain = 0.5) : gain_(gain) {}
  const Eigen::Isometry3d& motion() const { return motion_; }
  bool known() const { return known_; }
  /// The first measurement is taken as it is; later ones with weight `gain`.
  void update(const Eigen::Isometry3d& measured) {
    motion_ =
        known_
            ? lie::se3_exp(gain_ * lie::se3_log(measured) + (1.0 - gain_) * lie::se3_log(motion_))
            : measured;
    known_ = true;
  }

 private:
  double gain_;
  Eigen::Isometry3d motion_ = Eigen::Isometry3d::Identity();
  bool known_ = false;
};

/// True if `estimate` moves `predicted` by at most max_m metres and max_deg degrees.
inline bool correction_within(const Eigen::Isometry3d& predicted, const Eigen::Isometry3d& estimate,
                              double max_m, double max_deg) {
  const Eigen::Isometry3d c = predicted.inverse() * estimate;
  return c.translation().norm() <= max_m &&
         Eigen::AngleAxisd(c.linear()).angle() * 180.0 / M_PI <= max_deg;
}

}  // namespace ndtkit
