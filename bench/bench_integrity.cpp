// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_integrity: how often the localizer reports a scan usable (ok or recovered) while it
// is far off. Simulated suburban worlds of several seeds: a 1 m NDT map from drive 1 at its true
// poses, drive 2 positioned on it scan by scan:
//   - clean: from the true start, with the online GNSS;
//   - wrong starts: the true start moved by 1, 2, 5 or 10 m (half along, half across the lidar's
//     x axis) and turned by 0, 10, 40 or 90 degrees of yaw, with and without the online GNSS;
//   - junk: the clean run with scans 30-32 replaced by random points.
// Per condition: scans, usable, usable while more than 1 m off, and flagged (not usable) while
// within 0.3 m; the map-agreement figures (localization/integrity.hpp) of the usable scans.
//   ndtkit_bench_integrity [--seeds 3] [--duration 10] [--threads 2] [--no-map-check] [--json]
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/localization/setup.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/sim/drive.hpp"

using namespace ndtkit;

namespace {

struct Drive {
  std::vector<PointCloud> scans;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> truth;
  std::vector<io::GnssFix> gnss;
};

struct Condition {
  std::string name;
  Eigen::Isometry3d perturb = Eigen::Isometry3d::Identity();
  bool gnss = true;
  bool junk = false;
};

/// Random points in a 120 m x 120 m x 10 m box around the sensor: a scan of nothing.
PointCloud junk_scan(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> xy(-60.0f, 60.0f), z(-2.0f, 8.0f);
  PointCloud c;
  for (int i = 0; i < 20000; ++i) {
    c.xyz.emplace_back(xy(rng), xy(rng), z(rng));
    c.intensity.push_back(0.0f);
  }
  return c;
}

/// One run; appends a row per scan to `rows`.
void run(const registration::NdtTarget& map, const Drive& d, const Condition& c,
         const localization::LocalizerConfig& lc, int threads, std::uint32_t seed,
         nlohmann::json& rows) {
  registration::RegistrationSettings rs;
  rs.num_threads = threads;
  localization::Localizer loc(map, lc, rs, {}, {});
  loc.reset(d.truth[0] * c.perturb, d.stamps[0], d.truth[0].inverse() * d.truth[1],
            d.stamps[1] - d.stamps[0]);
  for (std::size_t k = 0; k < d.scans.size(); ++k) {
    const bool junk = c.junk && k >= 30 && k <= 32;
    const PointCloud scan = junk ? junk_scan(seed * 1000 + std::uint32_t(k)) : d.scans[k];
    const auto fix = c.gnss ? localization::gnss_at(d.gnss, d.stamps[k]) : std::nullopt;
    const localization::ScanEstimate e = loc.step(scan, d.stamps[k], fix);
    const Eigen::Isometry3d E = d.truth[k].inverse() * e.T_map_lidar;
    rows.push_back({{"condition", c.name},
                    {"seed", seed},
                    {"scan", k},
                    {"junk", junk},
                    {"usable", e.ok},
                    {"outcome", localization::to_string(e.outcome)},
                    {"error_m", E.translation().norm()},
                    {"error_deg", lie::deg(lie::rotation_angle(E.linear()))},
                    {"inlier_share", e.agreement.inlier_share},
                    {"nvtl", e.agreement.nvtl},
                    {"correspondence_ratio", e.correspondence_ratio}});
  }
}

std::vector<Condition> conditions() {
  std::vector<Condition> out{{"clean", Eigen::Isometry3d::Identity(), true, false},
                             {"junk", Eigen::Isometry3d::Identity(), true, true}};
  for (const bool gnss : {false, true}) {
    for (const double m : {1.0, 2.0, 5.0, 10.0}) {
      for (const double deg : {0.0, 10.0, 40.0, 90.0}) {
        const double a = m / std::sqrt(2.0);
        out.push_back({fmt::format("start {} m {} deg{}", m, deg, gnss ? " gnss" : ""),
                       lie::pose_from_xyzrpy(a, a, 0.0, 0.0, 0.0, lie::rad(deg)), gnss, false});
      }
    }
  }
  return out;
}

/// Counts per condition, and the agreement quantiles of usable scans near and far.
nlohmann::json summary(const nlohmann::json& rows) {
  std::map<std::string, std::array<std::size_t, 4>> n;  // scans, usable, usable far, flagged near
  std::vector<double> near_share, far_share, near_nvtl, far_nvtl;
  for (const auto& r : rows) {
    auto& c = n[r["condition"].get<std::string>()];
    const bool usable = r["usable"].get<bool>();
    const double err = r["error_m"].get<double>();
    ++c[0];
    c[1] += usable;
    c[2] += usable && err > 1.0;
    c[3] += !usable && err < 0.3 && !r["junk"].get<bool>();
    if (usable && err < 0.3) {
      near_share.push_back(r["inlier_share"]);
      near_nvtl.push_back(r["nvtl"]);
    }
    if (usable && err > 1.0) {
      far_share.push_back(r["inlier_share"]);
      far_nvtl.push_back(r["nvtl"]);
    }
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [name, c] : n) {
    out.push_back({{"condition", name},
                   {"scans", c[0]},
                   {"usable", c[1]},
                   {"usable_over_1m", c[2]},
                   {"flagged_within_0_3m", c[3]}});
    std::fprintf(stderr, "%-26s scans %4zu usable %4zu usable>1m %4zu flagged<0.3m %4zu\n",
                 name.c_str(), c[0], c[1], c[2], c[3]);
  }
  const auto q = [](const std::vector<double>& v, double p) {
    return v.empty() ? 0.0 : eval::percentile(v, p);
  };
  std::fprintf(stderr,
               "usable within 0.3 m: inlier share p0.1 %.3f p1 %.3f p5 %.3f; nvtl p0.1 %.3f p1 "
               "%.3f\nusable over 1 m (%zu): inlier share max %.3f p99 %.3f p50 %.3f; nvtl max "
               "%.3f\n",
               q(near_share, 0.001), q(near_share, 0.01), q(near_share, 0.05), q(near_nvtl, 0.001),
               q(near_nvtl, 0.01), far_share.size(), q(far_share, 1.0), q(far_share, 0.99),
               q(far_share, 0.5), q(far_nvtl, 1.0));
  return {{"conditions", out},
          {"near_inlier_share_p01", q(near_share, 0.001)},
          {"near_inlier_share_p1", q(near_share, 0.01)},
          {"far_inlier_share_max", q(far_share, 1.0)},
          {"far_scans", far_share.size()}};
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 3, threads = 2;
  double duration = 10.0;
  bool json = false, unchecked = false;
  CLI::App app("ndtkit_bench_integrity: scans reported usable while far off");
  app.add_option("--seeds", seeds, "world seeds (the scenario's and the next ones)")
      ->check(CLI::PositiveNumber);
  app.add_option("--duration", duration, "seconds of each drive")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "threads")->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "JSON on stdout (with every scan)");
  app.add_flag("--no-map-check", unchecked,
               "without the map-agreement judgement and the turned starts (min_inlier_share 0, "
               "first_scan_yaw_step_deg 0): the judgement before them");
  CLI11_PARSE(app, argc, argv);
  ndtkit::retain_freed_memory();
  try {
    nlohmann::json rows = nlohmann::json::array();
    sim::Scenario base = sim::load_scenario(NDTKIT_SCENARIO_DIR "/suburban.yaml");
    for (int s = 0; s < seeds; ++s) {
      sim::Scenario sc = base;
      sc.seed = base.seed + static_cast<std::uint32_t>(s);
      for (auto& dr : sc.drives) dr.duration_s = duration;
      const sim::SimulatedDrive feb(sc, 0), jun(sc, 1);
      const registration::NdtTarget map = registration::make_target(
          map::build_ndt_map(feb, io::parse_frame_range("0:", feb.size()), map::NdtMapConfig{},
                             {.min_range_m = 0.5}, threads));
      Drive d;
      for (std::size_t k = 0; k < jun.size(); ++k) {
        d.scans.push_back(jun.scan(k));
        d.stamps.push_back(jun.stamp(k));
        d.truth.push_back(jun.T_lidar0_lidar(k));
      }
      d.gnss = jun.gnss(io::GnssKind::online);
      localization::LocalizerConfig lc;
      if (unchecked) lc.min_inlier_share = lc.first_scan_yaw_step_deg = 0.0;
      for (const Condition& c : conditions()) run(map, d, c, lc, threads, sc.seed, rows);
      std::fprintf(stderr, "seed %u done\n", sc.seed);
    }
    const nlohmann::json s = summary(rows);
    if (json) std::cout << nlohmann::json{{"summary", s}, {"rows", rows}}.dump(1) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
