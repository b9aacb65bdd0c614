// SPDX-License-Identifier: BSD-3-Clause
// What the binding files share: numpy conversions of poses and matrices, and the checks of
// arrays coming in from Python.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Geometry>
#include <string>

namespace ndtkit::python {

namespace py = pybind11;

/// A 4x4 pose as a float64 numpy array (a copy).
Eigen::Matrix4d matrix_of(const Eigen::Isometry3d& T);
/// A 4x4 array as a rigid transform: ValueError unless its last row is 0 0 0 1 and its rotation
/// is orthonormal to 1e-6.
Eigen::Isometry3d isometry_of(const Eigen::Matrix4d& M, const std::string& what);

void bind_cloud(py::module_& m);
void bind_map(py::module_& m);
void bind_registration(py::module_& m);
void bind_drive(py::module_& m);

}  // namespace ndtkit::python
