// SPDX-License-Identifier: BSD-3-Clause
// What the command-line program and the experiments share (not part of the library): the
// configuration a run loads, drives opened by path, and the JSON figures and files they write.
#pragma once

#include <Eigen/Geometry>
#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ndtkit/config/config.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/localization/drive.hpp"
#include "ndtkit/localization/register_scan.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/map_window.hpp"

namespace ndtkit::app {

/// Options every figure-producing command shares.
struct CommonOptions {
  std::string config_path;
  bool json = false;
  int threads = 0;  ///< 0: keep the configured value
};
/// The configuration file of `o` (or the defaults), its thread counts replaced by `o.threads`.
config::Config load(const CommonOptions& o);

/// Seconds since t0 (steady clock).
double seconds_since(std::chrono::steady_clock::time_point t0);

nlohmann::json to_json(const Eigen::Isometry3d& T);  ///< 16 numbers, row-major
nlohmann::json to_json(const Eigen::Vector3d& v);    ///< [x, y, z]
nlohmann::json to_json(const registration::RegistrationResult& r);
/// {"latitude_deg", "longitude_deg", "altitude_m"}.
nlohmann::json geodetic_json(const io::Geodetic& g);

/// Lidar poses of every scan that replace a drive's own (e.g. OUT/poses.tum of `ndtkit georef`).
/// KITTI-format files here hold lidar poses, as `ndtkit georef` writes them (poses_kitti.txt),
/// not KITTI's camera poses.
struct PosesOption {
  std::string file, format = "tum";  ///< format: tum or kitti
};
/// The reader settings of a drive given by path: --lidar-model, --lidar-calibration.
struct DriveOption {
  std::string lidar_model;                         ///< empty: from the recording
  std::string lidar_calibration;                   ///< empty: the model's published table
  double lidar_scan_phase_deg = 0.0;               ///< Velodyne: where the sweeps are cut
  std::string lidar_topic, gnss_topic, imu_topic;  ///< recordings; empty: the one of its type
  std::string geodetic_origin;  ///< "LAT LON ALT" of a recording's GNSS frame; empty: first fix
};
io::DriveOptions drive_options(const DriveOption& o);
/// The drive at `path` (io::open_scan_source), its reference poses replaced by the file of `poses`
/// when one was given. The reader's warnings (damage, skipped packets) go to the log.
std::shared_ptr<const io::ScanSource> open_sequence(const std::string& path,
                                                    const PosesOption& poses = {},
                                                    const DriveOption& drive = {});
/// The GNSS fixes of a drive (`which`: ppk, online or none). A drive may have none (KITTI): then
/// the list is empty, unless the stream was asked for by name (`named`), which makes its absence
/// an error. ppk by default (not named) falls back to the online fixes of a drive without a PPK
/// solution (a recording's NavSatFix fixes are online ones).
/// The geodetic origin of the poses of `poses` (a TUM file of `ndtkit georef` fused with a
/// recording's GNSS says it), if any.
std::optional<io::Geodetic> poses_geodetic_origin(const PosesOption& poses);
std::vector<io::GnssFix> sequence_gnss(const io::ScanSource& seq, const std::string& which,
                                       bool named);

/// "x y z roll pitch yaw" (m, deg; R = Rz(yaw) Ry(pitch) Rx(roll)); `option` names it in errors.
Eigen::Isometry3d parse_pose(const std::string& text, const std::string& option);

/// The positioning settings of a configuration (its localization:, registration:, source: and
/// map: sections) for `method`; the start stays the default (the reference poses).
localization::DriveConfig drive_config(const config::Config& cfg, registration::Method method);
/// The map scans' filter of `map build`: the source's minimum range, and DROR
/// (localization.dror_*) when `dror`.
map::ScanFilter map_scan_filter(const config::Config& cfg, bool dror);
/// `map build --labeller`: "geometric", "truth", or "auto" (the scans' own labels when they have
/// them).
eandt::Labeller map_labeller(const std::string& labeller, bool labelled);
/// `ndtkit register`'s settings for `method` from a configuration (registration:, source:, map:,
/// localization.min_inlier_share).
localization::RegisterConfig register_config(const config::Config& cfg, registration::Method method,
                                             double coarse_cell_m = 0.0);
/// A cloud as a registration target: its points past source.min_range_m in an NDT map of map:'s
/// cells (`ndtkit register --target CLOUD`).
registration::NdtTarget cloud_target(const PointCloud& cloud, const config::Config& cfg);
/// `window` with its targets warmed for `method`'s neighbourhood.
tracking::MapWindowConfig map_window_config(const config::Config& cfg, registration::Method method,
                                            tracking::MapWindowConfig window = {});

/// `ndtkit localize`'s report: `header` (what was run), the run's figures, the window's and every
/// scan's. Without "per_scan" it is the command's summary.
nlohmann::json drive_report(const localization::DriveResult& r, tracking::MapWindow& window,
                            nlohmann::json header);
/// Writes the trajectory (TUM) and, unless `report` is empty, the report; both atomically.
/// Returns the summary (the report without per_scan).
nlohmann::json write_drive(const localization::DriveResult& r, tracking::MapWindow& window,
                           nlohmann::json header, const std::filesystem::path& trajectory,
                           const std::filesystem::path& report);

}  // namespace ndtkit::app
