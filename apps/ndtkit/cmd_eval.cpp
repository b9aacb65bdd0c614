// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/trajectory.hpp"

namespace ndtkit::app {
namespace {

struct EvalOptions {
  std::string gt, est, format = "tum", gt_format, est_format, align = "none", gt_times, est_times;
  std::string map_offset = "0 0 0 0 0 0";
  std::string gt_calib, est_calib;  ///< KITTI calib.txt: camera poses become lidar poses; "none"
  double rpe_delta_m = 10.0, max_diff_s = 0.01, success_m = 1.0;
  bool json = false;
};

nlohmann::json to_json(const eval::ErrorStats& s) {
  return {{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
          {"std", s.std},     {"min", s.min},   {"max", s.max},   {"sse", s.sse}};
}

/// A trajectory; with `calib` (a KITTI calib.txt) its camera poses P become lidar poses
/// Tr^-1 P Tr. A KITTI sequence's poses.txt (calib.txt beside it) is camera poses: without
/// `calib` it is refused, since ndtkit's estimates are lidar poses (a silent frame mix-up gives
/// metres of error). "none": the poses as they are.
io::Trajectory read(const std::string& path, const std::string& format, const std::string& times,
                    const std::string& calib, const char* option) {
  io::Trajectory t = format == "tum" ? io::read_tum(path) : io::read_kitti_trajectory(path, times);
  if (t.size() == 0) throw FormatError(fmt::format("{}: no poses", path));
  const std::filesystem::path beside = std::filesystem::path(path).parent_path() / "calib.txt";
  if (calib.empty() && format == "kitti" && std::filesystem::path(path).filename() == "poses.txt" &&
      std::filesystem::exists(beside)) {
    throw InvalidArgument(fmt::format(
        "{}: a KITTI sequence's poses.txt holds camera poses (T_cam0_camk): give {} {} to compare "
        "lidar poses (ndtkit's estimates are lidar poses), or {} none to compare them as they are",
        path, option, beside.string(), option));
  }
  if (calib.empty() || calib == "none") return t;
  const Eigen::Isometry3d Tr = io::read_kitti_calib_tr(calib);
  for (Eigen::Isometry3d& P : t.poses) P = Tr.inverse() * P * Tr;
  return t;
}

void run(const EvalOptions& o) {
  const io::Trajectory gt = read(o.gt, o.gt_format.empty() ? o.format : o.gt_format, o.gt_times,
                                 o.gt_calib, "--gt-calib");
  const io::Trajectory est = read(o.est, o.est_format.empty() ? o.format : o.est_format,
                                  o.est_times, o.est_calib, "--est-calib");
  eval::PosePairs pairs = eval::matched(gt, est, o.max_diff_s);
  const eval::AlignmentCheck check = eval::alignment_check(pairs);
  const bool degenerate = o.align == "se3" && check.degenerate;
  if (o.align == "se3") eval::align_se3(pairs);
  if (degenerate) {
    spdlog::warn(
        "--align se3: the reference path is nearly a straight line ({:.3f} m across, {:.1f} m "
        "along): "
        "the rotation about it is undetermined, rotation errors are not reported (use --align "
        "none)",
        check.spread_across_m, check.spread_along_m);
  }
  const Eigen::Isometry3d T_ref_map = parse_pose(o.map_offset, "--map-offset");
  const eval::PositioningReport pos = eval::evaluate_positioning(pairs, T_ref_map, o.success_m);
  const eval::ErrorStats ape = eval::statistics(eval::ape_translation(pairs));
  const auto rpe_errors = eval::rpe_translation(pairs, o.rpe_delta_m);
  const eval::ErrorStats rpe = eval::statistics(rpe_errors);
  nlohmann::json j{{"scans", pos.scans},
                   {"success_pct", pos.success_pct},
                   {"ate_pos_m", pos.ate_pos_m},
                   {"ate_rot_deg", pos.ate_rot_deg},
                   {"ate_pos_success_m", pos.ate_pos_success_m},
                   {"ate_rot_success_deg", pos.ate_rot_success_deg},
                   {"rms_pos_axes_m", app::to_json(pos.rms_pos_axes_m)},
                   {"mean_pos_axes_m", app::to_json(pos.mean_pos_axes_m)},
                   {"rms_rot_axes_deg", app::to_json(pos.rms_rot_axes_deg)},
                   {"mean_rot_axes_deg", app::to_json(pos.mean_rot_axes_deg)},
                   {"align", o.align},
                   {"align_degenerate", degenerate},
                   {"path_spread_along_m", check.spread_along_m},
                   {"path_spread_across_m", check.spread_across_m},
                   {"ape_translation_m", to_json(ape)},
                   {"rpe_translation_m", to_json(rpe)},
                   {"rpe_delta_m", o.rpe_delta_m}};
  if (degenerate)  // no rotation figure of an undetermined rotation
    for (const char* k :
         {"ate_rot_deg", "ate_rot_success_deg", "rms_rot_axes_deg", "mean_rot_axes_deg"})
      j[k] = nullptr;
  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  if (degenerate) {
    std::cout << fmt::format(
        "scans {}  success {:.1f} %  ATE {:.4f} m / rotation undetermined (straight path)\n"
        "APE translation: rmse {:.6f} mean {:.6f} median {:.6f} max {:.6f} m\n",
        pos.scans, pos.success_pct, pos.ate_pos_m, ape.rmse, ape.mean, ape.median, ape.max);
    return;
  }
  std::cout << fmt::format(
      "scans {}  success {:.1f} %  ATE {:.4f} m / {:.4f} deg  (successful: {:.4f} m / {:.4f} deg)\n"
      "per axis (reference lidar frame), RMS: x/y/z {:.4f} {:.4f} {:.4f} m, roll/pitch/yaw {:.4f} "
      "{:.4f} {:.4f} deg\n"
      "APE translation: rmse {:.6f} mean {:.6f} median {:.6f} max {:.6f} m\n"
      "RPE translation ({} m): rmse {:.6f} mean {:.6f} median {:.6f} max {:.6f} m ({} pairs)\n",
      pos.scans, pos.success_pct, pos.ate_pos_m, pos.ate_rot_deg, pos.ate_pos_success_m,
      pos.ate_rot_success_deg, pos.rms_pos_axes_m.x(), pos.rms_pos_axes_m.y(),
      pos.rms_pos_axes_m.z(), pos.rms_rot_axes_deg.x(), pos.rms_rot_axes_deg.y(),
      pos.rms_rot_axes_deg.z(), ape.rmse, ape.mean, ape.median, ape.max, o.rpe_delta_m, rpe.rmse,
      rpe.mean, rpe.median, rpe.max, rpe.count);
}

}  // namespace

void register_eval(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  auto* cmd =
      app.add_subcommand("eval", "positioning errors (ROADVIEW D5.7 Eq. 2-7) and evo APE/RPE");
  cmd->add_option("--gt", o->gt, "reference trajectory (T_R^L)")->required();
  cmd->add_option("--est", o->est, "estimated trajectory (T_M^L)")->required();
  cmd->add_option("--format", o->format, "tum or kitti")->check(CLI::IsMember({"tum", "kitti"}));
  cmd->add_option("--gt-format", o->gt_format, "format of --gt only (default: --format)")
      ->check(CLI::IsMember({"tum", "kitti"}));
  cmd->add_option("--est-format", o->est_format, "format of --est only (default: --format)")
      ->check(CLI::IsMember({"tum", "kitti"}));
  cmd->add_option("--align", o->align, "none or se3 (Umeyama, no scale)")
      ->check(CLI::IsMember({"none", "se3"}));
  cmd->add_option("--gt-times", o->gt_times, "KITTI: timestamps of the reference");
  cmd->add_option("--est-times", o->est_times, "KITTI: timestamps of the estimate");
  cmd->add_option(
      "--gt-calib", o->gt_calib,
      "KITTI calib.txt: --gt's camera poses become lidar poses (Tr^-1 P Tr); none: as they are");
  cmd->add_option("--est-calib", o->est_calib, "the same for --est");
  cmd->add_option("--map-offset", o->map_offset, "T_R^M \"x y z roll pitch yaw\" (m, deg)");
  cmd->add_option("--rpe-delta-m", o->rpe_delta_m, "RPE pair distance along the path, m");
  cmd->add_option("--max-diff", o->max_diff_s, "TUM: largest timestamp difference to associate, s");
  cmd->add_option("--success-m", o->success_m, "success threshold on the position error, m");
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] { run(*o); });
}

}  // namespace ndtkit::app
