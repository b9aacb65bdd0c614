// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/ouster.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::io {

namespace {

using nlohmann::json;

/// `key` at the top (the flat layout) or in one of `sections` (the nested one); nullptr if none.
const json* find_key(const json& j, const char* key, std::initializer_list<const char*> sections) {
  if (j.contains(key)) return &j[key];
  for (const char* s : sections)
    if (j.contains(s) && j[s].is_object() && j[s].contains(key)) return &j[s][key];
  return nullptr;
}

template <typename T>
T need(const json& j, const char* key, std::initializer_list<const char*> sections,
       const std::string& name) {
  const json* v = find_key(j, key, sections);
  if (!v) throw FormatError(fmt::format("{}: Ouster metadata without {}", name, key));
  try {
    return v->get<T>();
  } catch (const json::exception& e) {
    throw FormatError(fmt::format("{}: Ouster metadata key {}: {}", name, key, e.what()));
  }
}

Eigen::Matrix4d matrix(const std::vector<double>& v, const char* key, const std::string& name) {
  if (v.size() != 16)
    throw FormatError(fmt::format("{}: {} has {} values, not 16", name, key, v.size()));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  if (!m.allFinite()) throw FormatError(fmt::format("{}: {} is not finite", name, key));
  return m;
}

OusterProfile parse_profile(const std::string& s, const std::string& name) {
  if (s == "LEGACY") return OusterProfile::legacy;
  if (s == "RNG19_RFL8_SIG16_NIR16_DUAL") return OusterProfile::rng19_rfl8_sig16_nir16_dual;
  if (s == "RNG19_RFL8_SIG16_NIR16") return OusterProfile::rng19_rfl8_sig16_nir16;
  if (s == "RNG15_RFL8_NIR8") return OusterProfile::rng15_rfl8_nir8;
  throw FormatError(fmt::format(
      "{}: Ouster lidar profile {} is not decoded (LEGACY, RNG19_RFL8_SIG16_NIR16_DUAL, "
      "RNG19_RFL8_SIG16_NIR16, RNG15_RFL8_NIR8)",
      name, s));
}

/// Sizes of a profile's parts, bytes.
struct Layout {
  std::size_t packet_header, column_header, pixel, column_footer, packet_footer;
};

Layout layout(OusterProfile p) {
  switch (p) {
    case OusterProfile::legacy:
      return {0, 16, 12, 4, 0};
    case OusterProfile::rng19_rfl8_sig16_nir16_dual:
      return {32, 12, 16, 0, 32};
    case OusterProfile::rng19_rfl8_sig16_nir16:
      return {32, 12, 12, 0, 32};
    case OusterProfile::rng15_rfl8_nir8:
      return {32, 12, 4, 0, 32};
  }
  return {};
}

std::size_t column_bytes(const OusterMetadata& m) {
  const Layout l = layout(m.profile);
  return l.column_header + l.pixel * static_cast<std::size_t>(m.pixels_per_column) +
         l.column_footer;
}

template <typename T>
T get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // the packets are little endian, as the hosts ndtkit runs on
  return v;
}

void check_metadata(const OusterMetadata& m, const std::string& name) {
  const auto h = static_cast<std::size_t>(m.pixels_per_column);
  if (m.pixels_per_column <= 0 || m.pixels_per_column > 256 || m.columns_per_frame <= 0 ||
      m.columns_per_frame > 4096 || m.columns_per_packet <= 0 || m.columns_per_packet > 64)
    throw FormatError(fmt::format("{}: Ouster data format {} x {} ({} columns a packet)", name,
                                  m.columns_per_frame, m.pixels_per_column, m.columns_per_packet));
  if (m.beam_altitude_deg.size() != h || m.beam_azimuth_deg.size() != h)
    throw FormatError(fmt::format("{}: {} beam altitudes and {} azimuths for {} pixels a column",
                                  name, m.beam_altitude_deg.size(), m.beam_azimuth_deg.size(), h));
  for (std::size_t u = 0; u < h; ++u)
    if (!std::isfinite(m.beam_altitude_deg[u]) || !std::isfinite(m.beam_azimuth_deg[u]))
      throw FormatError(fmt::format("{}: beam {}'s angles are not finite", name, u));
  if (m.column_first < 0 || m.column_last < m.column_first || m.column_last >= m.columns_per_frame)
    throw FormatError(fmt::format("{}: column window [{}, {}] outside the frame's {} columns", name,
                                  m.column_first, m.column_last, m.columns_per_frame));
}

}  // namespace

const char* to_string(OusterProfile profile) {
  switch (profile) {
    case OusterProfile::legacy:
      return "LEGACY";
    case OusterProfile::rng19_rfl8_sig16_nir16_dual:
      return "RNG19_RFL8_SIG16_NIR16_DUAL";
    case OusterProfile::rng19_rfl8_sig16_nir16:
      return "RNG19_RFL8_SIG16_NIR16";
    case OusterProfile::rng15_rfl8_nir8:
      return "RNG15_RFL8_NIR8";
  }
  return "?";
}

std::size_t OusterMetadata::packet_bytes() const {
  const Layout l = layout(profile);
  return l.packet_header + static_cast<std::size_t>(columns_per_packet) * column_bytes(*this) +
         l.packet_footer;
}

OusterMetadata parse_ouster_metadata(std::string_view text, const std::string& name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw FormatError(fmt::format("{}: not JSON: {}", name, e.what()));
  }
  if (!j.is_object()) throw FormatError(fmt::format("{}: not an Ouster metadata object", name));
  const std::initializer_list<const char*> beams{"beam_intrinsics"},
      format{"data_format", "lidar_data_format"}, info{"sensor_info"}, config{"config_params"},
      lidar{"lidar_intrinsics"};
  OusterMetadata m;
  m.product_line = find_key(j, "prod_line", info) ? need<std::string>(j, "prod_line", info, name)
                                                  : std::string("Ouster");
  if (find_key(j, "build_rev", info)) m.firmware = need<std::string>(j, "build_rev", info, name);
  const std::initializer_list<const char*> profile{"data_format", "lidar_data_format",
                                                   "config_params"};
  if (find_key(j, "udp_profile_lidar", profile))
    m.profile = parse_profile(need<std::string>(j, "udp_profile_lidar", profile, name), name);
  m.columns_per_frame = need<int>(j, "columns_per_frame", format, name);
  m.columns_per_packet = need<int>(j, "columns_per_packet", format, name);
  m.pixels_per_column = need<int>(j, "pixels_per_column", format, name);
  m.column_last = m.columns_per_frame - 1;
  if (find_key(j, "column_window", format)) {
    const auto w = need<std::vector<int>>(j, "column_window", format, name);
    if (w.size() != 2) throw FormatError(fmt::format("{}: column_window is not a pair", name));
    m.column_first = w[0], m.column_last = w[1];
  }
  m.beam_altitude_deg = need<std::vector<double>>(j, "beam_altitude_angles", beams, name);
  m.beam_azimuth_deg = need<std::vector<double>>(j, "beam_azimuth_angles", beams, name);
  if (find_key(j, "pixel_shift_by_row", format))
    m.pixel_shift_by_row = need<std::vector<int>>(j, "pixel_shift_by_row", format, name);
  if (find_key(j, "beam_to_lidar_transform", beams)) {
    m.beam_to_lidar_mm =
        matrix(need<std::vector<double>>(j, "beam_to_lidar_transform", beams, name),
               "beam_to_lidar_transform", name);
  } else {
    m.beam_to_lidar_mm(0, 3) = need<double>(j, "lidar_origin_to_beam_origin_mm", beams, name);
  }
  m.lidar_to_sensor_mm =
      matrix(need<std::vector<double>>(j, "lidar_to_sensor_transform", lidar, name),
             "lidar_to_sensor_transform", name);
  if (find_key(j, "udp_port_lidar", config))
    m.lidar_port = need<std::uint16_t>(j, "udp_port_lidar", config, name);
  if (find_key(j, "udp_port_imu", config))
    m.imu_port = need<std::uint16_t>(j, "udp_port_imu", config, name);
  check_metadata(m, name);
  return m;
}

OusterMetadata read_ouster_metadata(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path);
  return parse_ouster_metadata(
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path.string());
}

OusterFrame::OusterFrame(const OusterMetadata& m)
    : width(m.columns_per_frame), height(m.pixels_per_column) {
  const auto w = static_cast<std::size_t>(width), n = w * static_cast<std::size_t>(height);
  timestamp_ns.assign(w, 0), measurement_id.assign(w, 0), status.assign(w, 0);
  range.assign(n, 0), signal.assign(n, 0), near_ir.assign(n, 0), reflectivity.assign(n, 0);
  if (m.profile == OusterProfile::rng19_rfl8_sig16_nir16_dual)
    range2.assign(n, 0), signal2.assign(n, 0), reflectivity2.assign(n, 0);
}

std::optional<int> ouster_packet_frame_id(std::span<const std::uint8_t> packet,
                                          const OusterMetadata& m) {
  if (packet.size() != m.packet_bytes()) return std::nullopt;
  // Legacy packets say it in every column, the others in the packet header.
  return get<std::uint16_t>(packet.data() + (m.profile == OusterProfile::legacy ? 10 : 2));
}

namespace {

/// One pixel's fields into image index i.
void decode_pixel(const std::uint8_t* p, OusterProfile profile, std::size_t i, OusterFrame& f) {
  const std::uint32_t w0 = get<std::uint32_t>(p);
  switch (profile) {
    case OusterProfile::legacy:
      f.range[i] = w0 & 0xfffffu;
      f.reflectivity[i] = p[4];
      f.signal[i] = get<std::uint16_t>(p + 6);
      f.near_ir[i] = get<std::uint16_t>(p + 8);
      break;
    case OusterProfile::rng19_rfl8_sig16_nir16_dual: {
      const std::uint32_t w1 = get<std::uint32_t>(p + 4);
      f.range[i] = w0 & 0x7ffffu, f.reflectivity[i] = static_cast<std::uint8_t>(w0 >> 24);
      f.range2[i] = w1 & 0x7ffffu, f.reflectivity2[i] = static_cast<std::uint8_t>(w1 >> 24);
      f.signal[i] = get<std::uint16_t>(p + 8), f.signal2[i] = get<std::uint16_t>(p + 10);
      f.near_ir[i] = get<std::uint16_t>(p + 12);
      break;
    }
    case OusterProfile::rng19_rfl8_sig16_nir16:
      f.range[i] = w0 & 0x7ffffu, f.reflectivity[i] = static_cast<std::uint8_t>(w0 >> 24);
      f.signal[i] = get<std::uint16_t>(p + 4), f.near_ir[i] = get<std::uint16_t>(p + 6);
      break;
    case OusterProfile::rng15_rfl8_nir8:
      f.range[i] = (w0 & 0x7fffu) << 3;  // 8 mm steps
      f.reflectivity[i] = p[2];
      f.near_ir[i] = static_cast<std::uint16_t>(p[3] << 4);
      break;
  }
}

}  // namespace

void ouster_packet_columns(std::span<const std::uint8_t> packet, const OusterMetadata& m,
                           std::vector<OusterColumn>& out) {
  out.clear();
  if (packet.size() != m.packet_bytes()) return;
  const std::size_t col_bytes = column_bytes(m), header = layout(m.profile).packet_header;
  for (int c = 0; c < m.columns_per_packet; ++c) {
    const std::uint8_t* col = packet.data() + header + std::size_t(c) * col_bytes;
    const OusterColumn h{get<std::uint64_t>(col), get<std::uint16_t>(col + 8),
                         m.profile == OusterProfile::legacy
                             ? std::uint64_t{get<std::uint32_t>(col + col_bytes - 4)}
                             : std::uint64_t{get<std::uint16_t>(col + 10)}};
    if (h.status & 1u) out.push_back(h);
  }
}

bool add_ouster_packet(std::span<const std::uint8_t> packet, const OusterMetadata& m,
                       OusterFrame& frame) {
  const std::optional<int> id = ouster_packet_frame_id(packet, m);
  if (!id || frame.width != m.columns_per_frame || frame.height != m.pixels_per_column)
    return false;
  if (frame.frame_id < 0) frame.frame_id = *id;
  const Layout l = layout(m.profile);
  const std::size_t col_bytes = column_bytes(m), w = static_cast<std::size_t>(frame.width);
  for (int c = 0; c < m.columns_per_packet; ++c) {
    const std::uint8_t* col = packet.data() + l.packet_header + std::size_t(c) * col_bytes;
    const std::uint16_t mid = get<std::uint16_t>(col + 8);
    const std::uint64_t status = m.profile == OusterProfile::legacy
                                     ? get<std::uint32_t>(col + col_bytes - 4)
                                     : get<std::uint16_t>(col + 10);
    if (!(status & 1u) || mid >= w) continue;
    if (!(frame.status[mid] & 1u)) ++frame.valid_columns;
    frame.timestamp_ns[mid] = get<std::uint64_t>(col);
    frame.measurement_id[mid] = mid;
    frame.status[mid] = status;
    for (std::size_t u = 0; u < static_cast<std::size_t>(frame.height); ++u)
      decode_pixel(col + l.column_header + u * l.pixel, m.profile, u * w + mid, frame);
  }
  return true;
}

OusterRays ouster_rays(const OusterMetadata& m) {
  OusterRays r;
  r.width = m.columns_per_frame, r.height = m.pixels_per_column;
  const Eigen::Matrix4d& b = m.beam_to_lidar_mm;
  const double n = b(2, 3) != 0 ? std::hypot(b(0, 3), b(2, 3)) : b(0, 3);
  const Eigen::Matrix3d R = m.lidar_to_sensor_mm.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = m.lidar_to_sensor_mm.topRightCorner<3, 1>();
  const std::size_t w = static_cast<std::size_t>(r.width), h = static_cast<std::size_t>(r.height);
  r.direction.resize(w * h), r.offset_m.resize(w * h), r.ring.resize(h);
  for (std::size_t u = 0; u < h; ++u) {
    for (std::size_t k = 0; k < h; ++k)
      if (m.beam_altitude_deg[k] < m.beam_altitude_deg[u] ||
          (m.beam_altitude_deg[k] == m.beam_altitude_deg[u] && k > u))
        ++r.ring[u];
    const double altitude = m.beam_altitude_deg[u] * M_PI / 180.0;
    const double azimuth = -m.beam_azimuth_deg[u] * M_PI / 180.0;
    for (std::size_t v = 0; v < w; ++v) {
      // The encoder angle turns clockwise from x as the measurement id grows.
      const double encoder = 2.0 * M_PI - double(v) * 2.0 * M_PI / double(w);
      const Eigen::Vector3d d(std::cos(encoder + azimuth) * std::cos(altitude),
                              std::sin(encoder + azimuth) * std::cos(altitude), std::sin(altitude));
      const Eigen::Vector3d o(std::cos(encoder) * b(0, 3) - d.x() * n,
                              std::sin(encoder) * b(0, 3) - d.y() * n, -d.z() * n + b(2, 3));
      r.direction[u * w + v] = (R * d).cast<float>();
      r.offset_m[u * w + v] = (1e-3 * (R * o + t)).cast<float>();
    }
  }
  return r;
}

PointCloud ouster_cloud(const OusterFrame& f, const OusterRays& rays,
                        const OusterCloudConfig& config) {
  PointCloud cloud;
  if (rays.width != f.width || rays.height != f.height)
    throw InvalidArgument(fmt::format("an Ouster frame of {} x {} with rays of {} x {}", f.width,
                                      f.height, rays.width, rays.height));
  const std::size_t w = static_cast<std::size_t>(f.width), h = static_cast<std::size_t>(f.height);
  std::uint64_t t0 = std::numeric_limits<std::uint64_t>::max();
  for (std::size_t v = 0; v < w; ++v)
    if (f.status[v] & 1u) t0 = std::min(t0, f.timestamp_ns[v]);
  cloud.reserve(f.range.size(), false, true, true);
  // Column by column: the points come in firing order.
  for (std::size_t v = 0; v < w; ++v) {
    if (!(f.status[v] & 1u)) continue;
    const float time = static_cast<float>(1e-9 * double(f.timestamp_ns[v] - t0));
    for (std::size_t u = 0; u < h; ++u) {
      const std::size_t i = u * w + v;
      const double r = 1e-3 * f.range[i];
      if (f.range[i] == 0 || r < config.min_range_m || r > config.max_range_m) continue;
      cloud.xyz.push_back(static_cast<float>(r) * rays.direction[i] + rays.offset_m[i]);
      cloud.intensity.push_back(f.reflectivity[i]);
      cloud.ring.push_back(rays.ring[u]);
      cloud.time.push_back(time);
    }
  }
  return cloud;
}

}  // namespace ndtkit::io
