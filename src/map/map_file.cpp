// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/map_file.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <functional>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::map {
namespace {

static_assert(std::endian::native == std::endian::little, "map files are little endian");
constexpr char kMagic[8] = {'N', 'D', 'T', 'K', 'I', 'T', 'M', 'P'};
constexpr std::uint32_t kMaxFrameLength = 256;

template <typename T>
void put(std::vector<std::uint8_t>& out, std::size_t at, T v) {
  std::memcpy(out.data() + at, &v, sizeof(T));
}
template <typename T>
T get(const std::vector<std::uint8_t>& in, std::size_t at) {
  T v;
  std::memcpy(&v, in.data() + at, sizeof(T));
  return v;
}

std::uint32_t crc(const std::uint8_t* data, std::size_t n) {
  uLong c = crc32(0L, Z_NULL, 0);
  // zlib's length argument is 32-bit: feed large payloads in chunks.
  while (n > 0) {
    const std::size_t chunk = std::min<std::size_t>(n, 1u << 30);
    c = crc32(c, data, static_cast<uInt>(chunk));
    data += chunk;
    n -= chunk;
  }
  return static_cast<std::uint32_t>(c);
}

}  // namespace

const char* to_string(MapType t) { return t == MapType::ndt ? "ndt" : "ea-ndt"; }

namespace {

/// CRC-32 of the header but its own checksum (bytes 0..75, then 80 to the header's end), then the
/// frame name. The cell checksum at 72 is covered: it is written first.
std::uint32_t header_crc(const std::uint8_t* file, std::size_t header_bytes,
                         std::size_t frame_len) {
  std::vector<std::uint8_t> head(file, file + 76);
  head.insert(head.end(), file + 80, file + header_bytes + frame_len);
  return crc(head.data(), head.size());
}

}  // namespace

namespace {

std::size_t header_bytes_of(std::uint32_t version) {
  return version == 1   ? kMapHeaderBytesV1
         : version == 2 ? kMapHeaderBytes
         : version == 3 ? kMapHeaderBytesV3
                        : kMapHeaderBytesV4;
}

/// The 44 / 48-byte records of ROADVIEW D5.7 Eq. 8 (version 2).
std::vector<std::uint8_t> raw_cells(const MapFileContent& content) {
  const std::uint32_t cb = cell_bytes(content.info.type);
  std::vector<std::uint8_t> out(content.cells.size() * cb);
  std::size_t at = 0;
  for (const StoredCell& c : content.cells) {
    const Eigen::Vector3f rel = (c.mean - content.info.origin).cast<float>();
    put(out, at, rel.x());
    put(out, at + 4, rel.y());
    put(out, at + 8, rel.z());
    put(out, at + 12, c.intensity);
    for (int k = 0; k < 6; ++k) put(out, at + 16 + 4 * k, c.cov[k]);
    put(out, at + 40, c.count);
    if (cb == 48) put(out, at + 44, c.label);
    at += cb;
  }
  return out;
}

std::vector<StoredCell> read_raw_cells(const std::vector<std::uint8_t>& in, std::size_t at,
                                       const MapFileInfo& info) {
  std::vector<StoredCell> cells(info.cells);
  for (StoredCell& c : cells) {
    c.mean = info.origin +
             Eigen::Vector3d(get<float>(in, at), get<float>(in, at + 4), get<float>(in, at + 8));
    c.intensity = get<float>(in, at + 12);
    for (int k = 0; k < 6; ++k) c.cov[k] = get<float>(in, at + 16 + 4 * k);
    c.count = get<std::uint32_t>(in, at + 40);
    if (info.cell_bytes == 48) c.label = get<std::uint32_t>(in, at + 44);
    at += info.cell_bytes;
  }
  return cells;
}

void put_header(std::vector<std::uint8_t>& out, const MapFileInfo& info, std::uint32_t version,
                std::uint64_t cells) {
  std::memcpy(out.data(), kMagic, 8);
  put(out, 8, version);
  put(out, 12, static_cast<std::uint32_t>(info.type));
  put(out, 16, cell_bytes(info.type));
  put(out, 20, static_cast<std::uint32_t>(info.frame.size()));
  put(out, 24, info.cell_size_m);
  for (int k = 0; k < 3; ++k) put(out, 32 + 8 * k, info.origin[k]);
  put(out, 56, cells);
  put(out, 64, info.min_points_per_cell);
  put(out, 68, info.min_eigen_ratio);
  put(out, 80, static_cast<std::uint32_t>(info.label_space));
  put(out, 84, std::uint32_t{0});
  if (version < 3) return;
  const MapEncoding& e = info.encoding;
  put(out, 88, static_cast<std::uint32_t>(e.kind));
  if (e.kind == MapEncodingKind::compact) {  // raw cells (version 4) leave 92..111 zero
    put(out, 92, e.mean_levels);
    put(out, 96, e.eigen_steps_per_octave);
    put(out, 100, e.rotation_levels);
    put(out, 104, e.cells_per_block);
    put(out, 108, static_cast<std::uint32_t>(e.zstd_level));
  }
  if (version < 4) return;
  put(out, 112, info.geodetic_origin->latitude_deg);
  put(out, 120, info.geodetic_origin->longitude_deg);
  put(out, 128, info.geodetic_origin->altitude_m);
}

}  // namespace

std::uint32_t write_map_file(const std::filesystem::path& path, const MapFileContent& content) {
  const MapFileInfo& info = content.info;
  if (info.frame.size() > kMaxFrameLength) {
    throw InvalidArgument(
        fmt::format("{}: frame name longer than {} bytes", path.string(), kMaxFrameLength));
  }
  if (info.geodetic_origin && !io::is_valid(*info.geodetic_origin)) {
    throw InvalidArgument(fmt::format("{}: geodetic origin {} is not a position on Earth",
                                      path.string(), io::to_string(*info.geodetic_origin)));
  }
  const bool compact = info.encoding.kind == MapEncodingKind::compact;
  const std::uint32_t version = info.geodetic_origin ? 4 : compact ? 3 : 2;
  std::vector<std::uint8_t> cells;
  try {
    cells = compact ? encode_cells(content.cells, info) : raw_cells(content);
  } catch (const Error& e) {
    throw InvalidArgument(fmt::format("{}: {}", path.string(), e.what()));
  }
  const std::size_t header_bytes = header_bytes_of(version), frame_len = info.frame.size();
  const std::size_t payload_at = header_bytes + frame_len;
  std::vector<std::uint8_t> out(payload_at);
  put_header(out, info, version, content.cells.size());
  put(out, 72, crc(cells.data(), cells.size()));
  std::memcpy(out.data() + header_bytes, info.frame.data(), frame_len);
  const std::uint32_t checksum = header_crc(out.data(), header_bytes, frame_len);
  put(out, 76, checksum);
  out.insert(out.end(), cells.begin(), cells.end());
  io::write_file_atomic(path, out);
  return checksum;
}

namespace {

/// The header's fields (the frame name too) after the magic and version were checked.
void read_header(const std::vector<std::uint8_t>& in, MapFileInfo& info,
                 const std::function<void(const std::string&)>& fail) {
  const std::size_t header_bytes = header_bytes_of(info.version);
  if (in.size() < header_bytes) fail(fmt::format("truncated header ({} bytes)", in.size()));
  const auto type = get<std::uint32_t>(in, 12);
  if (type != 1 && type != 2) fail(fmt::format("unknown map type {}", type));
  info.type = static_cast<MapType>(type);
  info.cell_bytes = get<std::uint32_t>(in, 16);
  if (info.cell_bytes != cell_bytes(info.type)) {
    fail(fmt::format("cell size {} B does not match map type {}", info.cell_bytes,
                     to_string(info.type)));
  }
  const auto frame_len = get<std::uint32_t>(in, 20);
  if (frame_len > kMaxFrameLength) fail(fmt::format("frame name length {} too long", frame_len));
  info.cell_size_m = get<double>(in, 24);
  for (int k = 0; k < 3; ++k) info.origin[k] = get<double>(in, 32 + 8 * k);
  info.cells = get<std::uint64_t>(in, 56);
  info.min_points_per_cell = get<std::uint32_t>(in, 64);
  info.min_eigen_ratio = get<float>(in, 68);
  if (in.size() < header_bytes + frame_len) fail("truncated header (frame name)");
  info.checksum = get<std::uint32_t>(in, 76);
  if (header_crc(in.data(), header_bytes, frame_len) != info.checksum) {
    fail("header checksum mismatch");
  }
  if (info.version >= 2) {
    const auto space = get<std::uint32_t>(in, 80);
    if (space > static_cast<std::uint32_t>(LabelSpace::geometric)) {
      fail(fmt::format("unknown label space {}", space));
    }
    info.label_space = static_cast<LabelSpace>(space);
    if (get<std::uint32_t>(in, 84) != 0) fail("reserved header bytes 84..87 are not zero");
  }
  if (info.version >= 4) {
    const io::Geodetic g{get<double>(in, 112), get<double>(in, 120), get<double>(in, 128)};
    if (!io::is_valid(g)) fail("geodetic origin " + io::to_string(g) + " is not on Earth");
    info.geodetic_origin = g;
  }
  info.frame.assign(reinterpret_cast<const char*>(in.data()) + header_bytes, frame_len);
  if (!(info.cell_size_m > 0.0) || !std::isfinite(info.cell_size_m)) fail("invalid cell size");
  // The checksums only say the bytes are the ones written: what they say is checked too.
  if (!info.origin.allFinite()) fail("non-finite origin");
  if (!(info.min_eigen_ratio >= 0.0f && info.min_eigen_ratio <= 1.0f)) {
    fail(fmt::format("min_eigen_ratio {} is not in [0, 1]", info.min_eigen_ratio));
  }
}

void read_encoding(const std::vector<std::uint8_t>& in, MapFileInfo& info,
                   const std::function<void(const std::string&)>& fail) {
  MapEncoding& e = info.encoding;
  if (info.version < 3) {
    e.kind = MapEncodingKind::raw;
    return;
  }
  const auto kind = get<std::uint32_t>(in, 88);
  const bool raw_allowed = info.version >= 4;  // version 3 is always compact
  if (kind != static_cast<std::uint32_t>(MapEncodingKind::compact) &&
      !(raw_allowed && kind == static_cast<std::uint32_t>(MapEncodingKind::raw))) {
    fail(fmt::format("unknown cell encoding {}", kind));
  }
  if (kind == static_cast<std::uint32_t>(MapEncodingKind::raw)) {
    for (std::size_t at = 92; at < 112; at += 4)
      if (get<std::uint32_t>(in, at) != 0) fail("raw cells with encoding parameters");
    e = MapEncoding{};
    e.kind = MapEncodingKind::raw;
    return;
  }
  e.kind = MapEncodingKind::compact;
  e.mean_levels = get<std::uint32_t>(in, 92);
  e.eigen_steps_per_octave = get<std::uint32_t>(in, 96);
  e.rotation_levels = get<std::uint32_t>(in, 100);
  e.cells_per_block = get<std::uint32_t>(in, 104);
  e.zstd_level = static_cast<int>(std::min<std::uint32_t>(get<std::uint32_t>(in, 108), 1000));
  try {
    e.validate();
  } catch (const ConfigError& err) {
    fail(std::string("bad encoding: ") + err.what());
  }
}

/// What every decoded cell must be, whatever the encoding: finite values and a covariance.
void check_cells(const std::vector<StoredCell>& cells,
                 const std::function<void(const std::string&)>& fail) {
  for (const StoredCell& c : cells) {
    // A covariance's diagonal holds variances (xx, yy, zz at 0, 3, 5 of the packed six).
    if (!c.mean.allFinite() || !std::isfinite(c.intensity) ||
        !std::all_of(c.cov.begin(), c.cov.end(), [](float v) { return std::isfinite(v); }) ||
        c.cov[0] < 0.0f || c.cov[3] < 0.0f || c.cov[5] < 0.0f) {
      fail(fmt::format("cell {}: non-finite mean or intensity, or not a covariance",
                       &c - cells.data()));
    }
  }
}

}  // namespace

MapFileContent read_map_file(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> in = io::read_file_bytes(path);
  const std::string name = path.string();
  const std::function<void(const std::string&)> fail = [&](const std::string& why) {
    throw FormatError(name + ": " + why);
  };
  if (in.size() < kMapHeaderBytesV1) fail(fmt::format("truncated header ({} bytes)", in.size()));
  if (std::memcmp(in.data(), kMagic, 8) != 0) fail("not an ndtkit map file (bad magic)");
  MapFileContent content;
  MapFileInfo& info = content.info;
  info.version = get<std::uint32_t>(in, 8);
  if (info.version < 1 || info.version > kMapFileVersion) {
    fail(fmt::format("unsupported version {} (this build reads 1 to {})", info.version,
                     kMapFileVersion));
  }
  read_header(in, info, fail);
  read_encoding(in, info, fail);
  const std::size_t payload_at = header_bytes_of(info.version) + info.frame.size();
  const bool raw = info.encoding.kind == MapEncodingKind::raw;
  if (raw) {
    const std::uint64_t expected = payload_at + info.cells * info.cell_bytes;
    if (info.cells > (in.size() / info.cell_bytes) || in.size() != expected) {
      fail(fmt::format(
          "size {} B does not match {} cells of {} B (expected {} B): truncated or trailing data",
          in.size(), info.cells, info.cell_bytes, expected));
    }
  }
  if (crc(in.data() + payload_at, in.size() - payload_at) != get<std::uint32_t>(in, 72)) {
    fail("cell data checksum mismatch (corrupted file)");
  }
  info.file_bytes = in.size();
  content.cells = raw ? read_raw_cells(in, payload_at, info)
                      : decode_cells(std::span(in).subspan(payload_at), info, name);
  check_cells(content.cells, fail);
  return content;
}

MapFileContent to_map_file_content(const NdtMap& map) {
  MapFileContent content;
  MapFileInfo& info = content.info;
  info.type = MapType::ndt;
  info.cell_size_m = map.cell_size();
  info.frame = map.frame();
  info.min_points_per_cell = map.config().min_points_per_cell;
  info.min_eigen_ratio = static_cast<float>(map.config().min_eigen_ratio);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const CellStats& c : map.cells()) sum += c.mean;
  if (!map.cells().empty()) {  // origin on the cell grid near the centroid keeps floats precise
    info.origin = (sum / map.cells().size() / map.cell_size()).array().floor() * map.cell_size();
  }
  for (const CellStats& c : map.cells()) {
    if (c.count < info.min_points_per_cell) continue;
    StoredCell s;
    s.mean = c.mean;
    s.intensity = static_cast<float>(c.intensity_mean);
    s.cov = pack_cov(c.covariance());
    s.count = c.count;
    content.cells.push_back(s);
  }
  info.cells = content.cells.size();
  info.cell_bytes = cell_bytes(info.type);
  return content;
}

NdtMap from_map_file_content(const MapFileContent& content) {
  NdtMapConfig cfg;
  cfg.cell_size_m = content.info.cell_size_m;
  cfg.min_points_per_cell = content.info.min_points_per_cell;
  cfg.min_eigen_ratio = content.info.min_eigen_ratio;
  NdtMap map(cfg, content.info.frame);
  for (const StoredCell& s : content.cells) {
    map.merge_cell(CellStats::from_moments(s.count, s.mean, unpack_cov(s.cov), s.intensity));
  }
  return map;
}

void save_ndt_map(const std::filesystem::path& path, const NdtMap& map, const MapEncoding& encoding,
                  const std::optional<io::Geodetic>& geodetic_origin) {
  MapFileContent content = to_map_file_content(map);
  content.info.encoding = encoding;
  content.info.geodetic_origin = geodetic_origin;
  write_map_file(path, content);
}

NdtMap load_ndt_map(const std::filesystem::path& path) {
  MapFileContent content = read_map_file(path);
  if (content.info.type != MapType::ndt) {
    throw FormatError(fmt::format("{}: map type is {}, expected ndt", path.string(),
                                  to_string(content.info.type)));
  }
  try {
    return from_map_file_content(content);
  } catch (const ConfigError& e) {
    throw FormatError(fmt::format("{}: invalid map parameters: {}", path.string(), e.what()));
  }
}

}  // namespace ndtkit::map
