// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localization/integrity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ndtkit::localization {

MapAgreement map_agreement(const registration::NdtTarget& map, const PointCloud& scan,
                           const Eigen::Isometry3d& T_map_lidar, const AgreementConfig& config) {
  MapAgreement a;
  const std::size_t n = scan.size();
  if (n == 0 || config.max_points == 0) return a;
  const std::size_t stride = (n + config.max_points - 1) / config.max_points;  // >= 1
  const registration::NeighbourView view = map.neighbours(config.neighbourhood);
  std::size_t inliers = 0;
  double likelihood = 0.0;
  for (std::size_t i = 0; i < n; i += stride) {
    const Eigen::Vector3d p = T_map_lidar * scan.xyz[i].cast<double>();
    double best = std::numeric_limits<double>::infinity();
    view.for_each(p, [&](const registration::Gaussian& g) {
      const Eigen::Vector3d d = p - g.mean;
      best = std::min(best, d.dot(g.icov * d));
    });
    ++a.points;
    if (best <= config.inlier_d2) ++inliers;
    if (std::isfinite(best)) likelihood += std::exp(-0.5 * best);
  }
  a.inlier_share = static_cast<double>(inliers) / static_cast<double>(a.points);
  a.nvtl = likelihood / static_cast<double>(a.points);
  return a;
}

}  // namespace ndtkit::localization
