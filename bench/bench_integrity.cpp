// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_integrity: how often the localizer reports a scan usable (ok or recovered) while it
// is far off. Simulated suburban worlds of several seeds: a 1 m NDT map from drive 1 at its true
// poses, drive 2 positioned on it scan by scan:
//   - clean: from the true start, with the online GNSS;
//   - wrong starts: the true start moved by 1, 2, 5 or 10 m (half along, half across the lidar's
//     x axis) and turned by 0, 10, 40 or 90 degrees of yaw, with and without the online GNSS;
//   - junk: the clean run with scans 30-32 replaced by random points;
//   - stale: scans 50-52 are scan 49 again (a driver that repeats its last sweep);
//   - swapped: scans 60 and 61 arrive in each other's place, with their stamps;
//   - gnss outlier: the fixes at scans 40 and 70 moved by 150 m and 40 m;
//   - gyro, gyro outlier and gyro burst: the clean run with the drive's gyro, and with one gyro
//     sample, or five in a row, of 20 rad/s in the interval before scan 45.
// Per condition: scans, usable, usable while more than 1 m off, flagged (not usable) while
// within 0.3 m, and how often the reported 3 sigma (each axis) covers the true error of a usable
// scan; the map-agreement figures (localization/integrity.hpp) of the usable scans.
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
  std::vector<io::ImuSample> imu;
};

enum class Fault { none, junk, stale, swapped, gnss_outlier, gyro, gyro_outlier, gyro_burst };

struct Condition {
  std::string name;
  Eigen::Isometry3d perturb = Eigen::Isometry3d::Identity();
  bool gnss = true;
  Fault fault = Fault::none;
};

/// The scan index delivered at step k of condition `f`.
std::size_t delivered(std::size_t k, Fault f, std::size_t n) {
  if (f == Fault::stale && k >= 50 && k <= 52) return std::min<std::size_t>(49, n - 1);
  if (f == Fault::swapped && (k == 60 || k == 61) && n > 61) return k == 60 ? 61 : 60;
  return k;
}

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

/// The drive's gyro, with one absurd sample before scan 45 for Fault::gyro_outlier.
std::vector<io::ImuSample> gyro_of(const Drive& d, Fault f) {
  std::vector<io::ImuSample> imu = d.imu;
  // One sample of 20 rad/s, or five in a row (0.05 s): a spike, and a burst of junk.
  const int bad = f == Fault::gyro_outlier ? 1 : f == Fault::gyro_burst ? 5 : 0;
  int done = 0;
  for (io::ImuSample& s : imu) {
    if (done < bad && d.stamps.size() > 45 && s.t > d.stamps[44] && s.t < d.stamps[45]) {
      s.gyro.z() = 20.0;
      ++done;
    }
  }
  io::despike_gyro(imu, localization::LocalizerConfig{}.gyro_spike_radps);  // as DriveLocalizer
  return imu;
}

/// Whether the per-axis 3 sigma of `e` covers the true translation error.
bool covered(const localization::ScanEstimate& e, const Eigen::Vector3d& error) {
  for (int i = 0; i < 3; ++i) {
    if (std::abs(error[i]) > 3.0 * std::sqrt(std::max(0.0, e.covariance(i, i)))) return false;
  }
  return true;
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
  const bool gyro =
      c.fault == Fault::gyro || c.fault == Fault::gyro_outlier || c.fault == Fault::gyro_burst;
  const std::vector<io::ImuSample> imu = gyro ? gyro_of(d, c.fault) : std::vector<io::ImuSample>{};
  for (std::size_t k = 0; k < d.scans.size(); ++k) {
    const std::size_t i = delivered(k, c.fault, d.scans.size());
    const bool junk = c.fault == Fault::junk && k >= 30 && k <= 32;
    const PointCloud scan = junk ? junk_scan(seed * 1000 + std::uint32_t(k)) : d.scans[i];
    const double t = c.fault == Fault::stale ? d.stamps[k] : d.stamps[i];
    auto fix = c.gnss ? localization::gnss_at(d.gnss, t) : std::nullopt;
    if (fix && c.fault == Fault::gnss_outlier && (k == 40 || k == 70)) {
      fix->position += k == 40 ? Eigen::Vector3d(150.0, -90.0, 0.0) : Eigen::Vector3d(0, 40.0, 0);
    }
    std::optional<localization::GyroMotion> gm;
    if (gyro && k > 0) gm = io::gyro_motion(imu, d.stamps[k - 1], t, lc.sweep_period_s);
    const localization::ScanEstimate e = loc.step(scan, t, fix, gm);
    // The truth of the scan delivered; a stale scan is where the vehicle is now.
    const Eigen::Isometry3d& truth = c.fault == Fault::stale ? d.truth[k] : d.truth[i];
    const Eigen::Isometry3d E = truth.inverse() * e.T_map_lidar;
    const Eigen::Vector3d error = e.T_map_lidar.translation() - truth.translation();
    rows.push_back(
        {{"condition", c.name},
         {"seed", seed},
         {"scan", k},
         {"junk", junk || (c.fault == Fault::stale && i != k)},
         {"usable", e.ok},
         {"outcome", localization::to_string(e.outcome)},
         {"error_m", E.translation().norm()},
         {"error_deg", lie::deg(lie::rotation_angle(E.linear()))},
         {"covered_3sigma", covered(e, error)},
         {"sigma_max_m",
          std::sqrt(std::max(0.0, e.covariance.topLeftCorner<3, 3>().diagonal().maxCoeff()))},
         {"gnss_gated", e.gnss_gated},
         {"gyro_gated", e.gyro_gated},
         {"inlier_share", e.agreement.inlier_share},
         {"nvtl", e.agreement.nvtl},
         {"correspondence_ratio", e.correspondence_ratio}});
  }
}

std::vector<Condition> conditions() {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  std::vector<Condition> out{{"clean", I, true, Fault::none},
                             {"junk", I, true, Fault::junk},
                             {"stale", I, true, Fault::stale},
                             {"swapped", I, true, Fault::swapped},
                             {"gnss outlier", I, true, Fault::gnss_outlier},
                             {"gyro", I, true, Fault::gyro},
                             {"gyro outlier", I, true, Fault::gyro_outlier},
                             {"gyro burst", I, true, Fault::gyro_burst}};
  for (const bool gnss : {false, true}) {
    for (const double m : {1.0, 2.0, 5.0, 10.0}) {
      for (const double deg : {0.0, 10.0, 40.0, 90.0}) {
        const double a = m / std::sqrt(2.0);
        out.push_back({fmt::format("start {} m {} deg{}", m, deg, gnss ? " gnss" : ""),
                       lie::pose_from_xyzrpy(a, a, 0.0, 0.0, 0.0, lie::rad(deg)), gnss,
                       Fault::none});
      }
    }
  }
  return out;
}

/// Counts per condition, and the agreement quantiles of usable scans near and far.
nlohmann::json summary(const nlohmann::json& rows) {
  // scans, usable, usable far, flagged near, usable and covered by 3 sigma, gnss / gyro gated
  std::map<std::string, std::array<std::size_t, 7>> n;
  std::vector<double> near_share, far_share, near_nvtl, far_nvtl, sigma, error;
  for (const auto& r : rows) {
    auto& c = n[r["condition"].get<std::string>()];
    const bool usable = r["usable"].get<bool>();
    const double err = r["error_m"].get<double>();
    ++c[0];
    c[1] += usable;
    c[2] += usable && err > 1.0;
    c[3] += !usable && err < 0.3 && !r["junk"].get<bool>();
    c[4] += usable && r["covered_3sigma"].get<bool>();
    c[5] += r["gnss_gated"].get<bool>();
    c[6] += r["gyro_gated"].get<bool>();
    if (usable && r["condition"] == "clean") {
      sigma.push_back(r["sigma_max_m"]);
      error.push_back(err);
    }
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
                   {"flagged_within_0_3m", c[3]},
                   {"covered_3sigma", c[4]},
                   {"gnss_gated", c[5]},
                   {"gyro_gated", c[6]}});
    std::fprintf(stderr,
                 "%-26s scans %4zu usable %4zu usable>1m %4zu flagged<0.3m %4zu 3sigma %5.1f %% "
                 "gated gnss %zu gyro %zu\n",
                 name.c_str(), c[0], c[1], c[2], c[3], c[1] ? 100.0 * c[4] / c[1] : 0.0, c[5],
                 c[6]);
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
  std::fprintf(stderr,
               "clean, usable: error p50 %.3f p99 %.3f m; largest axis sigma p50 %.3f p99 %.3f m\n",
               q(error, 0.5), q(error, 0.99), q(sigma, 0.5), q(sigma, 0.99));
  return {{"conditions", out},
          {"clean_error_p50_m", q(error, 0.5)},
          {"clean_error_p99_m", q(error, 0.99)},
          {"clean_sigma_p50_m", q(sigma, 0.5)},
          {"clean_sigma_p99_m", q(sigma, 0.99)},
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
      d.imu = jun.imu();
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
