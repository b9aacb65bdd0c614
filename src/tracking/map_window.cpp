// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/tracking/map_window.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "ndtkit/core/error.hpp"

namespace ndtkit::tracking {
namespace {

constexpr double kSwapAt = 1.5;  // x reload_m: where the next window is taken

}  // namespace

MapWindow::MapWindow(const std::filesystem::path& path, MapWindowConfig config) : config_(config) {
  if (map::is_tile_directory(path)) {
    if (!(config_.reload_m < config_.radius_m)) {
      throw InvalidArgument(fmt::format(
          "tile reload distance ({} m) must be below the tile radius ({} m): the vehicle would "
          "leave its window first",
          config_.reload_m, config_.radius_m));
    }
    tiles_.emplace(path);
    type_ = tiles_->info().type;
    frame_ = tiles_->info().frame;
    label_space_ = tiles_->info().label_space;
    geodetic_origin_ = tiles_->info().geodetic_origin;
    return;
  }
  if (std::filesystem::is_directory(path)) {
    throw IoError(fmt::format(
        "{}: a directory without tiles.yaml: neither a map file nor a tiled map (ndtkit map tile)",
        path.string()));
  }
  const map::MapFileContent m = map::read_map_file(path);  // NDT or EA-NDT
  type_ = m.info.type;
  frame_ = m.info.frame;
  label_space_ = m.info.label_space;
  geodetic_origin_ = m.info.geodetic_origin;
  current_ = std::make_shared<const registration::NdtTarget>(registration::make_target(m));
  current_->neighbours(config_.warm);
}

MapWindow::~MapWindow() {
  if (pending_.valid()) pending_.wait();  // the worker reads tiles_ and max_cells_
}

std::shared_ptr<const registration::NdtTarget> MapWindow::initial(const Eigen::Vector3d& p) {
  if (tiles_) {
    current_ = load(p.head<2>());
    center_ = p.head<2>();
  }
  return current_;
}

std::shared_ptr<const registration::NdtTarget> MapWindow::poll(const Eigen::Vector3d& p) {
  if (!tiles_) return nullptr;
  const double d = (p.head<2>() - center_).norm();
  if (!pending_.valid() && d > config_.reload_m) {
    pending_center_ = p.head<2>();
    pending_ = std::async(std::launch::async, [this, c = pending_center_] { return load(c); });
  }
  // The window is swapped at a distance, not when the worker happens to finish: the same drive
  // is positioned on the same windows, to the bit, on every run and machine.
  if (!pending_.valid() || d <= kSwapAt * config_.reload_m) return nullptr;
  if (pending_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) ++stalls_;
  current_ = pending_.get();  // waits only on a stall
  center_ = pending_center_;
  ++reloads_;
  return current_;
}

MapWindowStats MapWindow::stats() {
  if (!tiles_) return {};
  if (pending_.valid()) pending_.wait();
  MapWindowStats s;
  s.tiles = tiles_->info().tiles.size();
  s.reloads = reloads_;
  s.stalls = stalls_;
  s.max_window_cells = max_cells_.load();
  s.tile_reads = tiles_->tiles_read();
  s.map_cells = tiles_->info().cells;
  return s;
}

std::shared_ptr<const registration::NdtTarget> MapWindow::load(const Eigen::Vector2d& c) {
  const map::MapFileContent m = tiles_->load_around(c, config_.radius_m);
  max_cells_ = std::max<std::size_t>(max_cells_.load(), m.cells.size());
  auto target = std::make_shared<const registration::NdtTarget>(registration::make_target(m));
  target->neighbours(config_.warm);
  return target;
}

}  // namespace ndtkit::tracking
