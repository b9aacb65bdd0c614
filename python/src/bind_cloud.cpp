// SPDX-License-Identifier: BSD-3-Clause
// ndtkit.PointCloud: a cloud that Python sees as numpy arrays. The arrays are read-only views of
// the cloud's own memory (no copy; they keep the cloud alive), and a cloud never changes once
// made, so a view stays valid. Made from arrays, a cloud copies them once into its own storage.
#include <fmt/format.h>

#include <cmath>
#include <cstring>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/cloud_file.hpp"

namespace ndtkit::python {
namespace {

/// A read-only numpy view of `n` rows of `cols` values of T at `data`, owned by `owner`.
template <typename T>
py::array view(const T* data, std::size_t n, std::size_t cols, py::handle owner) {
  std::vector<py::ssize_t> shape{py::ssize_t(n)}, strides{py::ssize_t(cols * sizeof(T))};
  if (cols > 1) shape.push_back(py::ssize_t(cols)), strides.push_back(sizeof(T));
  py::array a(py::dtype::of<T>(), shape, strides, data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

/// `a` as a C-contiguous array of T with `cols` columns (1: a vector), values of its kind only:
/// TypeError for another kind (floats for float channels, integers for integer ones), ValueError
/// for another shape or (floats) a non-finite value.
template <typename T>
py::array_t<T, py::array::c_style> checked(const py::array& a, std::size_t n_expected,
                                           std::size_t cols, const char* name) {
  const char kind = a.dtype().kind();
  const bool want_float = std::is_floating_point_v<T>;
  if (want_float ? kind != 'f' : (kind != 'i' && kind != 'u'))
    throw py::type_error(fmt::format("{}: expected {} values, got dtype {}", name,
                                     want_float ? "floating-point" : "integer",
                                     std::string(py::str(a.dtype()))));
  const bool shape_ok =
      cols == 1 ? a.ndim() == 1 : (a.ndim() == 2 && std::size_t(a.shape(1)) == cols);
  if (!shape_ok || (n_expected != std::size_t(-1) && std::size_t(a.shape(0)) != n_expected))
    throw InvalidArgument(fmt::format(
        "{}: expected shape ({}{}), got {}", name,
        n_expected == std::size_t(-1) ? "N" : std::to_string(n_expected),
        cols == 1 ? "," : ", " + std::to_string(cols), std::string(py::str(a.attr("shape")))));
  auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  if constexpr (std::is_floating_point_v<T>) {
    for (py::ssize_t i = 0; i < c.size(); ++i)
      if (!std::isfinite(c.data()[i]))
        throw InvalidArgument(fmt::format("{}: value {} is not finite", name, i));
  }
  return c;
}

template <typename T>
void copy_into(std::vector<T>& out, const py::object& a, std::size_t n, const char* name) {
  if (a.is_none()) return;
  const auto c = checked<T>(a.cast<py::array>(), n, 1, name);
  out.assign(c.data(), c.data() + n);
}

PointCloud make_cloud(const py::array& xyz, const py::object& intensity, const py::object& labels,
                      const py::object& times, const py::object& rings, const std::string& frame) {
  const auto p = checked<float>(xyz, std::size_t(-1), 3, "xyz");
  PointCloud c;
  c.frame = frame;
  const std::size_t n = std::size_t(p.shape(0));
  c.xyz.resize(n);
  std::memcpy(static_cast<void*>(c.xyz.data()), p.data(), n * sizeof(Vec3f));
  if (intensity.is_none())
    c.intensity.assign(n, 0.0f);
  else
    copy_into(c.intensity, intensity, n, "intensity");
  copy_into(c.label, labels, n, "labels");
  copy_into(c.time, times, n, "times");
  copy_into(c.ring, rings, n, "rings");
  return c;
}

}  // namespace

void bind_cloud(py::module_& m) {
  static_assert(sizeof(Vec3f) == 3 * sizeof(float), "xyz rows are packed floats");
  py::class_<PointCloud>(m, "PointCloud",
                         "A lidar scan or cloud: xyz (N, 3) float32 in metres, intensity (N,), and "
                         "optional labels (SemanticKITTI, uint32), times (s after the sweep "
                         "start, float32) and rings (uint16). Immutable; the arrays are "
                         "read-only views of its memory.")
      .def(py::init(&make_cloud), py::arg("xyz"), py::arg("intensity") = py::none(),
           py::arg("labels") = py::none(), py::arg("times") = py::none(),
           py::arg("rings") = py::none(), py::arg("frame") = "lidar",
           "From arrays (copied once): xyz float32 or float64 (N, 3), finite. TypeError for "
           "another dtype, ValueError for another shape or a non-finite value.")
      .def_property_readonly(
          "xyz",
          [](py::object self) {
            const auto& c = self.cast<const PointCloud&>();
            return view(c.xyz.empty() ? nullptr : c.xyz[0].data(), c.size(), 3, self);
          },
          "(N, 3) float32 view, metres")
      .def_property_readonly("intensity",
                             [](py::object self) {
                               const auto& c = self.cast<const PointCloud&>();
                               return view(c.intensity.data(), c.intensity.size(), 1, self);
                             })
      .def_property_readonly("labels",
                             [](py::object self) -> py::object {
                               const auto& c = self.cast<const PointCloud&>();
                               if (!c.has_labels()) return py::none();
                               return view(c.label.data(), c.size(), 1, self);
                             })
      .def_property_readonly("times",
                             [](py::object self) -> py::object {
                               const auto& c = self.cast<const PointCloud&>();
                               if (!c.has_time()) return py::none();
                               return view(c.time.data(), c.size(), 1, self);
                             })
      .def_property_readonly("rings",
                             [](py::object self) -> py::object {
                               const auto& c = self.cast<const PointCloud&>();
                               if (!c.has_ring()) return py::none();
                               return view(c.ring.data(), c.size(), 1, self);
                             })
      .def_readonly("frame", &PointCloud::frame)
      .def("__len__", &PointCloud::size)
      .def(
          "transformed",
          [](const PointCloud& c, const Eigen::Matrix4d& T, const std::string& frame) {
            return transformed(c, isometry_of(T, "transformed"), frame);
          },
          py::arg("T_out_in"), py::arg("frame"), "The cloud mapped by a 4x4 rigid transform.")
      .def(
          "deskewed",
          [](const PointCloud& c, const Eigen::Matrix4d& T, double period_s) {
            return deskewed(c, isometry_of(T, "deskewed"), period_s);
          },
          py::arg("T_start_end"), py::arg("period_s"),
          "Motion-compensated: every point moved into the sweep-start frame, the sensor moving "
          "by T_start_end over the sweep at constant velocity (by the points' times).")
      .def("voxel_downsample", &voxel_downsample, py::arg("voxel_m"),
           "One point per occupied voxel (mean position and intensity).")
      .def("__repr__", [](const PointCloud& c) {
        return fmt::format("<ndtkit.PointCloud {} points in {}{}{}>", c.size(), c.frame,
                           c.has_labels() ? ", labelled" : "", c.has_time() ? ", timed" : "");
      });
  m.def(
      "read_cloud", [](const std::string& path) { return io::read_cloud(path); }, py::arg("path"),
      "A cloud from .pcd, .ply, .bin (KITTI), .xyz or .csv.");
  m.def(
      "write_cloud",
      [](const std::string& path, const PointCloud& c) {
        if (path.ends_with(".ply"))
          io::write_ply(path, c);
        else if (path.ends_with(".pcd"))
          io::write_pcd(path, c);
        else
          throw InvalidArgument(path + ": write_cloud writes .pcd or .ply");
      },
      py::arg("path"), py::arg("cloud"), "Writes .pcd (binary) or .ply, atomically.");
}

}  // namespace ndtkit::python
