// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_weather: how well DROR (filters/weather.hpp) separates snow and rain returns from
// surface returns on a labelled drive (the simulator labels precipitation returns 1, outlier).
//   ndtkit_bench_weather --sequence DIR [--frames A:B[:STEP]] [--threads N] [--json]
// Prints true_kept_pct (surface returns kept), spurious_removed_pct (precipitation returns
// removed), both within max_range_m and overall, and the time per scan.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/filters/weather.hpp"
#include "ndtkit/io/kitti.hpp"

using namespace ndtkit;

int main(int argc, char** argv) {
  std::string sequence, frames = "0:";
  bool json = false;
  int threads = 1;
  filters::DrorConfig cfg;
  CLI::App app("ndtkit_bench_weather: DROR on a labelled drive");
  app.add_option("--sequence", sequence, "labelled sequence")->required();
  app.add_option("--frames", frames, "scans, A:B[:STEP]");
  app.add_option("--threads", threads, "threads of the filter")->check(CLI::Range(1, 64));
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  ndtkit::retain_freed_memory();  // as the ndtkit program does
  try {
    const io::KittiSequence seq(sequence);
    if (!seq.has_labels())
      throw std::runtime_error(sequence + ": needs labels/ to score the filter");
    std::size_t surface = 0, surface_kept = 0, spurious = 0, spurious_removed = 0;
    std::vector<double> ms;
    std::size_t tested = 0, exact = 0;
    for (const auto f : io::parse_frame_range(frames, seq.size())) {
      const PointCloud scan = seq.scan(f);
      filters::DrorReport rep;
      const auto keep = filters::dror_keep(scan, cfg, &rep, threads);
      ms.push_back(rep.time_ms);
      tested += rep.tested;
      exact += rep.exact_queries;
      for (std::size_t i = 0; i < scan.size(); ++i) {
        const bool snow = Label::semantic(scan.label[i]) == 1;
        (snow ? spurious : surface) += 1;
        if (snow && !keep[i]) ++spurious_removed;
        if (!snow && keep[i]) ++surface_kept;
      }
    }
    std::sort(ms.begin(), ms.end());
    const auto q = [&](double p) { return eval::percentile(ms, p); };
    const nlohmann::json j{
        {"sequence", sequence},
        {"scans", ms.size()},
        {"threads", threads},
        {"surface_returns", surface},
        {"precipitation_returns", spurious},
        {"true_kept_pct", surface ? 100.0 * surface_kept / surface : 100.0},
        {"spurious_removed_pct", spurious ? 100.0 * spurious_removed / spurious : 100.0},
        {"ms_median", q(0.5)},
        {"ms_p95", q(0.95)},
        {"max_range_m", cfg.max_range_m},
        {"tested", tested},
        {"exact_queries", exact}};
    if (json) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf(
          "%zu scans: surface returns kept %.3f %% of %zu, precipitation removed %.2f %% of "
          "%zu, %.1f ms median / %.1f ms p95 per scan\n",
          ms.size(), j["true_kept_pct"].get<double>(), surface,
          j["spurious_removed_pct"].get<double>(), spurious, q(0.5), q(0.95));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
