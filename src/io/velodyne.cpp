// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/velodyne.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::size_t kBlockBytes = 100;

// Firing timing from the user manuals, microseconds. VLP-16: a block holds two firing sequences
// of 16 lasers, 2.304 us apart, sequences 55.296 us apart. HDL-32E: one sequence of 32 lasers
// per block, 1.152 us apart, blocks 46.08 us apart. VLP-32C: one sequence of 32 lasers fired two
// at a time, pairs 2.304 us apart, blocks 55.296 us apart.
struct Timing {
  int lasers;          ///< lasers per firing sequence
  int sequences;       ///< firing sequences per block
  int together;        ///< lasers fired at once
  double laser_us;     ///< between two firings of a sequence
  double sequence_us;  ///< between two sequences
};
Timing timing(VelodyneModel model) {
  switch (model) {
    case VelodyneModel::vlp16:
      return {16, 2, 1, 2.304, 55.296};
    case VelodyneModel::vlp32c:
      return {32, 1, 2, 2.304, 55.296};
    case VelodyneModel::vls128:  // 4 blocks (banks of 32 lasers) per sequence; see decode_vls128
      return {128, 1, 8, 2.665, 53.3};
    default:
      return {32, 1, 1, 1.152, 46.08};
  }
}

// The published elevations, degrees, in laser order.
constexpr double kVlp16Elevation[16] = {-15, 1, -13, 3,  -11, 5,  -9, 7,
                                        -7,  9, -5,  11, -3,  13, -1, 15};
constexpr double kHdl32Elevation[32] = {-30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33,
                                        -25.33, -4.00, -24.00, -2.67, -22.67, -1.33, -21.33, 0.00,
                                        -20.00, 1.33,  -18.67, 2.67,  -17.33, 4.00,  -16.00, 5.33,
                                        -14.67, 6.67,  -13.33, 8.00,  -12.00, 9.33,  -10.67, 10.67};

// The VLP-32C's published elevations and azimuth offsets, degrees, in laser order.
constexpr double kVlp32Elevation[32] = {
    -25.0,  -1.0,   -1.667, -15.639, -11.31, 0.0,    -0.667, -8.843, -7.254, 0.333,  -0.333,
    -6.148, -5.333, 1.333,  0.667,   -4.0,   -4.667, 1.667,  1.0,    -3.667, -3.333, 3.333,
    2.333,  -2.667, -3.0,   7.0,     4.667,  -2.333, -2.0,   15.0,   10.333, -1.333};
constexpr double kVlp32Azimuth[32] = {
    -1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 1.4, -4.2, 1.4, -4.2, 1.4,
    -1.4, 4.2, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4};

std::uint16_t le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// The derived fields: sines and cosines, and the rings (each laser's rank by elevation, ties by
/// laser order).
void finish(std::vector<VelodyneLaser>& lasers) {
  for (VelodyneLaser& l : lasers) {
    l.cos_elevation = std::cos(l.elevation_rad), l.sin_elevation = std::sin(l.elevation_rad);
    l.cos_azimuth_offset = std::cos(l.azimuth_offset_rad);
    l.sin_azimuth_offset = std::sin(l.azimuth_offset_rad);
  }
  std::vector<std::size_t> order(lasers.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return lasers[a].elevation_rad < lasers[b].elevation_rad;
  });
  for (std::size_t r = 0; r < order.size(); ++r)
    lasers[order[r]].ring = static_cast<std::uint16_t>(r);
}

/// Azimuth step in centidegrees from `a` to `b` (the sensor turns towards larger azimuths).
int azimuth_step(std::uint16_t a, std::uint16_t b) { return ((b - a) % 36000 + 36000) % 36000; }

}  // namespace

const char* to_string(VelodyneModel model) {
  switch (model) {
    case VelodyneModel::vlp16:
      return "VLP-16";
    case VelodyneModel::vlp32c:
      return "VLP-32C";
    case VelodyneModel::vls128:
      return "VLS-128";
    default:
      return "HDL-32E";
  }
}

VelodyneModel parse_velodyne_model(const std::string& text) {
  std::string t;
  for (char c : text)
    if (c != '-' && c != '_') t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "vlp16") return VelodyneModel::vlp16;
  if (t == "hdl32e" || t == "hdl32") return VelodyneModel::hdl32e;
  if (t == "vlp32c" || t == "vlp32") return VelodyneModel::vlp32c;
  if (t == "vls128") return VelodyneModel::vls128;
  throw InvalidArgument(fmt::format(
      "lidar model '{}': the Velodyne models decoded are VLP-16, HDL-32E, VLP-32C and VLS-128",
      text));
}

const char* to_string(VelodyneReturnMode mode) {
  switch (mode) {
    case VelodyneReturnMode::strongest:
      return "strongest";
    case VelodyneReturnMode::last:
      return "last";
    default:
      return "dual";
  }
}

VelodyneCalibration velodyne_calibration(VelodyneModel model) {
  VelodyneCalibration c;
  c.model = model;
  if (model == VelodyneModel::vls128)
    throw InvalidArgument(
        "the VLS-128 has no built-in laser table: give its calibration YAML (--lidar-calibration)");
  const double* table = model == VelodyneModel::vlp16    ? kVlp16Elevation
                        : model == VelodyneModel::vlp32c ? kVlp32Elevation
                                                         : kHdl32Elevation;
  const int n = timing(model).lasers;
  for (int i = 0; i < n; ++i)
    c.lasers.push_back({table[i] * kDeg,
                        model == VelodyneModel::vlp32c ? kVlp32Azimuth[i] * kDeg : 0.0, 0.0, 0.0});
  if (model == VelodyneModel::vlp32c) c.distance_unit_m = 0.004;  // the packet format's unit
  finish(c.lasers);
  return c;
}

VelodyneCalibration read_velodyne_calibration(const std::filesystem::path& path,
                                              VelodyneModel model) {
  const auto fail = [&](const std::string& why) {
    return FormatError(fmt::format("{}: Velodyne calibration: {}", path.string(), why));
  };
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::BadFile&) {
    throw IoError(fmt::format("{}: cannot read the Velodyne calibration", path.string()));
  } catch (const YAML::Exception& e) {
    throw fail(e.what());
  }
  VelodyneCalibration c;
  if (model == VelodyneModel::vls128) {
    c.model = model, c.distance_unit_m = 0.004;
    c.lasers.resize(128);
  } else {
    c = velodyne_calibration(model);
  }
  const YAML::Node lasers = root.IsMap() ? root["lasers"] : YAML::Node();
  if (!lasers || !lasers.IsSequence()) throw fail("no `lasers:` list");
  if (lasers.size() != c.lasers.size())
    throw fail(
        fmt::format("{} lasers, the {} has {}", lasers.size(), to_string(model), c.lasers.size()));
  std::vector<bool> seen(c.lasers.size(), false);
  try {
    for (const YAML::Node& l : lasers) {
      const auto id = l["laser_id"].as<std::size_t>();
      if (id >= seen.size() || seen[id])
        throw fail(fmt::format("laser_id {} repeated or out of range", id));
      seen[id] = true;
      const auto get = [&](const char* key) {
        const double v = l[key] ? l[key].as<double>() : 0.0;
        if (!std::isfinite(v)) throw fail(fmt::format("laser {}: {} is not finite", id, key));
        return v;
      };
      c.lasers[id] = {get("vert_correction"), get("rot_correction"), get("vert_offset_correction"),
                      get("dist_correction")};
    }
  } catch (const YAML::Exception& e) {
    throw fail(e.what());
  }
  finish(c.lasers);
  return c;
}

std::optional<VelodynePacketHeader> parse_velodyne_header(std::span<const std::uint8_t> payload) {
  if (payload.size() != kVelodynePacketBytes) return std::nullopt;
  VelodynePacketHeader h;
  for (int b = 0; b < kVelodyneBlocks; ++b) {
    const std::uint8_t* block = payload.data() + b * kBlockBytes;
    if (block[0] != 0xFF) return std::nullopt;
    switch (block[1]) {
      case 0xEE:
      case 0xDD:
      case 0xCC:
      case 0xBB:
        h.bank[b] = static_cast<std::uint8_t>((0xEE - block[1]) / 0x11);
        break;
      default:
        return std::nullopt;
    }
    const std::uint16_t az = le16(block + 2);
    if (az > 36000) return std::nullopt;
    h.azimuth_centideg[b] = az == 36000 ? 0 : az;  // some firmware says 360.00 for 0
  }
  h.timestamp_us = le32(payload.data() + 1200);
  h.return_byte = payload[1204];
  h.product_id = payload[1205];
  return h;
}

std::optional<VelodyneReturnMode> velodyne_return_mode(std::uint8_t return_byte) {
  switch (return_byte) {
    case 0x37:
      return VelodyneReturnMode::strongest;
    case 0x38:
      return VelodyneReturnMode::last;
    case 0x39:
      return VelodyneReturnMode::dual;
    default:
      return std::nullopt;
  }
}

double velodyne_packet_period_s(VelodyneModel model, VelodyneReturnMode mode) {
  if (model == VelodyneModel::vls128) return 3 * 53.3e-6;  // three sequences of four blocks
  const Timing t = timing(model);
  const int firings_per_packet =
      kVelodyneBlocks * t.sequences / (mode == VelodyneReturnMode::dual ? 2 : 1);
  return firings_per_packet * t.sequence_us * 1e-6;
}

double velodyne_block_offset_s(VelodyneModel model, VelodyneReturnMode mode, int b) {
  if (model == VelodyneModel::vls128) return (b / 4) * 53.3e-6;
  const int stride = mode == VelodyneReturnMode::dual ? 2 : 1;
  return velodyne_packet_period_s(model, mode) * (b / stride) / (12.0 / stride);
}

std::optional<VelodyneModel> detect_velodyne_model(std::uint8_t product_id,
                                                   double packet_interval_us,
                                                   VelodyneReturnMode mode) {
  if (product_id == 0x22) return VelodyneModel::vlp16;
  if (product_id == 0x28) return VelodyneModel::vlp32c;
  if (product_id == 0xa1) return VelodyneModel::vls128;
  if (product_id != 0x21) return std::nullopt;
  // Between the two models' packet periods (1327 / 553 us single return, half for dual).
  const double split_us = 1e6 * 0.5 *
                          (velodyne_packet_period_s(VelodyneModel::vlp16, mode) +
                           velodyne_packet_period_s(VelodyneModel::hdl32e, mode));
  return packet_interval_us > split_us ? VelodyneModel::vlp16 : VelodyneModel::hdl32e;
}

namespace {

/// The VLS-128's blocks: four banks of 32 lasers share a firing sequence of 53.3 us and its
/// azimuth, three sequences a packet. Its lasers fire 8 at a time, 2.665 us apart, with one idle
/// slot after each 8 firings (the VLS-128 manual's timing table; the ROS velodyne driver's).
std::size_t decode_vls128(const VelodynePacketHeader& h, std::span<const std::uint8_t> payload,
                          const VelodyneCalibration& calibration, int first_block, int end_block,
                          std::optional<std::uint16_t> next_azimuth_centideg, double packet_time_s,
                          double time_origin_s, PointCloud& out) {
  const std::size_t before = out.size();
  for (int b = std::max(first_block, 0); b < std::min(end_block, kVelodyneBlocks); ++b) {
    const int seq = b / 4;
    int step = 0;  // the sequence's azimuth step: to the next sequence, else the previous step
    if (seq < 2)
      step = azimuth_step(h.azimuth_centideg[b], h.azimuth_centideg[4 * (seq + 1)]);
    else if (next_azimuth_centideg)
      step = azimuth_step(h.azimuth_centideg[b], *next_azimuth_centideg);
    else
      step = azimuth_step(h.azimuth_centideg[b - 4], h.azimuth_centideg[b]);
    const std::uint8_t* block = payload.data() + b * kBlockBytes;
    const double block_az = h.azimuth_centideg[b] * 0.01 * kDeg;
    const double block_s = packet_time_s + seq * 53.3e-6 - time_origin_s;
    for (int ch = 0; ch < 32; ++ch) {
      const std::uint16_t raw = le16(block + 4 + 3 * ch);
      if (raw == 0) continue;
      const int laser = 32 * h.bank[b] + ch, group = laser / 8;
      const double fire_us = (group + group / 8) * 2.665;
      const VelodyneLaser& l = calibration.lasers[static_cast<std::size_t>(laser)];
      const double range = raw * calibration.distance_unit_m + l.distance_offset_m;
      if (range < calibration.min_range_m || range > calibration.max_range_m) continue;
      const double az = block_az + step * fire_us / 53.3 * 0.01 * kDeg - l.azimuth_offset_rad;
      const double xy = range * l.cos_elevation;
      out.xyz.emplace_back(float(xy * std::cos(az)), float(-xy * std::sin(az)),
                           float(range * l.sin_elevation + l.vertical_offset_m));
      out.intensity.push_back(block[6 + 3 * ch]);
      out.ring.push_back(l.ring);
      out.time.push_back(float(block_s + fire_us * 1e-6));
    }
  }
  return out.size() - before;
}

}  // namespace

std::size_t decode_velodyne_blocks(std::span<const std::uint8_t> payload,
                                   const VelodyneCalibration& calibration, VelodyneReturnMode mode,
                                   int first_block, int end_block,
                                   std::optional<std::uint16_t> next_azimuth_centideg,
                                   double packet_time_s, double time_origin_s, PointCloud& out) {
  const std::optional<VelodynePacketHeader> h = parse_velodyne_header(payload);
  if (!h) throw InvalidArgument("decode_velodyne_blocks: not a Velodyne data packet");
  if (calibration.model == VelodyneModel::vls128) {
    if (mode == VelodyneReturnMode::dual)
      throw InvalidArgument("decode_velodyne_blocks: dual-return VLS-128 packets are not decoded");
    return decode_vls128(*h, payload, calibration, first_block, end_block, next_azimuth_centideg,
                         packet_time_s, time_origin_s, out);
  }
  const Timing t = timing(calibration.model);
  const int stride = mode == VelodyneReturnMode::dual ? 2 : 1;  // blocks per firing
  const std::size_t before = out.size();
  const double block_us = t.sequences * t.sequence_us;
  // One firing per `stride` blocks; a dual-return packet holds each firing's two returns in a
  // pair of blocks, emitted return by return so that the times never go back.
  for (int b = std::max(first_block, 0) / stride * stride; b < std::min(end_block, kVelodyneBlocks);
       b += stride) {
    // The firing's azimuth step: to the next firing's block, else the previous step.
    int step = 0;
    if (b + stride < kVelodyneBlocks)
      step = azimuth_step(h->azimuth_centideg[b], h->azimuth_centideg[b + stride]);
    else if (next_azimuth_centideg)
      step = azimuth_step(h->azimuth_centideg[b], *next_azimuth_centideg);
    else if (b - stride >= 0)
      step = azimuth_step(h->azimuth_centideg[b - stride], h->azimuth_centideg[b]);
    const std::uint8_t* block = payload.data() + b * kBlockBytes;
    if (h->bank[b] != 0) continue;  // a VLS-128's block
    // One sine and cosine per firing; each laser's share of the step is a small angle (under
    // a degree): its sine and cosine by the series to the fifth order, then angle addition,
    // also for the laser's azimuth offset.
    const double block_az = h->azimuth_centideg[b] * 0.01 * kDeg;
    const double cb = std::cos(block_az), sb = std::sin(block_az);
    const double block_s = packet_time_s + (b / stride) * block_us * 1e-6 - time_origin_s;
    for (int ch = 0; ch < 32; ++ch) {
      const int laser = ch % t.lasers;
      const VelodyneLaser& l = calibration.lasers[static_cast<std::size_t>(laser)];
      const double fire_us = (ch / t.lasers) * t.sequence_us + laser / t.together * t.laser_us;
      const double d = step * fire_us / block_us * 0.01 * kDeg, d2 = d * d;
      const double cd = 1 - d2 / 2 * (1 - d2 / 12), sd = d * (1 - d2 / 6 * (1 - d2 / 20));
      const double ca = cb * cd - sb * sd, sa = sb * cd + cb * sd;
      const double cos_az = ca * l.cos_azimuth_offset + sa * l.sin_azimuth_offset;
      const double sin_az = sa * l.cos_azimuth_offset - ca * l.sin_azimuth_offset;
      const float time_s = float(block_s + fire_us * 1e-6);
      for (int r = 0; r < stride; ++r) {
        const std::uint8_t* cell = block + r * kBlockBytes + 4 + 3 * ch;
        const std::uint16_t raw = le16(cell);
        if (raw == 0 || (r == 1 && raw == le16(block + 4 + 3 * ch))) continue;  // none, or a repeat
        const double range = raw * calibration.distance_unit_m + l.distance_offset_m;
        if (range < calibration.min_range_m || range > calibration.max_range_m) continue;
        const double xy = range * l.cos_elevation;
        out.xyz.emplace_back(float(xy * cos_az), float(-xy * sin_az),
                             float(range * l.sin_elevation + l.vertical_offset_m));
        out.intensity.push_back(cell[2]);
        out.ring.push_back(l.ring);
        out.time.push_back(time_s);
      }
    }
  }
  return out.size() - before;
}

}  // namespace ndtkit::io
