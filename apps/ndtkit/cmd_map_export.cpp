// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit map export`: a map handed on to other tools (docs/exports.md).
#include <spdlog/spdlog.h>

#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/interop/autoware.hpp"
#include "ndtkit/interop/las.hpp"
#include "ndtkit/interop/map_export.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::app {
namespace {

struct ExportOptions {
  std::string map, output, format = "cells-pcd";
  std::size_t points_per_cell = 20;
  double tile_size_m = 20.0;
  bool json = false;
};

void run_export(const ExportOptions& o) {
  const map::MapFileContent m = map::read_map_file(o.map);
  nlohmann::json j{{"map", o.map},
                   {"output", o.output},
                   {"format", o.format},
                   {"cells", m.cells.size()},
                   {"type", map::to_string(m.info.type)}};
  if (o.format == "cells-pcd") {
    interop::write_cells_pcd(o.output, m);
    j["points"] = m.cells.size();
  } else {
    const PointCloud points = interop::sample_cells(m, o.points_per_cell);
    j["points"] = points.size();
    j["points_per_cell"] = o.points_per_cell;
    if (o.format == "points-pcd") {
      io::write_pcd(o.output, points);
    } else if (o.format == "las") {
      interop::write_las(o.output, points);
    } else {
      const interop::AutowareTiles t =
          interop::write_autoware_tiles(o.output, points, o.tile_size_m);
      j["tiles"] = t.tiles;
      j["tile_size_m"] = t.tile_size_m;
    }
  }
  spdlog::info("{}: {} cells -> {} ({}, {} points)", o.map, m.cells.size(), o.output, o.format,
               j["points"].get<std::size_t>());
  if (o.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void register_map_export(CLI::App& map_cmd) {
  auto o = std::make_shared<ExportOptions>();
  auto* cmd = map_cmd.add_subcommand(
      "export",
      "hand a map on to other tools: PCD cells, sampled points as PCD or LAS 1.4, or "
      "Autoware's divided point-cloud map");
  cmd->add_option("--map", o->map, "map file (NDT or EA-NDT)")->required();
  cmd->add_option("-o,--output", o->output,
                  "cells-pcd, points-pcd: a .pcd file; las: a .las file; autoware: a folder")
      ->required();
  cmd->add_option("--format", o->format,
                  "cells-pcd (means with covariance fields, default), points-pcd, las (classes as "
                  "ASPRS codes) or autoware (PCD tiles and pointcloud_map_metadata.yaml)")
      ->check(CLI::IsMember({"cells-pcd", "points-pcd", "las", "autoware"}));
  cmd->add_option("--points-per-cell", o->points_per_cell,
                  "points drawn from each cell's Gaussian (default 20)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000}));
  cmd->add_option("--tile-size", o->tile_size_m, "autoware: tile edge, m (default 20)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] { run_export(*o); });
}

}  // namespace ndtkit::app
