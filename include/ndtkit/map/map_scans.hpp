// SPDX-License-Identifier: BSD-3-Clause
// The posed, motion-compensated, filtered scans of a sequence in the map frame: what every map
// builder (NDT, EA-NDT) consumes, loaded in parallel and handed over in frame order.
#pragma once

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstddef>
#include <functional>
#include <vector>

#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/filters/weather.hpp"
#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::map {

struct BuildReport {
  std::size_t scans = 0;
  std::size_t points_in = 0;    ///< points read
  std::size_t points_used = 0;  ///< after range filter and drops
  std::size_t dropped_non_finite = 0;
  std::size_t dropped_out_of_range = 0;  ///< io::ReadReport::dropped_out_of_range
};

/// Called after each scan with (done, total); must be cheap. Never called concurrently.
using Progress = std::function<void(std::size_t, std::size_t)>;

struct ScanFilter {
  double min_range_m = 0.5;     ///< points closer to the sensor are skipped, metres
  double sweep_period_s = 0.1;  ///< sweep duration for motion compensation, seconds
  /// Labelled scans: skip points of transient classes (semantic_kitti::is_transient).
  bool drop_transient = true;
  /// Strip labels from the output (the map is then built as if the scans were unlabelled).
  bool keep_labels = true;
  /// Remove snow and rain returns by DROR (filters/weather.hpp) in the sensor frame, before
  /// motion compensation: what keeps precipitation out of maps from unlabelled scans.
  bool weather_filter = false;
  filters::DrorConfig dror{};
};

/// The scan without its points of transient classes; unlabelled scans are returned unchanged.
PointCloud without_transient(const PointCloud& scan);

/// Scan `frame` of `seq` in the map frame ("lidar0", io/scan_source.hpp) at its reference pose:
/// read, motion-compensated when it has per-point times (the motion between its pose and the next
/// one, the previous one for the last scan, spread over one sweep), filtered by `filter` (DROR
/// first, when on).
/// What the reader dropped comes back in `read`.
PointCloud load_map_scan(const io::ScanSource& seq, std::size_t frame, const ScanFilter& filter,
                         io::ReadReport* read = nullptr);

/// Loads the scans of `frames` in parallel batches (num_threads), turns each into a partial
/// result with make(const PointCloud& cloud_map) -> P (in parallel), and hands the partials to
/// merge(P&&) in frame order, so the result is the same for any thread count.
template <typename Make, typename Merge>
void accumulate_map_scans(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                          const ScanFilter& filter, int num_threads, Make&& make, Merge&& merge,
                          BuildReport* report = nullptr, const Progress& progress = {}) {
  using Partial = decltype(make(std::declval<const PointCloud&>()));
  BuildReport rep;
  const std::size_t threads = static_cast<std::size_t>(std::max(1, num_threads));
  const std::size_t batch = threads * 2;
  tbb::task_arena arena(static_cast<int>(threads));
  for (std::size_t start = 0; start < frames.size(); start += batch) {
    const std::size_t n = std::min(batch, frames.size() - start);
    std::vector<Partial> partial(n);
    std::vector<io::ReadReport> reads(n);
    std::vector<std::size_t> used(n, 0);
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, n, [&](std::size_t k) {
        const PointCloud cloud = load_map_scan(seq, frames[start + k], filter, &reads[k]);
        used[k] = cloud.size();
        partial[k] = make(cloud);
      });
    });
    for (std::size_t k = 0; k < n; ++k) {
      merge(std::move(partial[k]));
      rep.points_in += reads[k].points_read;
      rep.dropped_non_finite += reads[k].dropped_non_finite;
      rep.dropped_out_of_range += reads[k].dropped_out_of_range;
      rep.points_used += used[k];
      ++rep.scans;
      if (progress) progress(rep.scans, frames.size());
    }
  }
  if (report) *report = rep;
}

}  // namespace ndtkit::map
