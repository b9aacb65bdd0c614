// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/localization/register_scan.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"

namespace ndtkit::app {
namespace {

struct RegisterOptions {
  CommonOptions common;
  std::string target, source, method = "p2d", init = "0 0 0 0 0 0";
  std::string output_transform, output_cloud;
  double target_cell = 0.0, source_cell = 0.0;
  double coarse_cell = 0.0;  ///< D2D: coarse stage's source cell size, m (0 = one stage)
  int neighbourhood = 0;
};

/// T as 4 rows of 4 numbers at full precision, atomically.
void write_transform(const std::string& path, const Eigen::Isometry3d& T) {
  std::string s;
  for (int row = 0; row < 4; ++row)
    s += fmt::format("{} {} {} {}\n", T(row, 0), T(row, 1), T(row, 2), T(row, 3));
  io::write_file_atomic(path, s);
}

/// The source cloud in the target's frame (.pcd or .ply by the extension), atomically.
void write_aligned_cloud(const std::string& path, const PointCloud& scan,
                         const Eigen::Isometry3d& T) {
  const PointCloud aligned = transformed(scan, T, "target");
  if (path.ends_with(".ply"))
    io::write_ply(path, aligned);
  else if (path.ends_with(".pcd"))
    io::write_pcd(path, aligned);
  else
    throw InvalidArgument(fmt::format("--output-cloud {}: .pcd or .ply", path));
}

/// A registration that did not converge: the command's exit status is 3.
class NotConverged : public Error {
 public:
  using Error::Error;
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
  return cloud_target(io::read_cloud(o.target), cfg);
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
  const localization::RegisterConfig rc =
      register_config(cfg, registration::method_from_string(o.method), o.coarse_cell);
  const localization::ScanRegistration fit = localization::register_scan(target, scan, T_init, rc);
  const registration::RegistrationResult& r = fit.result;
  const Eigen::Vector3d t = r.T_target_source.translation();
  spdlog::info("{}: {} after {} iterations ({:.1f} ms), t = [{:.4f} {:.4f} {:.4f}] m", o.method,
               registration::to_string(r.reason), r.iterations, r.time_ms, t.x(), t.y(), t.z());
  spdlog::info(
      "fitness: transform probability {:.3f}, nvtl {:.3f}, {:.1f} % of points on the target{}",
      fit.transform_probability, fit.nvtl, 100.0 * fit.inlier_share,
      fit.minimum
          ? ""
          : "; the result is no minimum of the cost (its Hessian is not positive definite)");
  if (!o.output_transform.empty()) write_transform(o.output_transform, r.T_target_source);
  if (!o.output_cloud.empty()) write_aligned_cloud(o.output_cloud, scan, r.T_target_source);
  const char* judgement = localization::to_string(fit.verdict);
  const bool converged = fit.accepted();
  const double min_share = rc.min_inlier_share;
  if (o.common.json) {
    nlohmann::json j = to_json(r);
    j["converged"] = converged;
    j["judgement"] = judgement;
    j["minimum"] = fit.minimum;
    j["transform_probability"] = fit.transform_probability;
    j["nvtl"] = fit.nvtl;
    j["inlier_share"] = fit.inlier_share;
    j["method"] = o.method;
    j["target_cell_m"] = target.leaf_size();
    j["source_cell_m"] = o.method == "d2d" ? cfg.source.cell_size_m : 0.0;
    j["coarse_cell_m"] =
        o.method == "d2d" && o.coarse_cell > cfg.source.cell_size_m ? o.coarse_cell : 0.0;
    j["target_cells"] = target.size();
    j["target_index_ms"] = index_ms;  // the neighbour indexes, built before time_ms
    std::cout << j.dump(2) << "\n";
  }
  if (!converged) {
    throw NotConverged(fmt::format(
        "{}: {} ({}; {:.1f} % of the points on the target, localization.min_inlier_share {:.2f})",
        o.method, r.converged ? "not accepted" : "did not converge", judgement,
        100.0 * fit.inlier_share, min_share));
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
  cmd->add_option("--output-transform", o->output_transform,
                  "write T_target_source as a 4x4 matrix (text, row by row)")
      ->check(output_file());
  cmd->add_option("--output-cloud", o->output_cloud,
                  "write the source cloud aligned (.pcd or .ply)")
      ->check(output_file());
  add_common(*cmd, o->common);
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const NotConverged& e) {
      spdlog::error("{}", e.what());
      throw CLI::RuntimeError(3);  // the outputs are written; the exit status says the fit failed
    }
  });
}

}  // namespace ndtkit::app
