// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"

namespace ndtkit::app {
namespace {

struct RegisterOptions {
  CommonOptions common;
  std::string target, source, method = "p2d", init = "0 0 0 0 0 0";
  double target_cell = 0.0, source_cell = 0.0;
  double coarse_cell = 0.0;  ///< D2D: coarse stage's source cell size, m (0 = one stage)
  int neighbourhood = 0;
};

/// A map file is used as it is; a point cloud becomes an NDT map at the target cell size.
registration::NdtTarget load_target(const RegisterOptions& o, const config::Config& cfg) {
  if (o.target.ends_with(".ndtmap")) {
    const map::MapFileContent m = map::read_map_file(o.target);  // NDT or EA-NDT
    if (o.target_cell > 0.0 && o.target_cell != m.info.cell_size_m) {
      throw InvalidArgument(fmt::format("--target-cell {} m differs from {}'s {} m cells",
                                        o.target_cell, o.target, m.info.cell_size_m));
    }
    return registration::make_target(m);
  }
  const PointCloud cloud =
      registration::range_filtered(io::read_cloud(o.target), cfg.source.min_range_m);
  return registration::make_target(map::build_ndt_map(cloud, cfg.map));
}

void run(const RegisterOptions& o) {
  config::Config cfg = load(o.common);
  if (o.target_cell > 0.0) cfg.map.cell_size_m = o.target_cell;
  if (o.source_cell > 0.0) cfg.source.cell_size_m = o.source_cell;
  if (o.neighbourhood) {  // applies to the method being run
    const auto nb = static_cast<registration::Neighbourhood>(o.neighbourhood);
    (o.method == "p2d" ? cfg.registration.neighbourhood : cfg.registration.d2d_neighbourhood) = nb;
  }
  cfg.validate();
  const Eigen::Isometry3d T_init = parse_pose(o.init, "--init");
  const registration::NdtTarget target = load_target(o, cfg);
  if (target.size() == 0) throw InvalidArgument(o.target + ": target has no usable NDT cell");
  const PointCloud scan = io::read_cloud(o.source);
  if (scan.empty()) throw InvalidArgument(o.source + ": source cloud is empty");
  // The target's neighbour indexes are built on first use: build every one a registration may
  // query now, so that time_ms is the registration's alone (ndtkit localize does so at load).
  const auto t_index = std::chrono::steady_clock::now();
  for (const auto nb : {registration::Neighbourhood::k1, registration::Neighbourhood::k7,
                        registration::Neighbourhood::k27}) {
    target.neighbours(nb);
  }
  const double index_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_index).count();
  registration::RegistrationResult r;
  if (o.method == "p2d") {
    const auto pts = registration::prepare_p2d_source(scan, cfg.source);
    r = registration::align_p2d(target, pts, T_init, cfg.registration);
  } else {
    r = registration::align_d2d_coarse_to_fine(target, scan, cfg.source, cfg.map, T_init,
                                               cfg.registration, o.coarse_cell);
  }
  const Eigen::Vector3d t = r.T_target_source.translation();
  spdlog::info("{}: {} after {} iterations ({:.1f} ms), t = [{:.4f} {:.4f} {:.4f}] m", o.method,
               registration::to_string(r.reason), r.iterations, r.time_ms, t.x(), t.y(), t.z());
  if (o.common.json) {
    nlohmann::json j = to_json(r);
    j["method"] = o.method;
    j["target_cell_m"] = target.leaf_size();
    j["source_cell_m"] = o.method == "d2d" ? cfg.source.cell_size_m : 0.0;
    j["coarse_cell_m"] =
        o.method == "d2d" && o.coarse_cell > cfg.source.cell_size_m ? o.coarse_cell : 0.0;
    j["target_cells"] = target.size();
    j["target_index_ms"] = index_ms;  // the neighbour indexes, built before time_ms
    std::cout << j.dump(2) << "\n";
  }
}

}  // namespace

void register_register(CLI::App& app) {
  auto o = std::make_shared<RegisterOptions>();
  auto* cmd = app.add_subcommand("register", "align a source scan to a target scan or map");
  cmd->add_option("--target", o->target, "target cloud (.pcd .ply .bin) or map (.ndtmap)")
      ->required();
  cmd->add_option("--source", o->source, "source cloud (.pcd .ply .bin)")->required();
  cmd->add_option("--method", o->method, "p2d or d2d")->check(CLI::IsMember({"p2d", "d2d"}));
  cmd->add_option("--target-cell", o->target_cell, "target NDT cell size, m (default: config)");
  cmd->add_option("--source-cell", o->source_cell, "D2D source cell size, m (default: config)");
  cmd->add_option("--coarse-cell", o->coarse_cell,
                  "D2D from a rough start: source cells of this size first (their terms summed), "
                  "then --source-cell's, m (default 0: one stage)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--neighbourhood", o->neighbourhood,
                  "target leaves per query for this method: 1, 7 or 27")
      ->check(CLI::IsMember({1, 7, 27}));
  cmd->add_option("--init", o->init,
                  "initial T_target_source \"x y z roll pitch yaw\" (m, deg; R = Rz Ry Rx)");
  add_common(*cmd, o->common);
  cmd->callback([o] { run(*o); });
}

}  // namespace ndtkit::app
