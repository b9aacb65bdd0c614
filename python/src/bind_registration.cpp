// SPDX-License-Identifier: BSD-3-Clause
// ndtkit.Config (the configuration `ndtkit config dump` prints), ndtkit.Target and
// ndtkit.register: one scan registered as `ndtkit register` registers it, with the same settings,
// result and verdict.
#include <fmt/format.h>

#include <chrono>

#include "app_common.hpp"
#include "common.hpp"
#include "ndtkit/config/config.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/localization/register_scan.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::python {
namespace {

void bind_settings(py::module_& m) {
  using registration::RegistrationSettings;
  py::enum_<registration::Method>(m, "Method")
      .value("p2d", registration::Method::p2d)
      .value("d2d", registration::Method::d2d);
  py::class_<RegistrationSettings>(m, "RegistrationSettings", "The registration: section.")
      .def(py::init<>())
      .def_readwrite("max_iterations", &RegistrationSettings::max_iterations)
      .def_readwrite("translation_tolerance_m", &RegistrationSettings::translation_tolerance_m)
      .def_readwrite("rotation_tolerance_rad", &RegistrationSettings::rotation_tolerance_rad)
      .def_readwrite("outlier_ratio", &RegistrationSettings::outlier_ratio)
      .def_readwrite("max_step_m", &RegistrationSettings::max_step_m)
      .def_readwrite("max_step_rad", &RegistrationSettings::max_step_rad)
      .def_readwrite("coarse_stride", &RegistrationSettings::coarse_stride)
      .def_readwrite("num_threads", &RegistrationSettings::num_threads);
  py::class_<registration::SourceConfig>(m, "SourceConfig", "The source: section.")
      .def(py::init<>())
      .def_readwrite("voxel_m", &registration::SourceConfig::voxel_m)
      .def_readwrite("cell_size_m", &registration::SourceConfig::cell_size_m)
      .def_readwrite("min_range_m", &registration::SourceConfig::min_range_m)
      .def_readwrite("split_by_class", &registration::SourceConfig::split_by_class);
  py::class_<map::NdtMapConfig>(m, "NdtMapConfig", "The map: section.")
      .def(py::init<>())
      .def_readwrite("cell_size_m", &map::NdtMapConfig::cell_size_m)
      .def_readwrite("min_points_per_cell", &map::NdtMapConfig::min_points_per_cell)
      .def_readwrite("min_eigen_ratio", &map::NdtMapConfig::min_eigen_ratio)
      .def_readwrite("sample_voxel_m", &map::NdtMapConfig::sample_voxel_m);
  py::class_<config::Config>(m, "Config",
                             "The whole configuration; its sections are settable in place.")
      .def(py::init<>())
      .def_static(
          "load", [](const std::string& path) { return config::load_config(path); },
          py::arg("path"), "A YAML configuration file (fields it names override the defaults).")
      .def(
          "apply_yaml",
          [](config::Config& c, const std::string& text) { config::apply_yaml(text, c, "yaml"); },
          py::arg("text"), "Overrides the fields the YAML text names.")
      .def("dump", [](const config::Config& c) { return config::dump_config(c); })
      .def("validate", &config::Config::validate)
      .def_readwrite("registration", &config::Config::registration)
      .def_readwrite("source", &config::Config::source)
      .def_readwrite("map", &config::Config::map);
}

py::dict result_dict(const localization::ScanRegistration& s) {
  const registration::RegistrationResult& r = s.result;
  py::dict d;
  d["T_target_source"] = matrix_of(r.T_target_source);
  d["converged"] = s.accepted();
  d["judgement"] = localization::to_string(s.verdict);
  d["reason"] = registration::to_string(r.reason);
  d["iterations"] = r.iterations;
  d["evaluations"] = r.evaluations;
  d["score"] = r.score;
  d["correspondences"] = r.num_correspondences;
  d["source_elements"] = r.num_source;
  d["hessian"] = Eigen::MatrixXd(r.H);
  d["minimum"] = s.minimum;
  d["transform_probability"] = s.transform_probability;
  d["nvtl"] = s.nvtl;
  d["inlier_share"] = s.inlier_share;
  d["time_ms"] = r.time_ms;
  return d;
}

}  // namespace

void bind_registration(py::module_& m) {
  bind_settings(m);
  py::class_<registration::NdtTarget>(m, "Target",
                                      "NDT cells to register to: a map file's, or a cloud's.")
      .def_static(
          "from_map_file",
          [](const std::string& path) {
            return registration::make_target(map::read_map_file(path));
          },
          py::arg("path"), "The cells of an NDT or EA-NDT map file (or one tile).")
      .def_static(
          "from_cloud",
          [](const PointCloud& cloud, const config::Config& cfg) {
            if (cloud.empty()) throw InvalidArgument("Target.from_cloud: the cloud is empty");
            return app::cloud_target(cloud, cfg);
          },
          py::arg("cloud"), py::arg("config") = config::Config(),
          "An NDT map of the cloud's points past source.min_range_m, in map.cell_size_m cells "
          "(as `ndtkit register --target CLOUD`).")
      .def("__len__", &registration::NdtTarget::size)
      .def_property_readonly("cell_size_m", &registration::NdtTarget::leaf_size);
  m.def(
      "register",
      [](const registration::NdtTarget& target, const PointCloud& source, const std::string& method,
         const std::optional<Eigen::Matrix4d>& init, const config::Config& cfg,
         double coarse_cell_m) {
        cfg.validate();
        const localization::RegisterConfig rc =
            app::register_config(cfg, registration::method_from_string(method), coarse_cell_m);
        const Eigen::Isometry3d T_init =
            init ? isometry_of(*init, "init") : Eigen::Isometry3d::Identity();
        localization::ScanRegistration s;
        const auto t0 = std::chrono::steady_clock::now();
        {
          py::gil_scoped_release free;
          s = localization::register_scan(target, source, T_init, rc);
        }
        py::dict d = result_dict(s);
        d["call_ms"] =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        return d;
      },
      py::arg("target"), py::arg("source"), py::arg("method") = "p2d", py::arg("init") = py::none(),
      py::arg("config") = config::Config(), py::arg("coarse_cell_m") = 0.0,
      "Registers `source` to `target` from T_target_source `init` (4x4) by P2D or D2D-NDT as "
      "`ndtkit register` does. Returns its --json keys: T_target_source (4x4), converged (the "
      "verdict is ok), judgement, reason, iterations, evaluations, score, correspondences, "
      "source_elements, hessian (6x6, rho then phi), minimum, transform_probability, nvtl, "
      "inlier_share, time_ms; and call_ms, the C++ call's own duration.");
}

}  // namespace ndtkit::python
