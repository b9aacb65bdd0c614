// SPDX-License-Identifier: BSD-3-Clause
// ndtkit.MapFile (an NDT or EA-NDT map as its file holds it, cells as numpy arrays), map building
// from a cloud or a drive as `ndtkit map build` builds it.
#include <fmt/format.h>

#include <filesystem>

#include "app_common.hpp"
#include "common.hpp"
#include "ndtkit/config/config.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/map_scans.hpp"

namespace ndtkit::python {
namespace {

using map::MapFileContent;

template <typename T, typename F>
py::array_t<T> column(const MapFileContent& c, std::size_t cols, F&& get) {
  py::array_t<T> a(cols == 1
                       ? std::vector<py::ssize_t>{py::ssize_t(c.cells.size())}
                       : std::vector<py::ssize_t>{py::ssize_t(c.cells.size()), py::ssize_t(cols)});
  T* out = a.mutable_data();
  for (const map::StoredCell& s : c.cells) get(s, out), out += cols;
  return a;
}

std::vector<std::size_t> frames_of(const io::ScanSource& d, const std::string& frames) {
  return io::parse_frame_range(frames, d.size());
}

/// `ndtkit map build --sequence`'s map of `drive` (its reference poses) in the file's form.
MapFileContent build_map(const io::ScanSource& drive, const std::string& type,
                         const config::Config& cfg, const std::string& frames) {
  cfg.validate();
  if (!drive.has_poses()) throw InvalidArgument(drive.name() + ": map building needs poses");
  const auto f = frames_of(drive, frames);
  const map::ScanFilter filter = app::map_scan_filter(cfg, false);
  const int threads = cfg.registration.num_threads;
  MapFileContent out;
  py::gil_scoped_release free;
  if (type == "ea-ndt") {
    const eandt::SemanticVoxels v = eandt::aggregate_scans(
        drive, f, cfg.eandt, filter, app::map_labeller("auto", drive.has_labels()), threads);
    eandt::EaNdtMap m = eandt::build_ea_ndt(v, cfg.eandt, threads);
    m.frame = "lidar0";
    out = eandt::to_map_file_content(m);
  } else if (type == "ndt") {
    out = map::to_map_file_content(map::build_ndt_map(drive, f, cfg.map, filter, threads));
  } else {
    throw InvalidArgument("build_map: type is \"ndt\" or \"ea-ndt\", not \"" + type + "\"");
  }
  out.info.encoding = cfg.map_file;
  return out;
}

}  // namespace

void bind_map(py::module_& m) {
  py::class_<MapFileContent>(m, "MapFile",
                             "An NDT or EA-NDT map as a map file holds it. Cells as arrays: means "
                             "(N, 3) float64 in the map frame, covariances (N, 6) float32 (xx xy "
                             "xz yy yz zz), counts, intensities, labels (EA-NDT label vectors).")
      .def_static(
          "read", [](const std::string& path) { return map::read_map_file(path); }, py::arg("path"),
          "Reads and checks a map file (FormatError naming the problem).")
      .def(
          "write",
          [](MapFileContent& c, const std::string& path) {
            c.info.checksum = map::write_map_file(path, c);
            c.info.file_bytes = std::filesystem::file_size(path);
          },
          py::arg("path"), "Writes atomically in the map's encoding.")
      .def_property_readonly("type",
                             [](const MapFileContent& c) { return map::to_string(c.info.type); })
      .def_property_readonly("cell_size_m",
                             [](const MapFileContent& c) { return c.info.cell_size_m; })
      .def_property_readonly("frame", [](const MapFileContent& c) { return c.info.frame; })
      .def_property_readonly("version", [](const MapFileContent& c) { return c.info.version; })
      .def_property_readonly("file_bytes",
                             [](const MapFileContent& c) { return c.info.file_bytes; })
      .def_property_readonly(
          "label_space", [](const MapFileContent& c) { return map::to_string(c.info.label_space); })
      .def_property(
          "encoding", [](const MapFileContent& c) { return map::to_string(c.info.encoding.kind); },
          [](MapFileContent& c, const std::string& kind) {
            c.info.encoding.kind = map::map_encoding_kind_from_string(kind);
          },
          "\"compact\" or \"raw\"")
      .def_property(
          "geodetic_origin",
          [](const MapFileContent& c) -> py::object {
            if (!c.info.geodetic_origin) return py::none();
            const io::Geodetic& g = *c.info.geodetic_origin;
            return py::make_tuple(g.latitude_deg, g.longitude_deg, g.altitude_m);
          },
          [](MapFileContent& c, const py::object& g) {
            if (g.is_none()) return c.info.geodetic_origin.reset();
            const auto t = g.cast<std::tuple<double, double, double>>();
            c.info.geodetic_origin = io::Geodetic{std::get<0>(t), std::get<1>(t), std::get<2>(t)};
          },
          "(latitude_deg, longitude_deg, altitude_m) of the map frame's origin, or None")
      .def("__len__", [](const MapFileContent& c) { return c.cells.size(); })
      .def_property_readonly("means",
                             [](const MapFileContent& c) {
                               return column<double>(c, 3, [](const auto& s, double* o) {
                                 for (int k = 0; k < 3; ++k) o[k] = s.mean[k];
                               });
                             })
      .def_property_readonly("covariances",
                             [](const MapFileContent& c) {
                               return column<float>(c, 6, [](const auto& s, float* o) {
                                 for (int k = 0; k < 6; ++k) o[k] = s.cov[k];
                               });
                             })
      .def_property_readonly("counts",
                             [](const MapFileContent& c) {
                               return column<std::uint32_t>(
                                   c, 1, [](const auto& s, std::uint32_t* o) { *o = s.count; });
                             })
      .def_property_readonly("intensities",
                             [](const MapFileContent& c) {
                               return column<float>(
                                   c, 1, [](const auto& s, float* o) { *o = s.intensity; });
                             })
      .def_property_readonly("labels",
                             [](const MapFileContent& c) {
                               return column<std::uint32_t>(
                                   c, 1, [](const auto& s, std::uint32_t* o) { *o = s.label; });
                             })
      .def("__repr__", [](const MapFileContent& c) {
        return fmt::format("<ndtkit.MapFile {} {} cells of {} m in {}>",
                           map::to_string(c.info.type), c.cells.size(), c.info.cell_size_m,
                           c.info.frame);
      });
  m.def(
      "build_cloud_map",
      [](const PointCloud& cloud, const std::string& type, const config::Config& cfg) {
        cfg.validate();
        if (cloud.empty()) throw InvalidArgument("build_cloud_map: the cloud is empty");
        MapFileContent c;
        if (type == "ea-ndt") {
          eandt::SemanticVoxels v = eandt::aggregate_cloud(
              cloud, cfg.eandt, app::map_labeller("auto", cloud.has_labels()));
          eandt::EaNdtMap m = eandt::build_ea_ndt(v, cfg.eandt, cfg.registration.num_threads);
          m.frame = cloud.frame;
          c = eandt::to_map_file_content(m);
        } else if (type == "ndt") {
          PointCloud kept = cloud.has_labels() ? map::without_transient(cloud) : cloud;
          c = map::to_map_file_content(map::build_ndt_map(kept, cfg.map));
        } else {
          throw InvalidArgument("build_cloud_map: type is \"ndt\" or \"ea-ndt\"");
        }
        c.info.encoding = cfg.map_file;
        return c;
      },
      py::arg("cloud"), py::arg("type") = "ndt", py::arg("config") = config::Config(),
      "The NDT or EA-NDT map of a cloud in its frame, as `map build --cloud` builds it (EA-NDT: "
      "the cloud's labels when it has them, else the geometric labeller's).");
  m.def("build_map", &build_map, py::arg("drive"), py::arg("type") = "ndt",
        py::arg("config") = config::Config(), py::arg("frames") = "0:",
        "The NDT or EA-NDT (\"ea-ndt\") map of a drive on its reference poses, as `ndtkit map "
        "build --sequence` builds it (its own labels when it has them, else the geometric "
        "labeller's); frames \"A:B[:STEP]\".");
}

}  // namespace ndtkit::python
