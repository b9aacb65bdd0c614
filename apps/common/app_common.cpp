// SPDX-License-Identifier: BSD-3-Clause
#include "app_common.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/source.hpp"

namespace ndtkit::app {

config::Config load(const CommonOptions& o) {
  config::Config cfg;
  if (!o.config_path.empty()) cfg = config::load_config(o.config_path);
  if (o.threads > 0) {
    cfg.registration.num_threads = o.threads;
    cfg.georef.num_threads = o.threads;
  }
  cfg.validate();
  return cfg;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json to_json(const Eigen::Isometry3d& T) {
  nlohmann::json j = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) j.push_back(T.matrix()(r, c));
  return j;
}

nlohmann::json to_json(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

nlohmann::json to_json(const registration::RegistrationResult& r) {
  nlohmann::json H = nlohmann::json::array();
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k) H.push_back(r.H(i, k));
  return {{"T_target_source", to_json(r.T_target_source)},
          {"converged", r.converged},
          {"reason", registration::to_string(r.reason)},
          {"iterations", r.iterations},
          {"evaluations", r.evaluations},
          {"score", r.score},
          {"correspondences", r.num_correspondences},
          {"source_elements", r.num_source},
          {"hessian", H},
          {"time_ms", r.time_ms}};
}

nlohmann::json geodetic_json(const io::Geodetic& g) {
  return {{"latitude_deg", g.latitude_deg},
          {"longitude_deg", g.longitude_deg},
          {"altitude_m", g.altitude_m}};
}

map::ScanFilter map_scan_filter(const config::Config& cfg, bool dror) {
  map::ScanFilter filter;
  filter.min_range_m = cfg.source.min_range_m;
  filter.weather_filter = dror;
  filter.dror = cfg.localization.dror;
  return filter;
}

eandt::Labeller map_labeller(const std::string& labeller, bool labelled) {
  const bool geometric = labeller == "geometric" || (labeller == "auto" && !labelled);
  return geometric ? eandt::Labeller::geometric : eandt::Labeller::truth;
}

localization::RegisterConfig register_config(const config::Config& cfg, registration::Method method,
                                             double coarse_cell_m) {
  localization::RegisterConfig rc;
  rc.method = method;
  rc.settings = cfg.registration;
  rc.source = cfg.source;
  rc.source_cells = cfg.map;
  rc.coarse_cell_m = coarse_cell_m;
  rc.min_inlier_share = cfg.localization.min_inlier_share;
  return rc;
}

registration::NdtTarget cloud_target(const PointCloud& cloud, const config::Config& cfg) {
  return registration::make_target(
      map::build_ndt_map(registration::range_filtered(cloud, cfg.source.min_range_m), cfg.map));
}

io::DriveOptions drive_options(const DriveOption& o) {
  io::DriveOptions d;
  if (!o.geodetic_origin.empty())
    d.geodetic_origin = io::parse_geodetic(o.geodetic_origin, "--geodetic-origin");
  if (!o.lidar_model.empty()) d.velodyne.model = io::parse_velodyne_model(o.lidar_model);
  d.velodyne.scan_phase_deg = o.lidar_scan_phase_deg;
  if (std::filesystem::path(o.lidar_calibration).extension() == ".json")
    d.ouster.metadata = o.lidar_calibration;
  else
    d.velodyne.calibration = o.lidar_calibration;
  d.lidar_topic = o.lidar_topic, d.gnss_topic = o.gnss_topic, d.imu_topic = o.imu_topic;
  return d;
}

std::shared_ptr<const io::ScanSource> open_sequence(const std::string& path,
                                                    const PosesOption& poses,
                                                    const DriveOption& drive) {
  std::shared_ptr<const io::ScanSource> seq = io::open_scan_source(path, drive_options(drive));
  for (const std::string& w : seq->summary().warnings) spdlog::warn("{}", w);
  if (poses.file.empty()) return seq;
  const io::Trajectory t =
      poses.format == "tum" ? io::read_tum(poses.file) : io::read_kitti_trajectory(poses.file);
  return std::make_shared<io::WithPoses>(std::move(seq), t.poses, poses.file);
}

std::optional<io::Geodetic> poses_geodetic_origin(const PosesOption& poses) {
  if (poses.file.empty() || poses.format != "tum") return std::nullopt;
  return io::read_tum(poses.file).geodetic_origin;
}

std::vector<io::GnssFix> sequence_gnss(const io::ScanSource& seq, const std::string& which,
                                       bool named) {
  if (which == "none") return {};
  const io::GnssKind kind = which == "ppk" ? io::GnssKind::ppk : io::GnssKind::online;
  try {
    std::vector<io::GnssFix> fixes =
        seq.gnss(kind, named ? io::Need::required : io::Need::optional);
    if (fixes.empty() && kind == io::GnssKind::ppk && !named) {
      fixes = seq.gnss(io::GnssKind::online);
      if (!fixes.empty())
        spdlog::info("{}: no post-processed GNSS: its {} online fixes are used", seq.name(),
                     fixes.size());
    }
    return fixes;
  } catch (const IoError& e) {
    throw IoError("--gnss " + which + ": " + e.what());
  }
}

Eigen::Isometry3d parse_pose(const std::string& text, const std::string& option) {
  std::istringstream in(text);
  double v[6];
  for (double& x : v) {
    if (!(in >> x)) {
      throw InvalidArgument(option + ": expected six numbers \"x y z roll pitch yaw\" (m, deg)");
    }
  }
  std::string rest;
  if (in >> rest) throw InvalidArgument(option + ": more than six numbers");
  return lie::pose_from_xyzrpy(v[0], v[1], v[2], lie::rad(v[3]), lie::rad(v[4]), lie::rad(v[5]));
}

localization::DriveConfig drive_config(const config::Config& cfg, registration::Method method) {
  localization::DriveConfig c;
  c.localizer = cfg.localization;
  c.localizer.method = method;
  c.registration = cfg.registration;
  c.source = cfg.source;
  c.source_cells = cfg.map;
  return c;
}

tracking::MapWindowConfig map_window_config(const config::Config& cfg, registration::Method method,
                                            tracking::MapWindowConfig c) {
  c.warm = method == registration::Method::p2d ? cfg.registration.neighbourhood
                                               : cfg.registration.d2d_neighbourhood;
  return c;
}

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

nlohmann::json to_json(std::size_t frame, double stamp, const localization::ScanEstimate& e) {
  const Eigen::Vector3d p = e.T_map_lidar.translation();
  const auto sigma = [&](int i) { return std::sqrt(std::max(0.0, e.covariance(i, i))); };
  return {{"frame", frame},
          {"stamp", stamp},
          {"status", e.status},
          {"rejected", e.rejected},
          {"x", p.x()},
          {"y", p.y()},
          {"z", p.z()},
          {"iterations", e.iterations},
          {"score", e.score},
          {"correspondence_ratio", e.correspondence_ratio},
          {"degenerate", e.degenerate},
          {"time_ms", e.time_ms},
          {"registration_ms", e.registration_ms},
          {"inlier_share", e.agreement.inlier_share},
          {"nvtl", e.agreement.nvtl},
          {"gnss_gated", e.gnss_gated},
          {"gyro_gated", e.gyro_gated},
          {"sigma_xyz_m", {sigma(0), sigma(1), sigma(2)}}};
}

}  // namespace

nlohmann::json drive_report(const localization::DriveResult& r, tracking::MapWindow& window,
                            nlohmann::json header) {
  nlohmann::json skipped = nlohmann::json::array();
  for (const localization::SkippedScan& s : r.skipped) {
    skipped.push_back({{"frame", s.frame}, {"stamp", s.stamp}, {"error", s.error}});
  }
  nlohmann::json scans = nlohmann::json::array();
  for (std::size_t i = 0; i < r.scans.size(); ++i) {
    scans.push_back(to_json(r.frames[i], r.trajectory.stamps[i], r.scans[i]));
  }
  nlohmann::json j = std::move(header);
  j["scans"] = r.scans.size() + r.skipped.size();
  j["ok"] = r.ok;
  j["recovered"] = r.recovered;
  j["skipped"] = r.skipped.size();
  j["skipped_scans"] = skipped;
  j["degenerate"] = r.degenerate;
  j["dropped_points"] = r.dropped_points;
  j["gnss_gated"] = r.gnss_gated;
  j["gyro_gated"] = r.gyro_gated;
  j["gyro_spikes"] = r.gyro_spikes;
  j["median_ms"] = r.median_ms;
  j["p95_ms"] = r.p95_ms;
  j["first_ms"] = r.first_ms;
  j["p95_tracking_ms"] = r.p95_tracking_ms;
  j["tiles"] = to_json(window);
  j["per_scan"] = scans;
  return j;
}

nlohmann::json write_drive(const localization::DriveResult& r, tracking::MapWindow& window,
                           nlohmann::json header, const std::filesystem::path& trajectory,
                           const std::filesystem::path& report) {
  io::write_tum(trajectory, r.trajectory);
  nlohmann::json j = drive_report(r, window, std::move(header));
  if (!report.empty()) io::write_file_atomic(report, j.dump(2) + "\n");
  j.erase("per_scan");
  return j;
}

}  // namespace ndtkit::app
