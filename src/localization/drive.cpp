// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localization/drive.hpp"

#include <fmt/format.h>

#include <optional>
#include <utility>

#include "ndtkit/core/error.hpp"
#include "ndtkit/eval/metrics.hpp"

namespace ndtkit::localization {

DriveLocalizer::DriveLocalizer(const io::ScanSource& drive, std::vector<std::size_t> frames,
                               std::vector<io::GnssFix> fixes, tracking::MapWindow& window,
                               DriveConfig config)
    : drive_(&drive),
      frames_(std::move(frames)),
      fixes_(std::move(fixes)),
      window_(&window),
      config_(std::move(config)) {
  start_ = start_of(drive, frames_, fixes_, config_.start);
  initial_ = window.initial(start_.T_map_lidar.translation());
  // Labelled scans on an EA-NDT map: class-matched D2D, unless the map's classes are the
  // geometric labeller's. The map file says so; a version-1 file is judged by its first window.
  matching_ = localization::class_matching(window.type(), window.label_space(), *initial_,
                                           drive.has_labels(), config_.localizer.method,
                                           config_.registration.class_match);
  config_.source.split_by_class = matching_.split_source_by_class || config_.source.split_by_class;
  config_.registration.class_match = matching_.match;
  if (config_.gyro) {
    gyro_ = drive.imu();
    gyro_spikes_ = io::despike_gyro(gyro_, config_.localizer.gyro_spike_radps);
  }
}

namespace {

void summarise_times(DriveResult& r) {
  std::vector<double> times;
  times.reserve(r.scans.size());
  for (const ScanEstimate& e : r.scans) times.push_back(e.time_ms);
  r.median_ms = eval::percentile(times, 0.5);
  r.p95_ms = eval::percentile(times, 0.95);
  r.first_ms = times.empty() ? 0.0 : times.front();
  // The first scan corrects the initial pose (wider bounds and, for D2D with source cells larger
  // than the map's, a first stage with map-sized ones): tracking is judged on the scans after it.
  if (times.size() > 1) {
    r.p95_tracking_ms = eval::percentile(std::vector<double>(times.begin() + 1, times.end()), 0.95);
  }
}

}  // namespace

DriveResult DriveLocalizer::run(const OnScan& on_scan, const OnSkip& on_skip) {
  Localizer loc(*initial_, config_.localizer, config_.registration, config_.source,
                config_.source_cells);
  loc.set_map(initial_);
  loc.reset(start_.T_map_lidar, start_.stamp, start_.motion_per_scan, start_.scan_period_s);
  DriveResult r;
  r.trajectory.frame = window_->frame();
  r.gyro_spikes = gyro_spikes_;
  double prev_t = 0.0;
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    const std::size_t f = frames_[k];
    const double t = drive_->stamp(f);
    std::optional<GyroMotion> gm;
    if (!gyro_.empty() && !r.scans.empty()) {  // from the last positioned scan
      gm = io::gyro_motion(gyro_, prev_t, t, config_.localizer.sweep_period_s);
    }
    // An unreadable scan is a dropped frame: the vehicle goes on from its prediction, and the
    // run keeps every estimate made so far.
    std::optional<PointCloud> raw;
    io::ReadReport read;
    try {
      raw = drive_->scan(f, &read);
    } catch (const IoError& e) {
      r.skipped.push_back({f, t, e.what()});
    } catch (const FormatError& e) {
      r.skipped.push_back({f, t, e.what()});
    }
    if (!raw) {
      if (on_skip) on_skip(r.skipped.back());
      continue;
    }
    r.dropped_points += read.dropped();
    const ScanEstimate est = loc.step(*raw, t, gnss_at(fixes_, t), gm);
    if (auto next = window_->poll(est.T_map_lidar.translation())) loc.set_map(std::move(next));
    prev_t = t;
    r.trajectory.stamps.push_back(t);
    r.trajectory.poses.push_back(est.T_map_lidar);
    r.frames.push_back(f);
    r.ok += est.ok;
    r.recovered += est.recovered;
    r.degenerate += est.degenerate;
    r.gnss_gated += est.gnss_gated;
    r.gyro_gated += est.gyro_gated;
    r.scans.push_back(est);
    if (on_scan) on_scan(k, r.scans.back());
  }
  if (r.scans.empty()) {
    throw FormatError(
        fmt::format("{}: none of the {} scans could be read", drive_->name(), frames_.size()));
  }
  summarise_times(r);
  return r;
}

}  // namespace ndtkit::localization
