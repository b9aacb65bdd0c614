// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/tiles.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <zlib.h>

#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <string_view>
#include <utility>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::map {
namespace fs = std::filesystem;
namespace {

constexpr const char* kIndex = "tiles.yaml";
constexpr const char* kFormat = "ndtkit-map-tiles";
constexpr int kVersion = 2;  // 2 adds each tile's checksum and the index's own
constexpr std::string_view kChecksumLine = "# crc32: ";

MapType parse_type(const std::string& s, const fs::path& index) {
  if (s == "ndt") return MapType::ndt;
  if (s == "ea-ndt") return MapType::ea_ndt;
  throw FormatError(fmt::format("{}: unknown map type '{}'", index.string(), s));
}

std::pair<int, int> tile_of(const Eigen::Vector3d& mean, double tile_size_m) {
  return {static_cast<int>(std::floor(mean.x() / tile_size_m)),
          static_cast<int>(std::floor(mean.y() / tile_size_m))};
}

std::uint32_t text_crc(std::string_view text) {
  return static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(text.data()), static_cast<uInt>(text.size())));
}

std::string index_text(const MapTilesInfo& info) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "format" << YAML::Value << kFormat << YAML::Key << "version"
      << YAML::Value << kVersion << YAML::Key << "type" << YAML::Value << to_string(info.type)
      << YAML::Key << "cell_size_m" << YAML::Value << info.cell_size_m << YAML::Key << "tile_size_m"
      << YAML::Value << info.tile_size_m << YAML::Key << "frame" << YAML::Value << info.frame
      << YAML::Key << "label_space" << YAML::Value << to_string(info.label_space) << YAML::Key
      << "cells" << YAML::Value << info.cells;
  if (const auto& g = info.geodetic_origin) {
    out << YAML::Key << "geodetic_origin" << YAML::Value << YAML::Flow << YAML::BeginMap
        << YAML::Key << "latitude_deg" << YAML::Value << g->latitude_deg << YAML::Key
        << "longitude_deg" << YAML::Value << g->longitude_deg << YAML::Key << "altitude_m"
        << YAML::Value << g->altitude_m << YAML::EndMap;
  }
  out << YAML::Key << "tiles" << YAML::Value << YAML::BeginSeq;
  for (const MapTile& t : info.tiles) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "x" << YAML::Value << t.x << YAML::Key
        << "y" << YAML::Value << t.y << YAML::Key << "cells" << YAML::Value << t.cells << YAML::Key
        << "file" << YAML::Value << t.file << YAML::Key << "crc32" << YAML::Value << t.checksum
        << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  std::string text = std::string(out.c_str()) + "\n";
  return text + fmt::format("{}{:08x}\n", kChecksumLine, text_crc(text));
}

/// The index's text without its checksum line, checked against it; `checked` says whether it had
/// one (version 1 has none).
std::string checked_index_text(const fs::path& index, bool& checked) {
  const std::vector<std::uint8_t> bytes = io::read_file_bytes(index);
  std::string text(bytes.begin(), bytes.end());
  const std::size_t at = text.rfind(kChecksumLine);
  checked = at != std::string::npos && (at == 0 || text[at - 1] == '\n');
  if (!checked) return text;
  std::uint32_t stated = 0;
  const char* first = text.data() + at + kChecksumLine.size();
  const auto [end, ec] = std::from_chars(first, text.data() + text.size(), stated, 16);
  if (ec != std::errc() || std::string_view(end, text.data() + text.size()) != "\n" ||
      text_crc(std::string_view(text).substr(0, at)) != stated) {
    throw FormatError(fmt::format("{}: checksum mismatch (altered or cut index)", index.string()));
  }
  text.resize(at);
  return text;
}

}  // namespace

MapTilesInfo write_map_tiles(const fs::path& dir, const MapFileContent& map, double tile_size_m) {
  if (!(tile_size_m > 0.0)) throw InvalidArgument("map tiles: tile size must be > 0");
  if (fs::exists(dir) && !is_tile_directory(dir) && !fs::is_empty(dir)) {
    throw IoError(fmt::format("{}: exists and is not a tiled map: not replacing it", dir.string()));
  }
  std::map<std::pair<int, int>, MapFileContent> tiles;  // ordered: a stable index
  // Compact tiles: cells go to the tile of their quantised mean, the one a reader sees.
  const bool compact = map.info.encoding.kind == MapEncodingKind::compact;
  const std::vector<StoredCell> quantised =
      compact ? quantised_cells(map.cells, map.info) : std::vector<StoredCell>{};
  for (const StoredCell& c : compact ? quantised : map.cells) {
    auto [it, inserted] = tiles.try_emplace(tile_of(c.mean, tile_size_m));
    if (inserted) it->second.info = map.info;
    it->second.cells.push_back(c);
  }
  MapTilesInfo info;
  info.type = map.info.type;
  info.cell_size_m = map.info.cell_size_m;
  info.tile_size_m = tile_size_m;
  info.frame = map.info.frame;
  info.label_space = map.info.label_space;
  info.geodetic_origin = map.info.geodetic_origin;
  info.cells = map.cells.size();
  // Written beside `dir` and swapped in: an interrupted run leaves the old tiling whole.
  io::replace_directory(dir, [&](const fs::path& staging) {
    for (const auto& [key, content] : tiles) {
      MapTile t{key.first, key.second, content.cells.size(),
                fmt::format("tile_{}_{}.ndtmap", key.first, key.second)};
      t.checksum = write_map_file(staging / t.file, content);
      info.tiles.push_back(std::move(t));
    }
    io::write_file_atomic(staging / kIndex, index_text(info));
  });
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
  try {
    bool checked = false;
    const YAML::Node y = YAML::Load(checked_index_text(index, checked));
    if (!y.IsMap() || !y["format"] || y["format"].as<std::string>() != kFormat)
      fail("not a map tile index");
    version_ = y["version"].as<int>();
    if (version_ < 1 || version_ > kVersion) fail(fmt::format("unsupported version {}", version_));
    if (version_ >= 2 && !checked) fail("no checksum line (cut or altered index)");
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
    if (const YAML::Node g = y["geodetic_origin"]) {
      info_.geodetic_origin =
          io::Geodetic{g["latitude_deg"].as<double>(), g["longitude_deg"].as<double>(),
                       g["altitude_m"].as<double>()};
      if (!io::is_valid(*info_.geodetic_origin)) fail("geodetic origin is not on Earth");
    }
    if (!(info_.cell_size_m > 0.0) || !(info_.tile_size_m > 0.0) ||
        !std::isfinite(info_.tile_size_m))
      fail("cell and tile sizes must be finite and > 0");
    if (!y["tiles"].IsSequence()) fail("'tiles' must be a list");
    read_tile_list(y["tiles"], index);
  } catch (const YAML::Exception& e) {
    fail(std::string("malformed: ") + e.what());
  }
}

void MapTiles::read_tile_list(const YAML::Node& list, const fs::path& index) {
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: {}", index.string(), why));
  };
  std::set<std::pair<int, int>> seen;
  std::set<std::string> files;
  std::uint64_t total = 0;
  for (const YAML::Node& t : list) {
    MapTile tile{t["x"].as<int>(), t["y"].as<int>(), t["cells"].as<std::uint64_t>(),
                 t["file"].as<std::string>()};
    if (version_ >= 2) tile.checksum = t["crc32"].as<std::uint32_t>();
    if (tile.file.empty() || tile.file.find('/') != std::string::npos || tile.file == "." ||
        tile.file == "..")
      fail(fmt::format("tile file '{}' must be inside the directory", tile.file));
    if (!seen.insert({tile.x, tile.y}).second)
      fail(fmt::format("tile ({}, {}) is listed twice", tile.x, tile.y));
    if (!files.insert(tile.file).second)
      fail(fmt::format("tile file {} is listed twice", tile.file));
    if (!fs::exists(dir_ / tile.file)) {
      throw IoError(fmt::format("{}: tile file {} is missing", index.string(), tile.file));
    }
    total += tile.cells;
    info_.tiles.push_back(std::move(tile));
  }
  if (total != info_.cells)
    fail(fmt::format("the tiles hold {} cells, the index says {}", total, info_.cells));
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
    out.info.geodetic_origin = info_.geodetic_origin;
    out.info.cell_bytes = cell_bytes(info_.type);
  }
  out.info.cells = out.cells.size();
  return out;
}

MapFileContent MapTiles::read_tile(const MapTile& t) const {
  const fs::path file = dir_ / t.file;
  MapFileContent part = read_map_file(file);
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: {}", file.string(), why));
  };
  if (part.info.type != info_.type || part.info.cell_size_m != info_.cell_size_m ||
      (info_.label_space != LabelSpace::unstated && part.info.label_space != info_.label_space)) {
    fail("type, cell size or label space differs from the index");
  }
  if (part.info.geodetic_origin != info_.geodetic_origin)
    fail("its geodetic origin differs from the index's");
  if (version_ >= 2 && part.info.checksum != t.checksum) {
    fail(fmt::format("checksum {:08x}, the index says {:08x} (another tile's file?)",
                     part.info.checksum, t.checksum));
  }
  if (part.cells.size() != t.cells) {
    fail(fmt::format("{} cells, the index says {}", part.cells.size(), t.cells));
  }
  // Each cell where the index puts it: a tile file moved, or a tile size changed, is refused.
  for (const StoredCell& c : part.cells) {
    if (tile_of(c.mean, info_.tile_size_m) != std::pair{t.x, t.y}) {
      fail(fmt::format("a cell at ({:.2f}, {:.2f}) lies outside tile ({}, {}) of {} m", c.mean.x(),
                       c.mean.y(), t.x, t.y, info_.tile_size_m));
    }
  }
  return part;
}

}  // namespace ndtkit::map
