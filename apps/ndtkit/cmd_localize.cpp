// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/localization/setup.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/tiles.hpp"
#include "ndtkit/tracking/map_window.hpp"

namespace ndtkit::app {
namespace fs = std::filesystem;

namespace {

/// The window's figures for the report (null for a single map file).
nlohmann::json to_json(tracking::MapWindow& window) {
  if (!window.tiled()) return nullptr;
  const tracking::MapWindowStats s = window.stats();
  return {{"tiles", s.tiles},
          {"radius_m", window.config().radius_m},
          {"reload_m", window.config().reload_m},
          {"reloads", s.reloads},
          {"stalls", s.stalls},
          {"max_window_cells", s.max_window_cells},
          {"tile_reads", s.tile_reads},
          {"map_cells", s.map_cells}};
}

}  // namespace

nlohmann::json run_localize(const LocalizeOptions& o) {
  config::Config cfg = load(o.common);
  if (o.source_cell > 0.0) cfg.source.cell_size_m = o.source_cell;
  cfg.validate();
  tracking::MapWindowConfig wc;
  wc.radius_m = o.tile_radius_m;
  wc.reload_m = o.tile_reload_m;
  wc.warm = o.method == "p2d" ? cfg.registration.neighbourhood : cfg.registration.d2d_neighbourhood;
  tracking::MapWindow window(o.map, wc);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence, o.poses);
  const io::ScanSource& seq = *drive;
  const auto frames = io::parse_frame_range(o.frames, seq.size());
  const std::vector<io::GnssFix> fixes = sequence_gnss(seq, o.gnss, o.gnss_named);
  localization::StartConfig sc;
  sc.from = o.init == "gt"     ? localization::StartFrom::reference
            : o.init == "gnss" ? localization::StartFrom::gnss
                               : localization::StartFrom::pose;
  if (sc.from == localization::StartFrom::pose) sc.pose = parse_pose(o.init, "--init");
  sc.perturb = parse_pose(o.init_perturb, "--init-perturb");
  const localization::Start start = localization::start_of(seq, frames, fixes, sc);
  const std::shared_ptr<const registration::NdtTarget> target =
      window.initial(start.T_map_lidar.translation());
  // Labelled scans on an EA-NDT map: class-matched D2D, unless the map's classes are the
  // geometric labeller's. The map file says so; a version-1 file is judged by its first window.
  const localization::ClassMatching cm = localization::class_matching(
      window.type(), window.label_space(), *target, seq.has_labels(),
      registration::method_from_string(o.method), cfg.registration.class_match);
  cfg.source.split_by_class = cm.split_source_by_class || cfg.source.split_by_class;
  cfg.registration.class_match = cm.match;
  if (cm.split_source_by_class && cm.unlabelled_scans) {
    spdlog::warn(
        "EA-NDT map but {} has no labels/: unlabelled source cells match every map cell "
        "(no class matching)",
        o.sequence);
  }
  if (cm.labelled_scans_on_geometric_map) {
    spdlog::warn(
        "{}: EA-NDT map of the geometric labeller's classes (40, 50, 70, 80): the scans' "
        "labels drop dynamic classes only, class matching is off",
        o.map);
  }
  if (cm.split_source_by_class && !cm.unlabelled_scans) {
    spdlog::info("EA-NDT map: class-matched D2D ({})",
                 registration::to_string(cfg.registration.class_match));
  }
  if (!o.quiet) {
    spdlog::info("localizing {} on {} ({} cells{})", o.sequence, o.map, target->size(),
                 window.tiled() ? fmt::format(" within {:.0f} m", o.tile_radius_m) : "");
  }
  localization::LocalizerConfig lc = cfg.localization;  // YAML localization:, then the flags
  lc.method = registration::method_from_string(o.method);
  lc.weather_filter = o.weather_filter == "dror";
  lc.fine_d2d_match = registration::d2d_match_from_string(o.d2d_match);
  localization::Localizer loc(*target, lc, cfg.registration, cfg.source, cfg.map);
  loc.set_map(target);
  loc.reset(start.T_map_lidar, start.stamp, start.motion_per_scan, start.scan_period_s);
  const std::vector<io::ImuSample> gyro =
      o.imu == "none" ? std::vector<io::ImuSample>{} : seq.imu();
  if (!gyro.empty() && !o.quiet)
    spdlog::info("gyro-aided rotation prediction ({} samples)", gyro.size());
  double prev_t = 0.0;
  io::Trajectory traj;
  traj.frame = window.frame();
  nlohmann::json scans = nlohmann::json::array();
  std::size_t ok = 0, recovered = 0, degenerate = 0;
  nlohmann::json skipped = nlohmann::json::array();  // scans that could not be read
  std::vector<double> times;
  auto last = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::size_t f = frames[k];
    const double t = seq.stamp(f);
    std::optional<localization::GyroMotion> gm;
    if (!gyro.empty() && !traj.poses.empty()) {  // from the last positioned scan
      gm = io::gyro_motion(gyro, prev_t, t, lc.sweep_period_s);
    }
    // An unreadable scan is a dropped frame: the vehicle goes on from its prediction, and the
    // run keeps every estimate made so far. The log and the report name the file and the problem.
    std::optional<PointCloud> raw;
    const auto skip = [&](const Error& e) {
      spdlog::warn("scan {} skipped: {}", f, e.what());
      skipped.push_back({{"frame", f}, {"stamp", t}, {"error", e.what()}});
    };
    try {
      raw = seq.scan(f);
    } catch (const IoError& e) {
      skip(e);
    } catch (const FormatError& e) {
      skip(e);
    }
    if (!raw) continue;
    const auto est = loc.step(*raw, t, localization::gnss_at(fixes, t), gm);
    if (auto next = window.poll(est.T_map_lidar.translation())) loc.set_map(std::move(next));
    prev_t = t;
    traj.stamps.push_back(t);
    traj.poses.push_back(est.T_map_lidar);
    ok += est.ok;
    recovered += est.recovered;
    degenerate += est.degenerate;
    times.push_back(est.time_ms);
    const Eigen::Vector3d p = est.T_map_lidar.translation();
    scans.push_back({{"frame", f},
                     {"stamp", t},
                     {"status", est.status},
                     {"rejected", est.rejected},
                     {"x", p.x()},
                     {"y", p.y()},
                     {"z", p.z()},
                     {"iterations", est.iterations},
                     {"score", est.score},
                     {"correspondence_ratio", est.correspondence_ratio},
                     {"degenerate", est.degenerate},
                     {"time_ms", est.time_ms},
                     {"registration_ms", est.registration_ms},
                     {"sigma_xyz_m",
                      {std::sqrt(std::max(0.0, est.covariance(0, 0))),
                       std::sqrt(std::max(0.0, est.covariance(1, 1))),
                       std::sqrt(std::max(0.0, est.covariance(2, 2)))}}});
    const auto now = std::chrono::steady_clock::now();
    if (!o.quiet && (k + 1 == frames.size() || now - last > std::chrono::seconds(2))) {
      spdlog::info("  scan {}/{}: {}", k + 1, frames.size(), est.status);
      last = now;
    }
  }
  if (traj.poses.empty()) {
    throw FormatError(
        fmt::format("{}: none of the {} scans could be read", o.sequence, frames.size()));
  }
  io::write_tum(o.output, traj);
  const auto pct = [&](double q) { return eval::percentile(times, q); };
  // The first scan corrects the initial pose (wider bounds and, for D2D with source cells larger
  // than the map's, a first stage with map-sized ones): tracking is judged on the scans after it
  // too.
  const std::vector<double> tracking(times.begin() + std::min<std::size_t>(1, times.size()),
                                     times.end());
  const nlohmann::json report{
      {"map", o.map},
      {"sequence", o.sequence},
      {"method", o.method},
      {"source_cell_m", o.method == "d2d" ? cfg.source.cell_size_m : 0.0},
      {"scans", frames.size()},
      {"ok", ok},
      {"recovered", recovered},
      {"skipped", skipped.size()},
      {"skipped_scans", skipped},
      {"degenerate", degenerate},
      {"median_ms", pct(0.5)},
      {"p95_ms", pct(0.95)},
      {"first_ms", times.empty() ? 0.0 : times.front()},
      {"p95_tracking_ms", tracking.empty() ? 0.0 : eval::percentile(tracking, 0.95)},
      {"tiles", to_json(window)},
      {"per_scan", scans}};
  if (!o.report.empty()) io::write_file_atomic(o.report, report.dump(2) + "\n");
  spdlog::info(
      "{} of {} scans registered ({} after recovery{}), median {:.1f} ms, p95 {:.1f} ms -> {}", ok,
      frames.size(), recovered,
      skipped.empty() ? "" : fmt::format(", {} unreadable and skipped", skipped.size()), pct(0.5),
      pct(0.95), o.output);
  nlohmann::json summary = report;
  summary.erase("per_scan");
  return summary;
}

void register_localize(CLI::App& app) {
  auto o = std::make_shared<LocalizeOptions>();
  auto* cmd = app.add_subcommand("localize", "position every scan of a sequence on an NDT map");
  cmd->add_option("--map", o->map, "NDT or EA-NDT map file (.ndtmap), or a tile directory")
      ->required();
  cmd->add_option("--sequence", o->sequence, "sequence directory (SemanticKITTI layout)")
      ->required();
  cmd->add_option("-o,--output", o->output, "estimated trajectory (TUM, T_map_lidar)")
      ->required()
      ->check(output_file());
  cmd->add_option("--report", o->report, "per-scan report (JSON)")->check(output_file());
  cmd->add_option("--frames", o->frames, "A:B[:STEP]");
  cmd->add_option("--method", o->method, "d2d or p2d")->check(CLI::IsMember({"d2d", "p2d"}));
  cmd->add_option("--source-cell", o->source_cell, "D2D source cell size, m");
  cmd->add_option("--init", o->init, "gt, gnss or \"x y z roll pitch yaw\" (m, deg)");
  cmd->add_option("--init-perturb", o->init_perturb, "error added to the start (lidar frame)");
  cmd->add_option("--weather-filter", o->weather_filter,
                  "none, or dror: drop snow and rain returns before registering")
      ->check(CLI::IsMember({"none", "dror"}));
  cmd->add_option("--d2d-match", o->d2d_match,
                  "D2D from the prediction: a source cell's terms combined by sum, best or soft")
      ->check(CLI::IsMember({"sum", "best", "soft"}));
  cmd->add_option("--imu", o->imu,
                  "auto: use the sequence's imu.txt gyro for the rotation "
                  "prediction when present; none: constant velocity only")
      ->check(CLI::IsMember({"auto", "none"}));
  CLI::Option* gnss =
      cmd->add_option("--gnss", o->gnss, "GNSS side file to use: online, ppk or none")
          ->check(CLI::IsMember({"online", "ppk", "none"}));
  add_poses_option(*cmd, o->poses, "the reference of --init gt");
  cmd->add_option("--tile-radius", o->tile_radius_m,
                  "tiled map (--map DIR of ndtkit map tile): window radius, m")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--tile-reload", o->tile_reload_m,
                  "tiled map: next window once this far from the centre, m")
      ->check(CLI::PositiveNumber);
  add_common(*cmd, o->common);
  cmd->callback([o, gnss] {
    o->gnss_named = gnss->count() > 0;
    const nlohmann::json summary = run_localize(*o);
    if (o->common.json) std::cout << summary.dump(2) << "\n";
  });
}

}  // namespace ndtkit::app
