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

#include "app_common.hpp"

namespace ndtkit::app {

void add_common(CLI::App& cmd, CommonOptions& o);
/// --lidar vls128|hdl64 and --columns N of the experiments that simulate their own drives.
void add_lidar_options(CLI::App& cmd, std::string& lidar, int& columns);
/// CLI11 check of an output file, run when the command line is parsed, before any work: the path
/// is not a folder and its folder exists.
CLI::Validator output_file();
/// The same for an output folder, created by the command: the path is not a file.
CLI::Validator output_dir();
/// --poses FILE [--poses-format tum|kitti] (PosesOption).
void add_poses_option(CLI::App& cmd, PosesOption& o, const std::string& what);
/// --lidar-model, --lidar-calibration and --lidar-topic / --gnss-topic / --imu-topic
/// (DriveOption), for commands that read a drive.
void add_drive_options(CLI::App& cmd, DriveOption& o);
/// A scenario name (config/scenarios/NAME.yaml, source tree or installed) or a YAML path.
std::filesystem::path resolve_scenario(const std::string& name_or_path);

void register_config(CLI::App& app);
void register_map(CLI::App& app);
void register_map_export(CLI::App& map_cmd);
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
void register_drive(CLI::App& app);
void register_view(CLI::App& app);

}  // namespace ndtkit::app
