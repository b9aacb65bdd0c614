// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/tracking/motion_model.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"

namespace ndtkit::tracking {

MotionModel::MotionModel(double velocity_gain, double interval_s)
    : velocity_(velocity_gain), gain_(velocity_gain), interval_s_(interval_s) {
  if (!(velocity_gain > 0.0 && velocity_gain <= 1.0)) {
    throw ConfigError(fmt::format("velocity_gain: must be in (0, 1], got {}", velocity_gain));
  }
  if (!(interval_s > 0.0)) {
    throw ConfigError(fmt::format("scan interval: must be > 0 s, got {}", interval_s));
  }
}

void MotionModel::reset(const std::optional<Eigen::Isometry3d>& motion_per_scan,
                        double interval_s) {
  if (!(interval_s > 0.0)) {
    throw InvalidArgument(fmt::format("MotionModel::reset: interval {} s is not > 0", interval_s));
  }
  velocity_ = SmoothedVelocity(gain_);
  if (motion_per_scan) velocity_.update(*motion_per_scan);
  interval_s_ = interval_s;
}

Eigen::Isometry3d MotionModel::scaled(const Eigen::Isometry3d& motion, double dt_s) const {
  // Always through se(3), also where dt_s == interval_s (`motion` up to rounding): one rule.
  return lie::se3_exp(lie::se3_log(motion) * (dt_s / interval_s_));
}

void MotionModel::update(const Eigen::Isometry3d& T_prev_curr, double dt_s) {
  // A motion over another interval (a dropped scan, stamp jitter) is scaled to the model's own
  // before it is smoothed in: a two-scan motion blended into a one-scan velocity as it is would
  // under-predict the next scan by a quarter of its motion.
  if (dt_s > 0.0 && std::abs(dt_s - interval_s_) > 1e-9) {
    velocity_.update(lie::se3_exp(lie::se3_log(T_prev_curr) * (interval_s_ / dt_s)));
  } else {
    velocity_.update(T_prev_curr);
  }
}

}  // namespace ndtkit::tracking
