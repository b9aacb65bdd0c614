// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/tracking/preprocess.hpp"

#include <fmt/format.h>

#include "ndtkit/core/error.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/source.hpp"

namespace ndtkit::tracking {

void PreprocessConfig::validate() const {
  if (!(sweep_period_s > 0.0)) {
    throw ConfigError(fmt::format("sweep_period_s: must be > 0, got {}", sweep_period_s));
  }
  if (!(min_range_m >= 0.0)) {
    throw ConfigError(fmt::format("min_range_m: must be >= 0, got {}", min_range_m));
  }
  try {  // also when the filter is off: a configuration file may switch it on later
    dror.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(std::string("dror_") + e.what());
  }
}

const PointCloud& preprocess_scan(const PointCloud& raw, const PreprocessConfig& cfg,
                                  const std::optional<Eigen::Isometry3d>& T_start_end,
                                  int num_threads, PointCloud& work) {
  // A copy of a 120 k-point scan is about 0.5 ms: `scan` stays `raw` until a stage changes it.
  const PointCloud* scan = &raw;
  if (cfg.weather_filter) {
    work = filters::dror_filter(*scan, cfg.dror, nullptr, num_threads);
    scan = &work;
  }
  if (cfg.drop_transient && scan->has_labels()) {
    work = map::without_transient(*scan);
    scan = &work;
  }
  if (cfg.deskew && T_start_end && scan->has_time()) {
    if (scan != &work) work = *scan;  // in place where an earlier stage made the copy
    deskew(work, *T_start_end, cfg.sweep_period_s, num_threads);
    scan = &work;
  }
  if (cfg.min_range_m > 0.0) {
    work = registration::range_filtered(*scan, cfg.min_range_m);
    scan = &work;
  }
  return *scan;
}

}  // namespace ndtkit::tracking
