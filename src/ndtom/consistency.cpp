// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/ndtom/consistency.hpp"

#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/ndtom/sensor_model.hpp"

namespace ndtkit::ndtom {
namespace {

// The same isotropic floor as the sensor model, so single-point cells compare sensibly.
Eigen::Matrix3d floored(const Eigen::Matrix3d& P, double res) { return P + covariance_floor(res); }

}  // namespace

ConsistencyScore consistency_score(const NdtOmMap& gt, const NdtOmMap& map) {
  if (std::abs(gt.resolution() - map.resolution()) > 1e-9) {
    throw InvalidArgument("consistency_score: the maps have different resolutions");
  }
  const double res = gt.resolution();
  ConsistencyScore r;
  double sum = 0.0, norm = 0.0, l2_sum = 0.0;
  gt.for_each_cell([&](const CellView& g) {
    ++r.gt_cells;
    const bool g_occ = g.occupied();
    norm += g_occ ? 1.0 : (g.logodds < 0.0f ? 1.0 : -1.0);  // s(c_gt, c_gt)
    CellView c;
    if (!map.cell(g.coord, c)) {
      ++r.unobserved;
      sum -= 1.0;
      return;
    }
    const bool c_occ = c.occupied();
    if (g_occ && c_occ) {
      const double l2 = l2_similarity(g.mean, floored(g.cov, res), c.mean, floored(c.cov, res));
      sum += l2;
      l2_sum += l2;
      ++r.both_occupied;
    } else if (!g_occ && !c_occ && g.logodds < 0.0f && c.logodds < 0.0f) {
      sum += 1.0;
      ++r.both_free;
    } else {
      sum -= 1.0;
      ++r.disagree;
    }
  });
  r.score = norm > 0 ? sum / norm : 0.0;
  r.mean_l2 = r.both_occupied > 0 ? l2_sum / r.both_occupied : 0.0;
  return r;
}

double scan_consistency(const NdtOmMap& m, const PointCloud& scan, const Eigen::Isometry3d& T,
                        std::uint32_t min_points) {
  map::NdtMapConfig cfg;
  cfg.cell_size_m = m.resolution();
  cfg.min_points_per_cell = std::max<std::uint32_t>(min_points, 1);
  map::NdtMap scan_ndt(cfg);
  scan_ndt.insert(scan, T);
  const double inv = 1.0 / m.resolution();
  double sum = 0.0;
  std::size_t n = 0;
  for (const map::CellStats& s : scan_ndt.cells()) {
    if (s.count < cfg.min_points_per_cell) continue;
    ++n;
    CellView c;
    if (!m.cell(voxel_coord(s.mean, inv), c) || !c.occupied()) continue;
    sum += l2_similarity(s.mean, floored(s.covariance(), m.resolution()), c.mean,
                         floored(c.cov, m.resolution()));
  }
  return n > 0 ? sum / n : 0.0;
}

}  // namespace ndtkit::ndtom
