// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/tiles.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <utility>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::map {
namespace fs = std::filesystem;
namespace {

constexpr const char* kIndex = "tiles.yaml";
constexpr const char* kFormat = "ndtkit-map-tiles";
constexpr int kVersion = 1;

MapType parse_type(const std::string& s, const fs::path& index) {
  if (s == "ndt") return MapType::ndt;
  if (s == "ea-ndt") return MapType::ea_ndt;
  throw FormatError(fmt::format("{}: unknown map type '{}'", index.string(), s));
}

}  // namespace

MapTilesInfo write_map_tiles(const fs::path& dir, const MapFileContent& map, double tile_size_m) {
  if (!(tile_size_m > 0.0)) throw InvalidArgument("map tiles: tile size must be > 0");
  std::map<std::pair<int, int>, MapFileContent> tiles;  // ordered: a stable index
  for (const StoredCell& c : map.cells) {
    const std::pair<int, int> key{static_cast<int>(std::floor(c.mean.x() / tile_size_m)),
                                  static_cast<int>(std::floor(c.mean.y() / tile_size_m))};
    auto [it, inserted] = tiles.try_emplace(key);
    if (inserted) it->second.info = map.info;
    it->second.cells.push_back(c);
  }
  fs::create_directories(dir);
  MapTilesInfo info;
  info.type = map.info.type;
  info.cell_size_m = map.info.cell_size_m;
  info.tile_size_m = tile_size_m;
  info.frame = map.info.frame;
  info.label_space = map.info.label_space;
  info.cells = map.cells.size();
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "format" << YAML::Value << kFormat << YAML::Key << "version"
      << YAML::Value << kVersion << YAML::Key << "type" << YAML::Value << to_string(info.type)
      << YAML::Key << "cell_size_m" << YAML::Value << info.cell_size_m << YAML::Key << "tile_size_m"
      << YAML::Value << tile_size_m << YAML::Key << "frame" << YAML::Value << info.frame
      << YAML::Key << "label_space" << YAML::Value << to_string(info.label_space) << YAML::Key
      << "cells" << YAML::Value << info.cells << YAML::Key << "tiles" << YAML::Value
      << YAML::BeginSeq;
  for (const auto& [key, content] : tiles) {
    MapTile t{key.first, key.second, content.cells.size(),
              fmt::format("tile_{}_{}.ndtmap", key.first, key.second)};
    write_map_file(dir / t.file, content);
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "x" << YAML::Value << t.x << YAML::Key
        << "y" << YAML::Value << t.y << YAML::Key << "cells" << YAML::Value << t.cells << YAML::Key
        << "file" << YAML::Value << t.file << YAML::EndMap;
    info.tiles.push_back(std::move(t));
  }
  out << YAML::EndSeq << YAML::EndMap;
  io::write_file_atomic(dir / kIndex, std::string(out.c_str()) + "\n");  // last: a complete set
  return info;
}

bool is_tile_directory(const fs::path& path) {
  return fs::is_directory(path) && fs::exists(path / kIndex);
}

MapTiles::MapTiles(fs::path dir) : dir_(std::move(dir)) {
  const fs::path index = dir_ / kIndex;
  if (!fs::exists(index)) throw IoError(fmt::format("{}: no tile index", index.string()));
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: {}", index.string(), why));
  };
  YAML::Node y;
  try {
    y = YAML::LoadFile(index.string());
    if (!y.IsMap() || !y["format"] || y["format"].as<std::string>() != kFormat)
      fail("not a map tile index");
    if (y["version"].as<int>() != kVersion)
      fail(fmt::format("unsupported version {}", y["version"].as<int>()));
    info_.type = parse_type(y["type"].as<std::string>(), index);
    info_.cell_size_m = y["cell_size_m"].as<double>();
    info_.tile_size_m = y["tile_size_m"].as<double>();
    info_.frame = y["frame"].as<std::string>();
    if (y["label_space"]) {  // older indexes have none
      try {
        info_.label_space = parse_label_space(y["label_space"].as<std::string>());
      } catch (const InvalidArgument& e) {
        fail(e.what());
      }
    }
    info_.cells = y["cells"].as<std::uint64_t>();
    if (!(info_.cell_size_m > 0.0) || !(info_.tile_size_m > 0.0))
      fail("cell and tile sizes must be > 0");
    if (!y["tiles"].IsSequence()) fail("'tiles' must be a list");
    std::uint64_t total = 0;
    for (const YAML::Node& t : y["tiles"]) {
      MapTile tile{t["x"].as<int>(), t["y"].as<int>(), t["cells"].as<std::uint64_t>(),
                   t["file"].as<std::string>()};
      if (tile.file.find('/') != std::string::npos)
        fail(fmt::format("tile file '{}' must be inside the directory", tile.file));
      if (!fs::exists(dir_ / tile.file)) {
        throw IoError(fmt::format("{}: tile file {} is missing", index.string(), tile.file));
      }
      total += tile.cells;
      info_.tiles.push_back(std::move(tile));
    }
    if (total != info_.cells)
      fail(fmt::format("the tiles hold {} cells, the index says {}", total, info_.cells));
  } catch (const YAML::Exception& e) {
    fail(std::string("malformed: ") + e.what());
  }
}

MapFileContent MapTiles::load_around(const Eigen::Vector2d& center, double radius_m) {
  MapFileContent out;
  bool first = true;
  const double s = info_.tile_size_m;
  std::map<std::size_t, MapFileContent> kept;  // this window's tiles, kept for the next one
  for (std::size_t i = 0; i < info_.tiles.size(); ++i) {
    const MapTile& t = info_.tiles[i];
    // Distance from the centre to the tile's square.
    const Eigen::Vector2d lo(t.x * s, t.y * s), hi = lo + Eigen::Vector2d::Constant(s);
    const Eigen::Vector2d nearest = center.cwiseMax(lo).cwiseMin(hi);
    if ((nearest - center).norm() > radius_m) continue;
    if (const auto it = cache_.find(i); it != cache_.end()) {
      kept.emplace(i, std::move(it->second));
    } else {
      kept.emplace(i, read_tile(t));
      ++tiles_read_;
    }
    const MapFileContent& part = kept.at(i);
    if (first) {
      out.info = part.info;
      first = false;
    }
    out.cells.insert(out.cells.end(), part.cells.begin(), part.cells.end());
  }
  cache_ = std::move(kept);
  if (first) {  // nothing around: an empty map of the index's kind
    out.info.type = info_.type;
    out.info.cell_size_m = info_.cell_size_m;
    out.info.frame = info_.frame;
    out.info.label_space = info_.label_space;
    out.info.cell_bytes = cell_bytes(info_.type);
  }
  out.info.cells = out.cells.size();
  return out;
}

MapFileContent MapTiles::read_tile(const MapTile& t) const {
  MapFileContent part = read_map_file(dir_ / t.file);
  if (part.info.type != info_.type || part.info.cell_size_m != info_.cell_size_m ||
      (info_.label_space != LabelSpace::unstated && part.info.label_space != info_.label_space)) {
    throw FormatError(fmt::format("{}: type, cell size or label space differs from the index",
                                  (dir_ / t.file).string()));
  }
  if (part.cells.size() != t.cells) {
    throw FormatError(fmt::format("{}: {} cells, the index says {}", (dir_ / t.file).string(),
                                  part.cells.size(), t.cells));
  }
  return part;
}

}  // namespace ndtkit::map
