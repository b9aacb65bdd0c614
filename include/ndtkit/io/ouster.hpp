// SPDX-License-Identifier: BSD-3-Clause
// Ouster lidar packets: the sensor's metadata JSON, the packet layouts of its UDP profiles, a
// frame's channel fields as the sensor sends them, and its points. Written to Ouster's published
// sensor documentation (the firmware user manual's lidar data format); no Debian package decodes
// Ouster packets.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::io {

/// The lidar UDP profiles decoded (`udp_profile_lidar`; no key: legacy).
enum class OusterProfile {
  legacy,                       ///< firmware before 2.2: 12 bytes a pixel, per-column status
  rng19_rfl8_sig16_nir16_dual,  ///< two returns, 16 bytes a pixel
  rng19_rfl8_sig16_nir16,       ///< one return, 12 bytes a pixel
  rng15_rfl8_nir8,              ///< low bandwidth, 4 bytes a pixel, range in 8 mm steps
};
const char* to_string(OusterProfile profile);

/// What a frame's decoding needs from the sensor's metadata: the flat layout of firmware 2.x
/// and ouster-sdk's nested one (sensor_info / lidar_data_format / beam_intrinsics ...).
struct OusterMetadata {
  std::string product_line;  ///< "OS-1-128"
  std::string firmware;      ///< "v2.3.0"
  OusterProfile profile = OusterProfile::legacy;
  int columns_per_frame = 1024, columns_per_packet = 16, pixels_per_column = 64;
  int column_first = 0, column_last = 1023;  ///< the column window sent, inclusive
  std::vector<double> beam_altitude_deg, beam_azimuth_deg;
  std::vector<int> pixel_shift_by_row;
  Eigen::Matrix4d beam_to_lidar_mm = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d lidar_to_sensor_mm = Eigen::Matrix4d::Identity();
  std::uint16_t lidar_port = 7502, imu_port = 7503;

  /// Bytes of one lidar packet in this profile.
  std::size_t packet_bytes() const;
  /// Columns inside the column window.
  int window_columns() const { return column_last - column_first + 1; }
};

/// FormatError naming `name` when the text is not JSON, misses a key the decoding needs, or its
/// sizes disagree (beam tables against pixels_per_column, an unknown profile).
OusterMetadata parse_ouster_metadata(std::string_view json, const std::string& name);
/// The metadata JSON file; IoError when it cannot be read.
OusterMetadata read_ouster_metadata(const std::filesystem::path& path);

/// One frame's fields as the sensor sends them: staggered (column = measurement id), row-major
/// height x width images, ouster-sdk's LidarScan fields and types. A column missing from the
/// packets is zero.
struct OusterFrame {
  int frame_id = -1;
  int width = 0, height = 0;
  std::vector<std::uint64_t> timestamp_ns;    ///< per column, the sensor's clock
  std::vector<std::uint16_t> measurement_id;  ///< per column
  std::vector<std::uint64_t> status;          ///< per column; bit 0: valid
  std::vector<std::uint32_t> range, range2;   ///< millimetres (range2: the second return)
  std::vector<std::uint16_t> signal, signal2, near_ir;
  std::vector<std::uint8_t> reflectivity, reflectivity2;
  std::size_t valid_columns = 0;

  /// An empty frame for this sensor.
  explicit OusterFrame(const OusterMetadata& m);
  OusterFrame() = default;
};

/// The frame id of a lidar packet; std::nullopt when its size is not the profile's.
std::optional<int> ouster_packet_frame_id(std::span<const std::uint8_t> packet,
                                          const OusterMetadata& m);
/// A column's header.
struct OusterColumn {
  std::uint64_t timestamp_ns = 0;
  std::uint16_t measurement_id = 0;
  std::uint64_t status = 0;
};
/// The valid columns of a lidar packet (status bit 0 set) into `out` (cleared first, so one
/// vector serves a stream); none when its size is not the profile's.
void ouster_packet_columns(std::span<const std::uint8_t> packet, const OusterMetadata& m,
                           std::vector<OusterColumn>& out);
/// Writes the valid columns of a lidar packet into `frame` (measurement ids past the width are
/// left out). False when the packet's size is not the profile's.
bool add_ouster_packet(std::span<const std::uint8_t> packet, const OusterMetadata& m,
                       OusterFrame& frame);

/// Each pixel's ray in the sensor frame: point = range_m * direction + offset (ouster-sdk's
/// XYZ lookup table: beam angles, the beam origin's offset, lidar_to_sensor_transform).
struct OusterRays {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> direction, offset_m;  ///< row-major, height x width
  std::vector<std::uint16_t> ring;                   ///< per row: rank of its altitude, 0 = lowest
};
OusterRays ouster_rays(const OusterMetadata& m);

struct OusterCloudConfig {
  double min_range_m = 0.4;    ///< closer returns are dropped (the housing, the vehicle)
  double max_range_m = 200.0;  ///< farther returns are dropped
};

/// The frame's first returns as a scan in the sensor frame, column by column (firing order):
/// intensity = reflectivity, ring = the row's rank (0 = the lowest beam), time = seconds after
/// the frame's first valid column.
PointCloud ouster_cloud(const OusterFrame& frame, const OusterRays& rays,
                        const OusterCloudConfig& config = {});

}  // namespace ndtkit::io
