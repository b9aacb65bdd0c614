// SPDX-License-Identifier: BSD-3-Clause
// Velodyne data packets (the 1206-byte UDP payload of the VLP-16, HDL-32E and VLP-32C): laser
// tables, packet fields and the decoding of one packet's returns, with each point's firing time.
// Written to Velodyne's published packet layout and firing timing (the VLP-16, HDL-32E and
// VLP-32C user manuals); no Debian package decodes them.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::io {

/// The sensors whose packets are decoded.
enum class VelodyneModel { vlp16, hdl32e, vlp32c, vls128 };
const char* to_string(VelodyneModel model);
/// "vlp16" / "VLP-16", "hdl32e" / "HDL-32E", "vlp32c" / "VLP-32C", "vls128" / "VLS-128"
/// (case-insensitive); InvalidArgument otherwise.
VelodyneModel parse_velodyne_model(const std::string& text);

/// How a sensor reports its returns (factory byte 1204 of each packet).
enum class VelodyneReturnMode { strongest, last, dual };
const char* to_string(VelodyneReturnMode mode);

inline constexpr std::size_t kVelodynePacketBytes = 1206;
inline constexpr int kVelodyneBlocks = 12;

/// One laser of a calibration. Angles in radians, offsets in metres.
struct VelodyneLaser {
  double elevation_rad = 0.0;       ///< vert_correction
  double azimuth_offset_rad = 0.0;  ///< rot_correction (subtracted from the block azimuth)
  double vertical_offset_m = 0.0;   ///< vert_offset_correction (added to z)
  double distance_offset_m = 0.0;   ///< dist_correction (added to the range)
  // Derived by velodyne_calibration() and read_velodyne_calibration():
  std::uint16_t ring = 0;  ///< rank of the elevation, 0 = the lowest beam
  double cos_elevation = 1, sin_elevation = 0, cos_azimuth_offset = 1, sin_azimuth_offset = 0;
};

/// A sensor's laser table, range unit and the returns kept.
struct VelodyneCalibration {
  VelodyneModel model = VelodyneModel::vlp16;
  std::vector<VelodyneLaser> lasers;  ///< 16 (VLP-16) or 32 (HDL-32E, VLP-32C)
  double distance_unit_m = 0.002;     ///< 0.004 for the VLP-32C and the VLS-128
  double min_range_m = 0.4;           ///< closer returns are dropped (the housing, the vehicle)
  double max_range_m = 200.0;         ///< farther returns are dropped
};

/// The model's published laser table (elevations from the user manual; the VLP-32C's azimuth
/// offsets). The VLS-128 has none here: InvalidArgument asking for its calibration YAML.
VelodyneCalibration velodyne_calibration(VelodyneModel model);
/// The ROS velodyne_pointcloud calibration YAML (`lasers:` with laser_id, vert_correction,
/// rot_correction, vert_offset_correction, dist_correction; the format nebula and the ROS driver
/// ship). The range unit is the packet format's, whatever the file's distance_resolution says
/// (nebula's VLS-128 file says 7 mm; its packets count 4 mm). FormatError naming the file when a
/// laser is missing, repeated or not finite, or the laser count does not fit `model`.
VelodyneCalibration read_velodyne_calibration(const std::filesystem::path& path,
                                              VelodyneModel model);

/// The fields of a data packet that say what sent it. std::nullopt when `payload` is no data
/// packet (size, or a block without the 0xFFEE flag).
struct VelodynePacketHeader {
  std::uint32_t timestamp_us = 0;  ///< microseconds past the hour, first firing of block 0
  std::uint8_t return_byte = 0;    ///< 0x37 strongest, 0x38 last, 0x39 dual
  std::uint8_t product_id = 0;     ///< 0x21 HDL-32E, 0x22 VLP-16 (early VLP-16s also say 0x21),
                                   ///< 0x28 VLP-32C
  std::array<std::uint16_t, kVelodyneBlocks> azimuth_centideg{};
  /// Each block's laser bank by its flag (0xFFEE 0, 0xFFDD 1, 0xFFCC 2, 0xFFBB 3): the VLS-128's
  /// 128 lasers come 32 to a block; the other models use bank 0 only.
  std::array<std::uint8_t, kVelodyneBlocks> bank{};
};
std::optional<VelodynePacketHeader> parse_velodyne_header(std::span<const std::uint8_t> payload);
/// The return mode of a factory byte; std::nullopt for an unknown byte.
std::optional<VelodyneReturnMode> velodyne_return_mode(std::uint8_t return_byte);

/// The model from a packet's product id and the spacing of its packets (the early VLP-16
/// firmware reports the HDL-32E's id; its packets come 1.33 ms apart, the HDL-32E's 0.55 ms).
/// std::nullopt when the id is none of the decoded models.
std::optional<VelodyneModel> detect_velodyne_model(std::uint8_t product_id,
                                                   double packet_interval_us,
                                                   VelodyneReturnMode mode);
/// Seconds from one packet to the next at the sensor's firing rate.
double velodyne_packet_period_s(VelodyneModel model, VelodyneReturnMode mode);
/// Seconds from a packet's first firing to the first firing of block b.
double velodyne_block_offset_s(VelodyneModel model, VelodyneReturnMode mode, int b);

/// Appends the returns of blocks [first_block, end_block) of a data packet to `out` (ring and
/// time channels filled; time = seconds after `time_origin_s` of the firing, where the packet's
/// first firing is at `packet_time_s`). `next_azimuth_centideg` is the azimuth of the block after
/// the packet (for the azimuth of the last block's firings), or std::nullopt to extrapolate.
/// Points are in the ROS sensor frame: x forward (azimuth 0), y left, z up. A second return
/// equal to the first is dropped. Returns the number of points appended.
std::size_t decode_velodyne_blocks(std::span<const std::uint8_t> payload,
                                   const VelodyneCalibration& calibration, VelodyneReturnMode mode,
                                   int first_block, int end_block,
                                   std::optional<std::uint16_t> next_azimuth_centideg,
                                   double packet_time_s, double time_origin_s, PointCloud& out);

}  // namespace ndtkit::io
