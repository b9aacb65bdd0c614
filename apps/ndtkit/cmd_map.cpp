// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::app {
namespace {

struct BuildOptions {
  CommonOptions common;
  std::string sequence, frames = "0:", type = "ndt", output;
  double cell_size = 0.0;
};

void run_build(const BuildOptions& o) {
  config::Config cfg = load(o.common);
  if (o.type != "ndt") {
    throw InvalidArgument("map build --type " + o.type +
                          ": only 'ndt' is available in this version (EA-NDT is being built)");
  }
  if (o.cell_size > 0.0) cfg.map.cell_size_m = o.cell_size;
  cfg.validate();
  const io::KittiSequence seq(o.sequence);
  if (!seq.has_poses()) throw InvalidArgument(o.sequence + ": map build needs poses.txt");
  const auto frames = io::parse_frame_range(o.frames, seq.size());
  spdlog::info("building {} map from {} scans of {} at {} m", o.type, frames.size(), o.sequence,
               cfg.map.cell_size_m);
  const auto t0 = std::chrono::steady_clock::now();
  map::BuildReport rep;
  auto last = t0;
  const map::NdtMap m = map::build_ndt_map(
      seq, frames, cfg.map, cfg.source.min_range_m, cfg.registration.num_threads, &rep,
      [&](std::size_t done, std::size_t total) {
        const auto now = std::chrono::steady_clock::now();
        if (done == total || now - last > std::chrono::seconds(2)) {
          spdlog::info("  scan {}/{}", done, total);
          last = now;
        }
      });
  map::save_ndt_map(o.output, m);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const map::MapFileInfo info = map::read_map_file(o.output).info;
  if (rep.dropped_non_finite > 0) {
    spdlog::warn("dropped {} non-finite points", rep.dropped_non_finite);
  }
  spdlog::info("wrote {}: {} cells, {} B ({:.1f} s, {:.2f} M points/s)", o.output, info.cells,
               info.file_bytes, secs, rep.points_in / secs / 1e6);
  if (o.common.json) {
    std::cout << nlohmann::json{{"map", o.output},
                                {"type", map::to_string(info.type)},
                                {"cells", info.cells},
                                {"cell_bytes", info.cell_bytes},
                                {"bytes", info.file_bytes},
                                {"size_eq8_bytes", info.cells * info.cell_bytes},
                                {"cell_size_m", info.cell_size_m},
                                {"scans", rep.scans},
                                {"points_in", rep.points_in},
                                {"points_used", rep.points_used},
                                {"dropped_non_finite", rep.dropped_non_finite},
                                {"time_s", secs}}
                     .dump(2)
              << "\n";
  }
}

void run_info(const std::string& path, bool json) {
  const map::MapFileInfo info = map::read_map_file(path).info;
  const nlohmann::json j{{"map", path},
                         {"type", map::to_string(info.type)},
                         {"version", info.version},
                         {"frame", info.frame},
                         {"cells", info.cells},
                         {"cell_bytes", info.cell_bytes},
                         {"bytes", info.file_bytes},
                         {"size_eq8_bytes", info.cells * info.cell_bytes},
                         {"cell_size_m", info.cell_size_m},
                         {"min_points_per_cell", info.min_points_per_cell},
                         {"origin", {info.origin.x(), info.origin.y(), info.origin.z()}}};
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    for (const auto& [k, v] : j.items()) std::cout << k << ": " << v.dump() << "\n";
  }
}

}  // namespace

void register_map(CLI::App& app) {
  auto* map_cmd = app.add_subcommand("map", "build and inspect NDT maps");
  map_cmd->require_subcommand(1);
  auto bo = std::make_shared<BuildOptions>();
  auto* build = map_cmd->add_subcommand("build", "build a map from a posed scan sequence");
  build->add_option("--sequence", bo->sequence, "sequence directory (SemanticKITTI layout)")
      ->required();
  build->add_option("--frames", bo->frames, "A:B[:STEP], B exclusive (default: all)");
  build->add_option("--type", bo->type, "map type")->check(CLI::IsMember({"ndt", "ea-ndt"}));
  build->add_option("--cell-size", bo->cell_size, "cell size, metres (default: config)");
  build->add_option("-o,--output", bo->output, "map file to write")->required();
  add_common(*build, bo->common);
  build->callback([bo] { run_build(*bo); });

  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* info = map_cmd->add_subcommand("info", "print a map file's header and size");
  info->add_option("map", *path, "map file")->required();
  info->add_flag("--json", *json, "print JSON");
  info->callback([path, json] { run_info(*path, *json); });
}

}  // namespace ndtkit::app
