// SPDX-License-Identifier: BSD-3-Clause
// ndtkit.Drive (any drive `ndtkit` reads, or a simulated one generated on demand), the localizer
// stepped scan by scan, whole-drive positioning as `ndtkit localize` does it, and the evaluator.
#include <fmt/format.h>

#include "app_common.hpp"
#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localization/drive.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/scenario.hpp"

namespace ndtkit::python {
namespace {

/// Python holds drives by shared pointer; the library's are const (a drive is read only).
using Drive = std::shared_ptr<io::ScanSource>;
Drive held(std::shared_ptr<const io::ScanSource> d) {
  return std::const_pointer_cast<io::ScanSource>(d);
}

py::array_t<double> poses_array(const std::vector<Eigen::Isometry3d>& poses) {
  py::array_t<double> a({py::ssize_t(poses.size()), py::ssize_t(4), py::ssize_t(4)});
  double* out = a.mutable_data();
  for (const Eigen::Isometry3d& T : poses)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) *out++ = T.matrix()(r, c);
  return a;
}

std::vector<Eigen::Isometry3d> poses_of(const py::array_t<double>& a, const char* what) {
  if (a.ndim() != 3 || a.shape(1) != 4 || a.shape(2) != 4)
    throw InvalidArgument(fmt::format("{}: expected poses of shape (N, 4, 4)", what));
  std::vector<Eigen::Isometry3d> out;
  const auto v = a.unchecked<3>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) M(r, c) = v(i, r, c);
    out.push_back(isometry_of(M, fmt::format("{}[{}]", what, i)));
  }
  return out;
}

py::dict gnss_dict(const std::vector<io::GnssFix>& fixes) {
  py::array_t<double> t(py::ssize_t(fixes.size())), sigma(py::ssize_t(fixes.size()));
  py::array_t<double> xyz({py::ssize_t(fixes.size()), py::ssize_t(3)});
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    t.mutable_at(i) = fixes[i].t, sigma.mutable_at(i) = fixes[i].sigma_m;
    for (int k = 0; k < 3; ++k) xyz.mutable_at(i, k) = fixes[i].position[k];
  }
  py::dict d;
  d["t"] = t, d["position"] = xyz, d["sigma_m"] = sigma;
  return d;
}

py::dict estimate_dict(const localization::ScanEstimate& e) {
  py::dict d;
  d["T_map_lidar"] = matrix_of(e.T_map_lidar);
  d["stamp"] = e.stamp, d["ok"] = e.ok, d["recovered"] = e.recovered;
  d["degenerate"] = e.degenerate, d["status"] = e.status, d["rejected"] = e.rejected;
  d["iterations"] = e.iterations, d["score"] = e.score;
  d["inlier_share"] = e.agreement.inlier_share, d["nvtl"] = e.agreement.nvtl;
  d["covariance"] = Eigen::MatrixXd(e.covariance), d["time_ms"] = e.time_ms;
  return d;
}

/// `ndtkit localize`'s run of `drive` on the map at `map_path`: the same start, settings and poses.
py::dict localize(const std::string& map_path, const io::ScanSource& drive,
                  const std::string& method, const std::string& init, const config::Config& cfg,
                  const std::string& frames) {
  cfg.validate();
  const registration::Method m = registration::method_from_string(method);
  tracking::MapWindow window(map_path, app::map_window_config(cfg, m));
  localization::DriveConfig dc = app::drive_config(cfg, m);
  dc.start.from = init == "gt"     ? localization::StartFrom::reference
                  : init == "gnss" ? localization::StartFrom::gnss
                                   : localization::StartFrom::pose;
  if (dc.start.from == localization::StartFrom::pose) dc.start.pose = app::parse_pose(init, "init");
  const auto f = io::parse_frame_range(frames, drive.size());
  localization::DriveResult r;
  {
    py::gil_scoped_release free;
    localization::DriveLocalizer run(drive, f, app::sequence_gnss(drive, "online", false), window,
                                     dc);
    r = run.run();
  }
  py::dict d;
  d["stamps"] = r.trajectory.stamps;
  d["poses"] = poses_array(r.trajectory.poses);
  d["frames"] = r.frames;
  d["ok"] = r.ok, d["recovered"] = r.recovered, d["skipped"] = r.skipped.size();
  py::list scans;
  for (const auto& e : r.scans) scans.append(estimate_dict(e));
  d["scans"] = scans;
  return d;
}

void bind_localizer(py::module_& m) {
  py::class_<localization::Localizer>(m, "Localizer",
                                      "Positioning on a map, one scan at a time (D2D or P2D).")
      .def(py::init([](const registration::NdtTarget& target, const config::Config& cfg,
                       const std::string& method) {
             cfg.validate();
             const localization::DriveConfig dc =
                 app::drive_config(cfg, registration::method_from_string(method));
             return std::make_unique<localization::Localizer>(target, dc.localizer, dc.registration,
                                                              dc.source, dc.source_cells);
           }),
           py::arg("target"), py::arg("config") = config::Config(), py::arg("method") = "d2d",
           py::keep_alive<1, 2>())
      .def(
          "reset",
          [](localization::Localizer& l, const Eigen::Matrix4d& T, double stamp,
             const std::optional<Eigen::Matrix4d>& motion, double period_s) {
            std::optional<Eigen::Isometry3d> v;
            if (motion) v = isometry_of(*motion, "motion_per_scan");
            l.reset(isometry_of(T, "reset"), stamp, v, period_s);
          },
          py::arg("T_map_lidar"), py::arg("stamp"), py::arg("motion_per_scan") = py::none(),
          py::arg("scan_period_s") = 0.1,
          "The pose before the first scan, and the motion per scan (T_prev^-1 T_cur) if known: "
          "without it the first scans are not deskewed.")
      .def(
          "step",
          [](localization::Localizer& l, const PointCloud& scan, double stamp) {
            localization::ScanEstimate e;
            {
              py::gil_scoped_release free;
              e = l.step(scan, stamp);
            }
            return estimate_dict(e);
          },
          py::arg("scan"), py::arg("stamp"),
          "Positions one scan (stamp: its sweep start, s). Returns T_map_lidar, ok, status, ...");
}

void bind_eval(py::module_& m) {
  m.def(
      "ape",
      [](const py::array_t<double>& ref, const py::array_t<double>& est, bool align) {
        eval::PosePairs p{poses_of(ref, "reference"), poses_of(est, "estimate")};
        if (p.ref.size() != p.est.size() || p.ref.empty())
          throw InvalidArgument("ape: reference and estimate need the same, non-zero length");
        if (align) eval::align_se3(p);
        return eval::ape_translation(p);
      },
      py::arg("reference"), py::arg("estimate"), py::arg("align") = false,
      "Absolute position error per pose, m (evo's APE translation part); align: SE(3) Umeyama.");
  m.def(
      "rpe",
      [](const py::array_t<double>& ref, const py::array_t<double>& est, double delta_m) {
        eval::PosePairs p{poses_of(ref, "reference"), poses_of(est, "estimate")};
        if (p.ref.size() != p.est.size())
          throw InvalidArgument("rpe: reference and estimate need the same length");
        return eval::rpe_translation(p, delta_m);
      },
      py::arg("reference"), py::arg("estimate"), py::arg("delta_m") = 10.0,
      "Relative position error over `delta_m` of path, m (evo's RPE translation part).");
  m.def(
      "evaluate_positioning",
      [](const py::array_t<double>& ref, const py::array_t<double>& est, double threshold_m) {
        eval::PosePairs p{poses_of(ref, "reference"), poses_of(est, "estimate")};
        if (p.ref.size() != p.est.size() || p.ref.empty())
          throw InvalidArgument(
              "evaluate_positioning: reference and estimate need the same, "
              "non-zero length");
        const eval::PositioningReport r =
            eval::evaluate_positioning(p, Eigen::Isometry3d::Identity(), threshold_m);
        py::dict d;
        d["scans"] = r.scans, d["successful"] = r.successful, d["success_pct"] = r.success_pct;
        d["ate_pos_m"] = r.ate_pos_m, d["ate_rot_deg"] = r.ate_rot_deg;
        d["ate_pos_success_m"] = r.ate_pos_success_m;
        d["ate_rot_success_deg"] = r.ate_rot_success_deg;
        d["pos_err_m"] = r.pos_err_m, d["rot_err_deg"] = r.rot_err_deg;
        d["rms_pos_axes_m"] = Eigen::Vector3d(r.rms_pos_axes_m);
        d["rms_rot_axes_deg"] = Eigen::Vector3d(r.rms_rot_axes_deg);
        return d;
      },
      py::arg("reference"), py::arg("estimate"), py::arg("success_threshold_m") = 1.0,
      "ROADVIEW D5.7's positioning metrics (Eq. 2-7): success %, ATE position and rotation over "
      "all and over successful scans, per-scan errors, RMS per axis of the reference frame.");
}

}  // namespace

void bind_drive(py::module_& m) {
  py::class_<io::ScanSource, Drive>(m, "Drive",
                                    "An ordered drive of lidar scans; drive[i] is scan i.")
      .def("__len__", &io::ScanSource::size)
      .def(
          "__getitem__",
          [](const io::ScanSource& d, py::ssize_t i) {
            const py::ssize_t n = py::ssize_t(d.size());
            if (i < 0) i += n;
            if (i < 0 || i >= n) throw py::index_error(fmt::format("scan {} of {}", i, n));
            py::gil_scoped_release free;
            return d.scan(std::size_t(i));
          },
          py::arg("i"))
      .def_property_readonly("name", &io::ScanSource::name)
      .def_property_readonly(
          "stamps", [](const io::ScanSource& d) { return py::array(py::cast(d.stamps())); })
      .def_property_readonly("has_poses", &io::ScanSource::has_poses)
      .def_property_readonly("has_labels", &io::ScanSource::has_labels)
      .def_property_readonly("has_point_times", &io::ScanSource::has_point_times)
      .def_property_readonly(
          "poses", [](const io::ScanSource& d) { return poses_array(d.lidar_poses()); },
          "(N, 4, 4) reference T_lidar0_lidar (ValueError without poses)")
      .def(
          "gnss",
          [](const io::ScanSource& d, const std::string& kind) {
            return gnss_dict(d.gnss(kind == "ppk" ? io::GnssKind::ppk : io::GnssKind::online));
          },
          py::arg("kind") = "online", "GNSS fixes: t, position (N, 3), sigma_m.")
      .def("__repr__", [](const io::ScanSource& d) {
        return fmt::format("<ndtkit.Drive {}: {} scans>", d.name(), d.size());
      });
  m.def(
      "open_drive",
      [](const std::string& path, const std::string& poses, const std::string& lidar_topic,
         const std::string& geodetic_origin) -> Drive {
        app::DriveOption o;
        o.lidar_topic = lidar_topic, o.geodetic_origin = geodetic_origin;
        return held(app::open_sequence(path, {poses, "tum"}, o));
      },
      py::arg("path"), py::arg("poses") = "", py::arg("lidar_topic") = "",
      py::arg("geodetic_origin") = "",
      "A drive by path, as every `ndtkit` command opens it: a KITTI folder, a folder of scans, a "
      "pcap capture or a recording (ROS 1 bag, rosbag2, MCAP); poses: a TUM file replacing its "
      "reference poses.");
  m.def(
      "simulate",
      [](const std::string& scenario, std::size_t drive) -> Drive {
        return held(std::make_shared<sim::SimulatedDrive>(sim::load_scenario(scenario), drive));
      },
      py::arg("scenario"), py::arg("drive") = 0,
      "Drive `drive` of a scenario file (config/scenarios/*.yaml), its sweeps generated on "
      "demand as they are read.");
  m.def("localize", &localize, py::arg("map"), py::arg("drive"), py::arg("method") = "d2d",
        py::arg("init") = "gt", py::arg("config") = config::Config(), py::arg("frames") = "0:",
        "Positions a whole drive on a map file or tile folder as `ndtkit localize` does (init: "
        "gt, gnss or \"x y z roll pitch yaw\"). Returns stamps, poses (N, 4, 4), frames, ok, "
        "recovered, skipped and per-scan estimates.");
  m.def(
      "parse_pose",
      [](const std::string& text) { return matrix_of(app::parse_pose(text, "parse_pose")); },
      py::arg("text"),
      "\"x y z roll pitch yaw\" (m, deg; R = Rz(yaw) Ry(pitch) Rx(roll)) as a 4x4 pose, as the "
      "command line's --init reads it.");
  bind_localizer(m);
  bind_eval(m);
}

}  // namespace ndtkit::python
