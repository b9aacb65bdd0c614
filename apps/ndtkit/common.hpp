// SPDX-License-Identifier: BSD-3-Clause
// Shared pieces of the ndtkit command-line program (not part of the library).
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ndtkit/config/config.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::app {

/// Options every figure-producing command shares.
struct CommonOptions {
  std::string config_path;
  bool json = false;
  int threads = 0;  ///< 0: keep the configured value
};
void add_common(CLI::App& cmd, CommonOptions& o);
/// --lidar vls128|hdl64 and --columns N of the experiments that simulate their own drives.
void add_lidar_options(CLI::App& cmd, std::string& lidar, int& columns);
config::Config load(const CommonOptions& o);
/// CLI11 check of an output file, run when the command line is parsed, before any work: the path
/// is not a folder and its folder exists.
CLI::Validator output_file();
/// The same for an output folder, created by the command: the path is not a file.
CLI::Validator output_dir();

/// Seconds since t0 (steady clock).
double seconds_since(std::chrono::steady_clock::time_point t0);
/// Writes OUT_DIR/results.json atomically, and prints it on stdout when `print_json`.
void write_results(const std::filesystem::path& out_dir, const nlohmann::json& result,
                   bool print_json);

nlohmann::json to_json(const Eigen::Isometry3d& T);  ///< 16 numbers, row-major
nlohmann::json to_json(const Eigen::Vector3d& v);    ///< [x, y, z]
nlohmann::json to_json(const registration::RegistrationResult& r);
/// --poses FILE [--poses-format tum|kitti]: lidar poses of every scan that replace a sequence's
/// poses.txt (e.g. OUT/poses.tum of `ndtkit georef`). KITTI-format files here hold lidar poses,
/// as `ndtkit georef` writes them (poses_kitti.txt), not KITTI's camera poses.
struct PosesOption {
  std::string file, format = "tum";
};
void add_poses_option(CLI::App& cmd, PosesOption& o, const std::string& what);
/// The drive at `path` (io::open_scan_source), its reference poses replaced by the file of `poses`
/// when one was given.
std::shared_ptr<const io::ScanSource> open_sequence(const std::string& path,
                                                    const PosesOption& poses = {});

/// "x y z roll pitch yaw" (m, deg; R = Rz(yaw) Ry(pitch) Rx(roll)).
Eigen::Isometry3d parse_pose(const std::string& text, const std::string& option);

struct LocalizeOptions {
  CommonOptions common;
  std::string map, sequence, output, report, frames = "0:", method = "d2d", init = "gt";
  std::string init_perturb = "0 0 0 0 0 0", gnss = "online", weather_filter = "none";
  std::string imu = "auto";
  std::string d2d_match = "soft";  ///< LocalizerConfig::fine_d2d_match
  PosesOption poses;  ///< reference poses for --init gt (default: the sequence's poses.txt)
  double source_cell = 0.0;
  double tile_radius_m = 100.0,
         tile_reload_m = 25.0;  ///< tiled maps (the local-NDT survey §7: +-100 m)
  bool quiet = false;           ///< no per-scan progress lines
  bool gnss_named = false;      ///< --gnss given: its file must exist (see sequence_gnss)
};
/// The GNSS fixes of a drive named by --gnss (`which`: ppk or online; none: no fixes). A drive
/// may have none (KITTI): then the list is empty, unless the user named the stream (`named`,
/// --gnss given), which makes its absence an error.
std::vector<io::GnssFix> sequence_gnss(const io::ScanSource& seq, const std::string& which,
                                       bool named);
/// A scenario name (config/scenarios/NAME.yaml, source tree or installed) or a YAML path.
std::filesystem::path resolve_scenario(const std::string& name_or_path);

/// `ndtkit localize`: writes the trajectory (and report), returns the summary (no per_scan).
nlohmann::json run_localize(const LocalizeOptions& o);

void register_config(CLI::App& app);
void register_map(CLI::App& app);
void register_register(CLI::App& app);
void register_demo(CLI::App& app);
void register_sim(CLI::App& app);
void register_eval(CLI::App& app);
void register_localize(CLI::App& app);
void register_experiment(CLI::App& app);
void register_experiment_update(CLI::App& experiment);
void register_experiment_occupancy(CLI::App& experiment);
void register_experiment_localmap(CLI::App& experiment);
void register_georef(CLI::App& app);

}  // namespace ndtkit::app
