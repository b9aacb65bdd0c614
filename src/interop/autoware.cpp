// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/interop/autoware.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"

namespace ndtkit::interop {
namespace fs = std::filesystem;

namespace {

std::pair<long, long> tile_of(const Vec3f& p, double size) {
  return {long(std::floor(p.x() / size)), long(std::floor(p.y() / size))};
}

}  // namespace

AutowareTiles write_autoware_tiles(const fs::path& dir, const PointCloud& cloud, double size) {
  if (!(size > 0.0) || !std::isfinite(size))
    throw InvalidArgument("autoware tiles: the tile size must be > 0");
  if (fs::exists(dir) && !is_autoware_tiles(dir) && !fs::is_empty(dir))
    throw IoError(fmt::format("{}: exists and is not an Autoware point-cloud map: not replacing it",
                              dir.string()));
  std::map<std::pair<long, long>, PointCloud> tiles;  // ordered: a stable metadata file
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    PointCloud& t = tiles[tile_of(cloud.xyz[i], size)];
    t.frame = cloud.frame;
    t.xyz.push_back(cloud.xyz[i]);
    t.intensity.push_back(cloud.intensity[i]);
  }
  YAML::Emitter meta;
  meta << YAML::BeginMap << YAML::Key << "x_resolution" << YAML::Value << size << YAML::Key
       << "y_resolution" << YAML::Value << size;
  io::replace_directory(dir, [&](const fs::path& staging) {
    for (const auto& [key, t] : tiles) {
      const std::string name = fmt::format("{}_{}.pcd", key.first, key.second);
      io::write_pcd(staging / name, t);
      meta << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginSeq
           << double(key.first) * size << double(key.second) * size << YAML::EndSeq;
    }
    meta << YAML::EndMap;
    io::write_file_atomic(staging / kAutowareMetadata, std::string(meta.c_str()) + "\n");
  });
  return {size, tiles.size(), cloud.size()};
}

bool is_autoware_tiles(const fs::path& dir) {
  return fs::is_directory(dir) && fs::exists(dir / kAutowareMetadata);
}

PointCloud read_autoware_tiles(const fs::path& dir) {
  const fs::path meta = dir / kAutowareMetadata;
  const auto fail = [&](const fs::path& file, const std::string& why) {
    throw FormatError(fmt::format("{}: {}", file.string(), why));
  };
  if (!fs::exists(meta)) throw IoError(fmt::format("{}: does not exist", meta.string()));
  PointCloud out;
  out.frame = "map";
  try {
    const YAML::Node y = YAML::LoadFile(meta.string());
    if (!y.IsMap() || !y["x_resolution"] || !y["y_resolution"])
      fail(meta, "no x_resolution, y_resolution");
    const double rx = y["x_resolution"].as<double>(), ry = y["y_resolution"].as<double>();
    if (!(rx > 0.0) || !(ry > 0.0) || !std::isfinite(rx) || !std::isfinite(ry))
      fail(meta, "resolutions must be finite and > 0");
    for (const auto& kv : y) {
      const std::string name = kv.first.as<std::string>();
      if (name == "x_resolution" || name == "y_resolution") continue;
      if (!kv.second.IsSequence() || kv.second.size() != 2)
        fail(meta, fmt::format("{}: expected [x_min, y_min]", name));
      if (name.find('/') != std::string::npos || name == "..")
        fail(meta, fmt::format("{}: a tile must be inside the folder", name));
      const double x0 = kv.second[0].as<double>(), y0 = kv.second[1].as<double>();
      if (!fs::exists(dir / name))
        throw IoError(fmt::format("{}: tile {} is missing", meta.string(), name));
      const PointCloud t = io::read_cloud(dir / name);
      for (std::size_t i = 0; i < t.size(); ++i) {
        const Vec3f& p = t.xyz[i];
        if (p.x() < x0 || p.x() > x0 + rx || p.y() < y0 || p.y() > y0 + ry)
          fail(dir / name, fmt::format("point {} ({:.2f}, {:.2f}) is outside its square [{}, {}] + "
                                       "[{}, {}]",
                                       i, p.x(), p.y(), x0, y0, rx, ry));
        out.xyz.push_back(p);
        out.intensity.push_back(t.intensity[i]);
      }
    }
  } catch (const YAML::Exception& e) {
    fail(meta, std::string("malformed: ") + e.what());
  }
  return out;
}

}  // namespace ndtkit::interop
