// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit view`: one self-contained HTML page of a map (ellipsoids), trajectories coloured by
// error, tiles, a map update's changes and a scan at its pose. The page inlines the viewer's
// script (three.js and viewer/src/main.js bundled by esbuild into viewer/dist/viewer.js), so it
// opens offline from a file.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fstream>
#include <iostream>
#include <set>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/tiles.hpp"

namespace ndtkit::app {
namespace {

namespace fs = std::filesystem;

struct ViewOptions {
  std::string map, output, color = "auto", trajectory, reference, scan, scan_pose, changes;
  std::size_t max_scan_points = 200000;
  bool json = false;
};

/// RFC 4648 base64 (a dozen lines: no Debian library is worth linking for it).
std::string base64(const void* data, std::size_t n) {
  static constexpr char k[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  for (std::size_t i = 0; i < n; i += 3) {
    const std::uint32_t v =
        (p[i] << 16) | (i + 1 < n ? p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
    out += k[(v >> 18) & 63], out += k[(v >> 12) & 63];
    out += i + 1 < n ? k[(v >> 6) & 63] : '=';
    out += i + 2 < n ? k[v & 63] : '=';
  }
  return out;
}

/// The map's cells (a map file, or every tile of a tile folder) and its tiles' squares.
map::MapFileContent load_map(const std::string& path, nlohmann::json& tiles) {
  if (!map::is_tile_directory(path)) return map::read_map_file(path);
  map::MapTiles t(path);
  for (const map::MapTile& tile : t.info().tiles)
    tiles.push_back({{"x0", tile.x * t.info().tile_size_m},
                     {"y0", tile.y * t.info().tile_size_m},
                     {"size", t.info().tile_size_m}});
  return t.load_around(Eigen::Vector2d::Zero(), 1e12);
}

/// Per cell x y z and the ellipsoid's axes (R diag(2 sigma), sigma floored at 2 cm), floats.
nlohmann::json cells_json(const map::MapFileContent& m) {
  std::vector<float> v;
  std::vector<std::uint8_t> classes;
  v.reserve(12 * m.cells.size());
  for (const map::StoredCell& c : m.cells) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(map::unpack_cov(c.cov));
    const Eigen::Vector3d s = (2.0 * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt()).cwiseMax(0.02);
    const Eigen::Matrix3d A = eig.eigenvectors() * s.asDiagonal();
    for (int k = 0; k < 3; ++k) v.push_back(float(c.mean[k]));
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) v.push_back(float(A(r, col)));
    classes.push_back(m.info.type == map::MapType::ea_ndt ? map::unpack_label_vector(c.label).top()
                                                          : 0);
  }
  return {{"count", m.cells.size()},
          {"data", base64(v.data(), v.size() * sizeof(float))},
          {"classes", base64(classes.data(), classes.size())}};
}

/// The estimate (coloured by its distance to the reference at the same stamp) and the reference.
nlohmann::json trajectories_json(const ViewOptions& o) {
  nlohmann::json out = nlohmann::json::array();
  const auto points = [](const io::Trajectory& t) {
    nlohmann::json p = nlohmann::json::array();
    for (const auto& T : t.poses) p.push_back(to_json(Eigen::Vector3d(T.translation())));
    return p;
  };
  std::optional<io::Trajectory> ref;
  if (!o.reference.empty()) {
    ref = io::read_tum(o.reference);
    out.push_back({{"name", "reference"}, {"points", points(*ref)}, {"color", "#ffffff"}});
  }
  if (o.trajectory.empty()) return out;
  const io::Trajectory est = io::read_tum(o.trajectory);
  nlohmann::json t{{"name", "estimate"}, {"points", points(est)}, {"color", "#ffd040"}};
  if (ref) {
    std::vector<double> err(est.size(), 0.0);
    for (const auto& [r, e] : eval::associate(*ref, est))
      err[e] = (ref->poses[r].translation() - est.poses[e].translation()).norm();
    t["error"] = err;
  }
  out.push_back(t);
  return out;
}

/// Cell means of `before` whose voxel `after` lost (removed) and of `after` it gained (added).
nlohmann::json changes_json(const map::MapFileContent& before, const map::MapFileContent& after) {
  const double s = after.info.cell_size_m;
  const auto key = [s](const Eigen::Vector3d& p) {
    return std::tuple(std::llround(std::floor(p.x() / s)), std::llround(std::floor(p.y() / s)),
                      std::llround(std::floor(p.z() / s)));
  };
  std::set<std::tuple<long long, long long, long long>> a, b;
  for (const auto& c : before.cells) a.insert(key(c.mean));
  for (const auto& c : after.cells) b.insert(key(c.mean));
  std::vector<float> removed, added;
  for (const auto& c : before.cells)
    if (!b.count(key(c.mean)))
      removed.insert(removed.end(), {float(c.mean.x()), float(c.mean.y()), float(c.mean.z())});
  for (const auto& c : after.cells)
    if (!a.count(key(c.mean)))
      added.insert(added.end(), {float(c.mean.x()), float(c.mean.y()), float(c.mean.z())});
  return {{"removed", base64(removed.data(), removed.size() * 4)},
          {"added", base64(added.data(), added.size() * 4)},
          {"removed_count", removed.size() / 3},
          {"added_count", added.size() / 3}};
}

/// The scan placed at --scan-pose (or the estimate's last pose), at most max_scan_points.
std::string scan_base64(const ViewOptions& o) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (!o.scan_pose.empty()) {
    T = parse_pose(o.scan_pose, "--scan-pose");
  } else if (!o.trajectory.empty()) {
    const io::Trajectory est = io::read_tum(o.trajectory);
    if (!est.poses.empty()) T = est.poses.back();
  }
  const PointCloud c = io::read_cloud(o.scan);
  const std::size_t step = std::max<std::size_t>(1, c.size() / o.max_scan_points + 1);
  std::vector<float> v;
  for (std::size_t i = 0; i < c.size(); i += step) {
    const Eigen::Vector3d p = T * c.xyz[i].cast<double>();
    v.insert(v.end(), {float(p.x()), float(p.y()), float(p.z())});
  }
  return base64(v.data(), v.size() * 4);
}

fs::path viewer_bundle() {
  for (const fs::path& p :
       {fs::path(NDTKIT_VIEWER_BUNDLE), fs::path(NDTKIT_INSTALLED_VIEWER_BUNDLE)})
    if (fs::exists(p)) return p;
  throw IoError(
      fmt::format("{}: the viewer's script is not built (scripts/install_deps.sh builds "
                  "it: npm ci and npm run build in viewer/)",
                  NDTKIT_VIEWER_BUNDLE));
}

void run_view(const ViewOptions& o) {
  nlohmann::json tiles = nlohmann::json::array();
  const map::MapFileContent m = load_map(o.map, tiles);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& c : m.cells) lo = lo.cwiseMin(c.mean), hi = hi.cwiseMax(c.mean);
  if (m.cells.empty()) lo = hi = Eigen::Vector3d::Zero();
  const std::string color =
      o.color != "auto" ? o.color : (m.info.type == map::MapType::ea_ndt ? "class" : "height");
  nlohmann::json d{{"name", fs::path(o.map).filename().string()},
                   {"frame", m.info.frame},
                   {"color_by", color},
                   {"centre", to_json(Eigen::Vector3d(0.5 * (lo + hi)))},
                   {"radius", std::max(20.0, 0.5 * (hi - lo).head<2>().norm())},
                   {"cells", cells_json(m)},
                   {"trajectories", trajectories_json(o)}};
  if (!tiles.empty()) d["tiles"] = tiles;
  if (!o.changes.empty()) d["changes"] = changes_json(map::read_map_file(o.changes), m);
  if (!o.scan.empty()) d["scan"] = scan_base64(o);
  std::string text = d.dump();
  for (std::size_t at = 0; (at = text.find("</", at)) != std::string::npos; at += 3)
    text.replace(at, 2, "<\\/");  // the data cannot end its <script> element
  const std::vector<std::uint8_t> bundle = io::read_file_bytes(viewer_bundle());
  const std::string page = fmt::format(
      "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>ndtkit view: {}</title>\n"
      "<style>html,body{{margin:0;height:100%;overflow:hidden;background:#15181d}}"
      "#info{{position:absolute;left:8px;top:6px;color:#cfd6e0;font:13px sans-serif}}"
      "</style></head>\n<body><canvas id=\"view\"></canvas><div id=\"info\"></div>\n"
      "<script id=\"ndtkit-data\" type=\"application/json\">{}</script>\n<script>{}</script>\n"
      "</body></html>\n",
      d["name"].get<std::string>(), text, std::string(bundle.begin(), bundle.end()));
  io::write_file_atomic(o.output, page);
  spdlog::info("{}: {} cells, {} trajectories -> {} ({:.1f} MB)", o.map, m.cells.size(),
               d["trajectories"].size(), o.output, page.size() / 1e6);
  if (o.json)
    std::cout << nlohmann::json{{"map", o.map},
                                {"output", o.output},
                                {"cells", m.cells.size()},
                                {"trajectories", d["trajectories"].size()},
                                {"tiles", tiles.size()},
                                {"color_by", color},
                                {"bytes", page.size()}}
                     .dump(2)
              << "\n";
}

}  // namespace

void register_view(CLI::App& app) {
  auto o = std::make_shared<ViewOptions>();
  auto* cmd = app.add_subcommand(
      "view", "write one self-contained HTML page showing a map in 3-D (opens offline)");
  cmd->add_option("--map", o->map, "map file or tile folder (NDT or EA-NDT)")->required();
  cmd->add_option("-o,--output", o->output, "the page (.html)")->required()->check(output_file());
  cmd->add_option("--color", o->color, "cells by class, height or auto (class for EA-NDT)")
      ->check(CLI::IsMember({"auto", "class", "height"}));
  cmd->add_option("--trajectory", o->trajectory, "estimated trajectory (TUM), coloured by error")
      ->check(CLI::ExistingFile);
  cmd->add_option("--reference", o->reference, "reference trajectory (TUM)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scan", o->scan, "a scan to place on the map (.pcd .ply .bin)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scan-pose", o->scan_pose,
                  "its pose \"x y z roll pitch yaw\" (m, deg; default: the trajectory's last)");
  cmd->add_option("--changes", o->changes,
                  "the map before `ndtkit map update`: its removed and added cells are shown")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] { run_view(*o); });
}

}  // namespace ndtkit::app
