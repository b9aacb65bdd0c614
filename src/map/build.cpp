// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/build.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>

namespace ndtkit::map {

NdtMap build_ndt_map(const io::KittiSequence& seq, const std::vector<std::size_t>& frames,
                     const NdtMapConfig& config, double min_range_m, int num_threads,
                     BuildReport* report, const Progress& progress) {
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
        const PointCloud scan = seq.scan(f, &reads[k]);
        const Isometry3d& T = seq.T_lidar0_lidar(f);
        for (std::size_t i = 0; i < scan.size(); ++i) {
          const Eigen::Vector3d p = scan.xyz[i].cast<double>();
          if (p.squaredNorm() < min_r2) continue;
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
