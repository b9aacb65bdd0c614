// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/build.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>

#include "ndtkit/core/lie.hpp"

namespace ndtkit::map {

bool is_transient_class(std::uint16_t c) {
  return c == 1 || (c >= 10 && c <= 32) || (c >= 252 && c <= 259);
}

NdtMap build_ndt_map(const io::KittiSequence& seq, const std::vector<std::size_t>& frames,
                     const NdtMapConfig& config, double min_range_m, int num_threads,
                     BuildReport* report, const Progress& progress, double sweep_period_s) {
  NdtMap map(config, "lidar0");
  BuildReport rep;
  const double min_r2 = min_range_m * min_range_m;
  const std::size_t batch = static_cast<std::size_t>(std::max(1, num_threads)) * 2;
  tbb::task_arena arena(std::max(1, num_threads));
  for (std::size_t start = 0; start < frames.size(); start += batch) {
    const std::size_t n = std::min(batch, frames.size() - start);
    std::vector<NdtMap> partial(n, NdtMap(config, "lidar0"));
    std::vector<io::ReadReport> reads(n);
    std::vector<std::size_t> used(n, 0);
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, n, [&](std::size_t k) {
        const std::size_t f = frames[start + k];
        PointCloud scan = seq.scan(f, &reads[k]);
        const Isometry3d& T = seq.T_lidar0_lidar(f);
        if (scan.has_time() && seq.size() > 1) {
          const bool last = f + 1 >= seq.size();
          const std::size_t g = last ? f - 1 : f + 1;
          // Motion from this sweep start to the neighbour's, as T_f^-1 T_g (forward in time).
          const Isometry3d step = last ? seq.T_lidar0_lidar(g).inverse() * T
                                       : T.inverse() * seq.T_lidar0_lidar(g);
          const double dt = std::abs(seq.time(std::max(f, g)).value_or(0.1 * std::max(f, g)) -
                                     seq.time(std::min(f, g)).value_or(0.1 * std::min(f, g)));
          const double k_sweep = dt > 0.0 ? sweep_period_s / dt : 1.0;
          scan = deskewed(scan, lie::se3_exp(lie::se3_log(step) * k_sweep), sweep_period_s);
        }
        for (std::size_t i = 0; i < scan.size(); ++i) {
          const Eigen::Vector3d p = scan.xyz[i].cast<double>();
          if (p.squaredNorm() < min_r2) continue;
          if (scan.has_labels() && is_transient_class(Label::semantic(scan.label[i]))) continue;
          partial[k].insert_point(T * p, scan.intensity[i]);
          ++used[k];
        }
      });
    });
    for (std::size_t k = 0; k < n; ++k) {  // frame order: deterministic
      map.merge(partial[k]);
      rep.points_in += reads[k].points_read;
      rep.dropped_non_finite += reads[k].dropped_non_finite;
      rep.points_used += used[k];
      ++rep.scans;
      if (progress) progress(rep.scans, frames.size());
    }
  }
  if (report) *report = rep;
  return map;
}

}  // namespace ndtkit::map
