// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localization/drive.hpp"
#include "ndtkit/tracking/map_window.hpp"

namespace ndtkit::app {
namespace {

struct LocalizeOptions {
  CommonOptions common;
  std::string map, sequence, output, report, frames = "0:", method = "d2d", init = "gt";
  std::string init_perturb = "0 0 0 0 0 0", gnss = "online", weather_filter = "none";
  std::string imu = "auto";
  std::string d2d_match = "soft";  ///< LocalizerConfig::fine_d2d_match
  DriveOption drive;
  PosesOption poses;  ///< reference poses for --init gt (default: the sequence's poses.txt)
  double source_cell = 0.0;
  double tile_radius_m = 100.0,
         tile_reload_m = 25.0;  ///< tiled maps (the local-NDT survey §7: +-100 m)
  bool gnss_named = false;      ///< --gnss given: its file must exist (see sequence_gnss)
};

/// The drive's settings from the configuration and the flags.
localization::DriveConfig localize_config(const LocalizeOptions& o, const config::Config& cfg) {
  localization::DriveConfig dc = drive_config(cfg, registration::method_from_string(o.method));
  dc.localizer.weather_filter = o.weather_filter == "dror";
  dc.localizer.fine_d2d_match = registration::d2d_match_from_string(o.d2d_match);
  dc.start.from = o.init == "gt"     ? localization::StartFrom::reference
                  : o.init == "gnss" ? localization::StartFrom::gnss
                                     : localization::StartFrom::pose;
  if (dc.start.from == localization::StartFrom::pose) dc.start.pose = parse_pose(o.init, "--init");
  dc.start.perturb = parse_pose(o.init_perturb, "--init-perturb");
  dc.gyro = o.imu != "none";
  return dc;
}

/// Says how correspondences are matched when it is not what the user may expect.
void log_class_matching(const localization::ClassMatching& cm, const LocalizeOptions& o) {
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
    spdlog::info("EA-NDT map: class-matched D2D ({})", registration::to_string(cm.match));
  }
}

/// The drive's reader settings with its GNSS fixes put in the map's frame, when the map says where
/// that lies on Earth and --geodetic-origin does not say otherwise.
DriveOption on_the_map(DriveOption drive, const tracking::MapWindow& window) {
  const std::optional<io::Geodetic>& g = window.geodetic_origin();
  if (!g) return drive;
  if (drive.geodetic_origin.empty()) {
    drive.geodetic_origin = io::to_string(*g);
    spdlog::info("GNSS fixes of a recording go into the map's frame (geodetic origin {})",
                 drive.geodetic_origin);
  } else if (io::parse_geodetic(drive.geodetic_origin, "--geodetic-origin") != *g) {
    spdlog::warn(
        "--geodetic-origin {} is not the map's own ({}): GNSS fixes are put in the given "
        "frame",
        drive.geodetic_origin, io::to_string(*g));
  }
  return drive;
}

nlohmann::json run_localize(const LocalizeOptions& o) {
  config::Config cfg = load(o.common);
  if (o.source_cell > 0.0) cfg.source.cell_size_m = o.source_cell;
  cfg.validate();
  const registration::Method method = registration::method_from_string(o.method);
  tracking::MapWindow window(
      o.map,
      map_window_config(cfg, method, {.radius_m = o.tile_radius_m, .reload_m = o.tile_reload_m}));
  const std::shared_ptr<const io::ScanSource> drive =
      open_sequence(o.sequence, o.poses, on_the_map(o.drive, window));
  const auto frames = io::parse_frame_range(o.frames, drive->size());
  localization::DriveLocalizer run(*drive, frames, sequence_gnss(*drive, o.gnss, o.gnss_named),
                                   window, localize_config(o, cfg));
  log_class_matching(run.class_matching(), o);
  spdlog::info("localizing {} on {} ({} cells{})", o.sequence, o.map, run.initial_cells(),
               window.tiled() ? fmt::format(" within {:.0f} m", o.tile_radius_m) : "");
  if (run.gyro_samples() > 0) {
    spdlog::info("gyro-aided rotation prediction ({} samples)", run.gyro_samples());
  }
  // Every finished pose is on disk at once (OUTPUT.partial), so a run that dies keeps them; the
  // output itself is written whole at the end and replaces any older one only then.
  io::TumStream partial(o.output + ".partial", window.frame(), "lidar");
  auto last = std::chrono::steady_clock::now();
  const localization::DriveResult r = run.run(
      [&](std::size_t k, const localization::ScanEstimate& est) {
        partial.append(drive->stamp(frames[k]), est.T_map_lidar);
        const auto now = std::chrono::steady_clock::now();
        if (k + 1 == frames.size() || now - last > std::chrono::seconds(2)) {
          spdlog::info("  scan {}/{}: {}", k + 1, frames.size(), est.status);
          last = now;
        }
      },
      [](const localization::SkippedScan& s) {
        spdlog::warn("scan {} skipped: {}", s.frame, s.error);
      });
  const nlohmann::json header{{"map", o.map},
                              {"sequence", o.sequence},
                              {"method", o.method},
                              {"source_cell_m", o.method == "d2d" ? cfg.source.cell_size_m : 0.0}};
  const nlohmann::json summary = write_drive(r, window, header, o.output, o.report);
  std::filesystem::remove(partial.path());
  if (r.dropped_points > 0) {
    spdlog::warn("dropped {} non-finite or out-of-range points when reading the scans",
                 r.dropped_points);
  }
  spdlog::info(
      "{} of {} scans registered ({} after recovery{}), median {:.1f} ms, p95 {:.1f} ms -> {}",
      r.ok, frames.size(), r.recovered,
      r.skipped.empty() ? "" : fmt::format(", {} unreadable and skipped", r.skipped.size()),
      r.median_ms, r.p95_ms, o.output);
  return summary;
}

}  // namespace

void register_localize(CLI::App& app) {
  auto o = std::make_shared<LocalizeOptions>();
  auto* cmd = app.add_subcommand("localize", "position every scan of a sequence on an NDT map");
  cmd->add_option("--map", o->map, "NDT or EA-NDT map file (.ndtmap), or a tile directory")
      ->required();
  add_drive_options(*cmd, o->drive);
  cmd->add_option("--sequence", o->sequence,
                  "the drive: a KITTI folder, a folder of scan files, a capture or a recording "
                  "(docs/drives.md)")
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
