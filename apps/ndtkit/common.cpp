// SPDX-License-Identifier: BSD-3-Clause
#include "common.hpp"

#include <iostream>
#include <sstream>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/threads.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/trajectory.hpp"

namespace ndtkit::app {

std::vector<io::GnssFix> sequence_gnss(const io::ScanSource& seq, const std::string& which,
                                       bool named) {
  if (which == "none") return {};
  const io::GnssKind kind = which == "ppk" ? io::GnssKind::ppk : io::GnssKind::online;
  try {
    return seq.gnss(kind, named ? io::Need::required : io::Need::optional);
  } catch (const IoError& e) {
    throw IoError("--gnss " + which + ": " + e.what());
  }
}

CLI::Validator output_file() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const std::filesystem::path p(s);
        if (std::filesystem::is_directory(p)) return s + " is a folder, not a file";
        const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
        if (!std::filesystem::is_directory(dir))
          return "folder " + dir.string() + " does not exist";
        return {};
      },
      "FILE");
}

CLI::Validator output_dir() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const std::filesystem::path p(s);
        if (std::filesystem::exists(p) && !std::filesystem::is_directory(p)) {
          return s + " is a file, not a folder";
        }
        return {};
      },
      "DIR");
}

void add_common(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--config", o.config_path, "YAML configuration (see 'ndtkit config dump')");
  cmd.add_flag("--json", o.json, "print machine-readable JSON on stdout");
  cmd.add_option("--threads", o.threads, "threads (default: the configuration's num_threads)")
      ->check(CLI::Range(1, kMaxThreads));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void write_results(const std::filesystem::path& out_dir, const nlohmann::json& result,
                   bool print_json) {
  io::write_file_atomic(out_dir / "results.json", result.dump(2) + "\n");
  if (print_json) std::cout << result.dump(2) << "\n";
}

void add_lidar_options(CLI::App& cmd, std::string& lidar, int& columns) {
  cmd.add_option("--lidar", lidar, "vls128 or hdl64 (default " + lidar + ")")
      ->check(CLI::IsMember({"vls128", "hdl64"}));
  cmd.add_option("--columns", columns,
                 "lidar columns per revolution (default " + std::to_string(columns) + ")");
}

void add_poses_option(CLI::App& cmd, PosesOption& o, const std::string& what) {
  cmd.add_option("--poses", o.file, "lidar poses of every scan (" + what + "; default: poses.txt)");
  cmd.add_option("--poses-format", o.format,
                 "tum (default) or kitti (lidar poses, as georef writes)")
      ->check(CLI::IsMember({"tum", "kitti"}));
}

std::shared_ptr<const io::ScanSource> open_sequence(const std::string& path,
                                                    const PosesOption& poses) {
  std::shared_ptr<const io::ScanSource> seq = io::open_scan_source(path);
  if (poses.file.empty()) return seq;
  const io::Trajectory t =
      poses.format == "tum" ? io::read_tum(poses.file) : io::read_kitti_trajectory(poses.file);
  return std::make_shared<io::WithPoses>(std::move(seq), t.poses, poses.file);
}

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

}  // namespace ndtkit::app
