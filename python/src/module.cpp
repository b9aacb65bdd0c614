// SPDX-License-Identifier: BSD-3-Clause
// The `ndtkit` Python module (pybind11): point clouds as numpy arrays, maps, registration, drives,
// the localizer and the evaluator. ndtkit's errors arrive as Python exceptions with the C++
// message: IoError is an OSError, FormatError, ConfigError and InvalidArgument are ValueErrors.
#include <fmt/format.h>

#include "common.hpp"
#include "ndtkit/core/error.hpp"

namespace ndtkit::python {

Eigen::Matrix4d matrix_of(const Eigen::Isometry3d& T) { return T.matrix(); }

Eigen::Isometry3d isometry_of(const Eigen::Matrix4d& M, const std::string& what) {
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 0 ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    throw InvalidArgument(what + ": not a rigid transform (4x4, rotation and last row 0 0 0 1)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

}  // namespace ndtkit::python

PYBIND11_MODULE(_ndtkit, m) {
  namespace py = pybind11;
  using namespace ndtkit;
  m.doc() = "ndtkit: NDT and EA-NDT maps, D2D/P2D registration and HD-map positioning.";
  // Translators are tried newest first: the base class is registered before its kinds.
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<IoError> io_error(m, "IoError", PyExc_OSError);
  static py::exception<FormatError> format_error(m, "FormatError", PyExc_ValueError);
  static py::exception<ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  static py::exception<InvalidArgument> invalid(m, "InvalidArgument", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidArgument& e) {
      invalid(e.what());
    } catch (const ConfigError& e) {
      config_error(e.what());
    } catch (const FormatError& e) {
      format_error(e.what());
    } catch (const IoError& e) {
      io_error(e.what());
    } catch (const Error& e) {
      error(e.what());
    }
  });
  ndtkit::python::bind_cloud(m);
  ndtkit::python::bind_registration(m);  // Config first: the others take it as a default
  ndtkit::python::bind_map(m);
  ndtkit::python::bind_drive(m);
}
