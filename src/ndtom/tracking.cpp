// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/ndtom/tracking.hpp"

#include <chrono>

#include "ndtkit/core/error.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::ndtom {

registration::NdtTarget make_local_target(const NdtOmMap& map, const Eigen::Vector3d& center,
                                          double radius_m, std::uint32_t min_points,
                                          double min_eigen_ratio) {
  std::vector<registration::Gaussian> cells;
  const double r2 = radius_m * radius_m;
  map.for_each_cell([&](const CellView& c) {
    if (!c.occupied() || c.count < min_points) return;
    if ((c.mean.head<2>() - center.head<2>()).squaredNorm() > r2) return;
    registration::Gaussian g;
    if (registration::make_gaussian(c.mean, c.cov, min_eigen_ratio,
                                    static_cast<std::uint32_t>(c.count), 0, g)) {
      cells.push_back(g);
    }
  });
  return registration::NdtTarget(std::move(cells), map.resolution());
}

NdtOmTracker::NdtOmTracker(NdtOmConfig map_config, TrackingConfig config,
                           const Eigen::Isometry3d& T_map_lidar0)
    : map_(map_config), config_(config), T_first_(T_map_lidar0), velocity_(config.velocity_gain) {}

void NdtOmTracker::relocalize(const Eigen::Isometry3d& T_map_lidar_last) {
  if (poses_.empty()) throw InvalidArgument("NdtOmTracker::relocalize: no scan tracked yet");
  poses_.back() = T_map_lidar_last;
}

TrackedScan NdtOmTracker::track(const PointCloud& raw,
                                const std::optional<Eigen::Isometry3d>& T_prev_curr) {
  using Clock = std::chrono::steady_clock;
  TrackedScan out;
  const Eigen::Isometry3d motion = T_prev_curr ? *T_prev_curr : velocity_.motion();
  // The motion over one sweep, at the same velocity.
  const double sweep =
      config_.scan_interval_s > 0 ? config_.sweep_period_s / config_.scan_interval_s : 0.0;
  PointCloud scan = raw;
  if (config_.sweep_period_s > 0) {
    deskew(scan, lie::se3_exp(sweep * lie::se3_log(motion)), config_.sweep_period_s,
           config_.registration.num_threads);
  }
  if (poses_.empty()) {
    out.T_map_lidar = T_first_;
    if (T_prev_curr) velocity_.update(*T_prev_curr);
  } else {
    const Eigen::Isometry3d guess = poses_.back() * motion;
    const auto t0 = Clock::now();
    const registration::NdtTarget target =
        make_local_target(map_, guess.translation(), config_.target_radius_m);
    const registration::GatedRegistration r = registration::align_d2d_gated(
        target, scan, guess, config_.source, map::NdtMapConfig{}, config_.registration,
        config_.max_correction_m, config_.max_correction_deg);
    out.registration = r.result;
    out.rejected = r.rejected;
    out.T_map_lidar = r.T;
    if (!out.rejected || !velocity_.known())
      velocity_.update(poses_.back().inverse() * out.T_map_lidar);
    out.register_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
  const auto t1 = Clock::now();
  map_.insert_scan(registration::range_filtered(scan, config_.source.min_range_m), out.T_map_lidar);
  out.insert_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
  poses_.push_back(out.T_map_lidar);
  return out;
}

}  // namespace ndtkit::ndtom
