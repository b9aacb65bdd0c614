// SPDX-License-Identifier: BSD-3-Clause
// The ROS messages a drive is made of, decoded from their serialized bytes: CDR (ROS 2 bags and
// MCAP; the OMG XCDR1 layout rosbag2 writes) and the ROS 1 serialization. Written to the
// published layouts (no Debian package decodes CDR without a ROS 2 installation).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/tf_tree.hpp"

namespace ndtkit::io {

/// How a message was serialized.
enum class RosEncoding { cdr, ros1 };

/// std_msgs/Header (ROS 1's seq is read and dropped).
struct RosHeader {
  std::int64_t stamp_ns = 0;
  std::string frame_id;
};

/// A sensor_msgs/PointCloud2 as a scan: x, y, z (FLOAT32 or FLOAT64), intensity (or
/// reflectivity), ring, a SemanticKITTI label and a per-point time. Per-point times, in the units
/// the drivers use: integer fields (Ouster `t`, Livox `offset_time`, nebula `time_stamp`) are
/// nanoseconds, floating fields (`time`, `timestamp`) seconds, relative to the header stamp or,
/// when larger than a day, since 1970. The scan starts at its earliest point: `stamp_ns` is then
/// that point's time and every `time` is seconds after it. Non-finite points are dropped and
/// counted.
struct RosCloud {
  RosHeader header;
  std::int64_t stamp_ns = 0;
  PointCloud cloud;
  std::size_t dropped_non_finite = 0;
  std::vector<std::string> ignored_fields;
};

/// sensor_msgs/NavSatFix: latitude and longitude in degrees, altitude in metres; `status` -1 (no
/// fix) to 2 (ground-based augmentation); the position covariance's diagonal, m².
struct RosNavSatFix {
  RosHeader header;
  int status = -1;
  double latitude_deg = 0, longitude_deg = 0, altitude_m = 0;
  double variance_east = 0, variance_north = 0, variance_up = 0;
};

/// sensor_msgs/Imu: angular velocity (rad/s) and linear acceleration (m/s²) in the IMU's frame.
struct RosImu {
  RosHeader header;
  double gyro[3] = {0, 0, 0}, accel[3] = {0, 0, 0};
};

/// Raw lidar packets of one message (velodyne_msgs/VelodyneScan: 1206-byte payloads).
struct RosPackets {
  RosHeader header;
  std::vector<std::int64_t> stamp_ns;
  std::vector<std::vector<std::uint8_t>> payloads;
};

/// FormatError naming `what` (a topic and a message) when the bytes do not hold the message:
/// cut short, a length beyond the message, a point layout without x, y, z, or fields outside a
/// point.
RosCloud decode_point_cloud2(std::span<const std::uint8_t> bytes, RosEncoding encoding,
                             const std::string& what);
RosNavSatFix decode_nav_sat_fix(std::span<const std::uint8_t> bytes, RosEncoding encoding,
                                const std::string& what);
RosImu decode_imu(std::span<const std::uint8_t> bytes, RosEncoding encoding,
                  const std::string& what);
RosPackets decode_velodyne_scan(std::span<const std::uint8_t> bytes, RosEncoding encoding,
                                const std::string& what);
/// ouster_ros/PacketMsg (ROS 1), ouster_sensor_msgs/msg/PacketMsg (ROS 2): one UDP payload.
std::vector<std::uint8_t> decode_packet_msg(std::span<const std::uint8_t> bytes,
                                            RosEncoding encoding, const std::string& what);
/// tf2_msgs/TFMessage (and ROS 1's tf/tfMessage): geometry_msgs/TransformStamped[], each a
/// child frame in its header's frame. FormatError naming `what` for a non-unit quaternion.
std::vector<FrameTransform> decode_tf_message(std::span<const std::uint8_t> bytes,
                                              RosEncoding encoding, const std::string& what);
/// std_msgs/String (the Ouster drivers' metadata topic).
std::string decode_string(std::span<const std::uint8_t> bytes, RosEncoding encoding,
                          const std::string& what);

/// A scan as sensor_msgs/PointCloud2 in the ROS Velodyne driver's layout: x y z intensity FLOAT32,
/// ring UINT16, label UINT32 (SemanticKITTI) and time FLOAT32 (seconds after `stamp_ns`) when the
/// cloud has them; one row.
std::vector<std::uint8_t> encode_point_cloud2(const PointCloud& cloud, std::int64_t stamp_ns,
                                              const std::string& frame_id, RosEncoding encoding);

/// A fix as sensor_msgs/NavSatFix (service GPS, the covariance diagonal, type DIAGONAL_KNOWN).
std::vector<std::uint8_t> encode_nav_sat_fix(const RosNavSatFix& fix, RosEncoding encoding);

/// The message types decoded above, ROS 2 names ("sensor_msgs/msg/PointCloud2") or ROS 1
/// ("sensor_msgs/PointCloud2").
enum class RosType {
  point_cloud2,
  nav_sat_fix,
  imu,
  velodyne_scan,
  ouster_packet,
  string,
  tf_message,
  other
};
RosType ros_type(const std::string& type_name);

}  // namespace ndtkit::io
