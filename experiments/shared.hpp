// SPDX-License-Identifier: BSD-3-Clause
// What the experiments share: their results file, and a drive positioned on a map file with the
// files `ndtkit localize` writes.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "app_common.hpp"

namespace ndtkit::experiments {

/// Writes OUT_DIR/results.json and, beside it, the configuration the experiment ran with
/// (OUT_DIR/config.yaml, as `ndtkit config dump` prints it; `--config` reads it back), atomically.
void write_results(const std::filesystem::path& out_dir, const nlohmann::json& result,
                   const config::Config& cfg);

/// One drive positioned from its reference start (perturbed) by D2D on one map file.
struct PositioningRun {
  std::filesystem::path map;
  std::string drive;            ///< path of the drive (any scan source)
  std::string frames = "0:";    ///< A:B[:STEP]
  app::PosesOption poses;       ///< replaces the drive's reference poses (the start's reference)
  std::string gnss = "online";  ///< online, ppk or none
  Eigen::Isometry3d perturb = Eigen::Isometry3d::Identity();  ///< start error, lidar frame
  double source_cell_m = 2.0;
  std::filesystem::path trajectory, report;  ///< TUM and JSON, as `ndtkit localize` writes
};
/// Positions the drive and writes its files; returns the summary (`ndtkit localize --json`).
nlohmann::json position_drive(const config::Config& cfg, const PositioningRun& run);

}  // namespace ndtkit::experiments
