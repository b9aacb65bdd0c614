// SPDX-License-Identifier: BSD-3-Clause
// ROS 1 bags written with Debian's librosbag-storage: PointCloud2 and NavSatFix messages
// serialized by io::encode_point_cloud2 / encode_nav_sat_fix, handed to rosbag as bytes of types
// whose traits name sensor_msgs/PointCloud2 and sensor_msgs/NavSatFix.
#include <fmt/format.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/recording_writer.hpp"
#include "ndtkit/io/ros_messages.hpp"

namespace ndtkit::io::detail {
/// A serialized sensor_msgs/PointCloud2.
struct Ros1PointCloud2Bytes {
  const std::vector<std::uint8_t>* bytes = nullptr;
};
/// A serialized sensor_msgs/NavSatFix.
struct Ros1NavSatFixBytes {
  const std::vector<std::uint8_t>* bytes = nullptr;
};
}  // namespace ndtkit::io::detail

namespace ros::message_traits {
using ndtkit::io::detail::Ros1PointCloud2Bytes;
template <>
struct MD5Sum<Ros1PointCloud2Bytes> {
  static const char* value() { return "1158d486dd51d683ce2f1be655c3c181"; }
  static const char* value(const Ros1PointCloud2Bytes&) { return value(); }
};
template <>
struct DataType<Ros1PointCloud2Bytes> {
  static const char* value() { return "sensor_msgs/PointCloud2"; }
  static const char* value(const Ros1PointCloud2Bytes&) { return value(); }
};
template <>
struct Definition<Ros1PointCloud2Bytes> {
  static const char* value() {
    return "Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\n"
           "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"
           "================================================================================\n"
           "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
           "================================================================================\n"
           "MSG: sensor_msgs/PointField\nuint8 INT8    = 1\nuint8 UINT8   = 2\nuint8 INT16   = 3\n"
           "uint8 UINT16  = 4\nuint8 INT32   = 5\nuint8 UINT32  = 6\nuint8 FLOAT32 = 7\n"
           "uint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8  datatype\nuint32 count\n";
  }
  static const char* value(const Ros1PointCloud2Bytes&) { return value(); }
};
using ndtkit::io::detail::Ros1NavSatFixBytes;
template <>
struct MD5Sum<Ros1NavSatFixBytes> {
  static const char* value() { return "2d3a8cd499b9b4a0249fb98fd05cfa48"; }
  static const char* value(const Ros1NavSatFixBytes&) { return value(); }
};
template <>
struct DataType<Ros1NavSatFixBytes> {
  static const char* value() { return "sensor_msgs/NavSatFix"; }
  static const char* value(const Ros1NavSatFixBytes&) { return value(); }
};
template <>
struct Definition<Ros1NavSatFixBytes> {
  static const char* value() {
    return "uint8 COVARIANCE_TYPE_UNKNOWN=0\nuint8 COVARIANCE_TYPE_APPROXIMATED=1\n"
           "uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2\nuint8 COVARIANCE_TYPE_KNOWN=3\n"
           "Header header\nNavSatStatus status\nfloat64 latitude\nfloat64 longitude\n"
           "float64 altitude\nfloat64[9] position_covariance\nuint8 position_covariance_type\n"
           "================================================================================\n"
           "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
           "================================================================================\n"
           "MSG: sensor_msgs/NavSatStatus\nint8 STATUS_NO_FIX=-1\nint8 STATUS_FIX=0\n"
           "int8 STATUS_SBAS_FIX=1\nint8 STATUS_GBAS_FIX=2\nuint16 SERVICE_GPS=1\n"
           "uint16 SERVICE_GLONASS=2\nuint16 SERVICE_COMPASS=4\nuint16 SERVICE_GALILEO=8\n"
           "int8 status\nuint16 service\n";
  }
  static const char* value(const Ros1NavSatFixBytes&) { return value(); }
};
}  // namespace ros::message_traits

namespace ros::serialization {
/// Messages already serialized: their bytes as they are.
template <typename Bytes>
struct SerializedBytes {
  template <typename Stream>
  static void write(Stream& s, const Bytes& m) {
    std::memcpy(s.advance(static_cast<std::uint32_t>(m.bytes->size())), m.bytes->data(),
                m.bytes->size());
  }
  static std::uint32_t serializedLength(const Bytes& m) {
    return static_cast<std::uint32_t>(m.bytes->size());
  }
};
template <>
struct Serializer<ndtkit::io::detail::Ros1PointCloud2Bytes>
    : SerializedBytes<ndtkit::io::detail::Ros1PointCloud2Bytes> {};
template <>
struct Serializer<ndtkit::io::detail::Ros1NavSatFixBytes>
    : SerializedBytes<ndtkit::io::detail::Ros1NavSatFixBytes> {};
}  // namespace ros::serialization

namespace ndtkit::io {

namespace {

/// A ROS 1 time; rosbag logs no message at time 0 (ros::TIME_MIN is 1 ns).
ros::Time log_time(std::int64_t ns) {
  const std::int64_t log = std::max<std::int64_t>(ns, 1);
  return ros::Time(static_cast<std::uint32_t>(log / 1'000'000'000),
                   static_cast<std::uint32_t>(log % 1'000'000'000));
}

}  // namespace

std::size_t write_rosbag1(const ScanSource& drive, const std::filesystem::path& tmp,
                          const RecordingWriteOptions& o, const std::vector<std::size_t>& frames,
                          const std::vector<RosNavSatFix>& fixes) {
  try {
    rosbag::Bag bag(tmp.string(), rosbag::bagmode::Write);
    std::size_t next_fix = 0;
    const auto fixes_until = [&](std::int64_t ns) {
      for (; next_fix < fixes.size() && fixes[next_fix].header.stamp_ns <= ns; ++next_fix) {
        const std::int64_t t = fixes[next_fix].header.stamp_ns;
        if (t / 1'000'000'000 > 4294967295LL) break;  // past a ROS 1 time: left out
        const std::vector<std::uint8_t> msg =
            encode_nav_sat_fix(fixes[next_fix], RosEncoding::ros1);
        bag.write(o.gnss_topic, log_time(t), detail::Ros1NavSatFixBytes{&msg});
      }
    };
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const std::int64_t ns = std::llround(drive.stamp(frames[k]) * 1e9);
      if (ns < 0 || ns / 1'000'000'000 > 4294967295LL)
        throw InvalidArgument(
            fmt::format("{}: scan {}: a stamp a ROS 1 time cannot hold", drive.name(), frames[k]));
      fixes_until(ns);
      const std::vector<std::uint8_t> msg =
          encode_point_cloud2(drive.scan(frames[k]), ns, o.frame_id, RosEncoding::ros1);
      bag.write(o.lidar_topic, log_time(ns), detail::Ros1PointCloud2Bytes{&msg});
      if (o.progress) o.progress(k + 1, frames.size());
    }
    fixes_until(std::numeric_limits<std::int64_t>::max());
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw IoError(fmt::format("{}: ROS 1 bag: {}", tmp.string(), e.what()));
  }
  return frames.size();
}

}  // namespace ndtkit::io
