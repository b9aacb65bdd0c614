// SPDX-License-Identifier: BSD-3-Clause
// ROS 1 bags written with Debian's librosbag-storage: PointCloud2 messages serialized by
// io::encode_point_cloud2, handed to rosbag as bytes of a type whose traits name
// sensor_msgs/PointCloud2.
#include <fmt/format.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/recording_writer.hpp"
#include "ndtkit/io/ros_messages.hpp"

namespace ndtkit::io::detail {
/// A serialized sensor_msgs/PointCloud2.
struct Ros1PointCloud2Bytes {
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
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<ndtkit::io::detail::Ros1PointCloud2Bytes> {
  template <typename Stream>
  static void write(Stream& s, const ndtkit::io::detail::Ros1PointCloud2Bytes& m) {
    std::memcpy(s.advance(static_cast<std::uint32_t>(m.bytes->size())), m.bytes->data(),
                m.bytes->size());
  }
  static std::uint32_t serializedLength(const ndtkit::io::detail::Ros1PointCloud2Bytes& m) {
    return static_cast<std::uint32_t>(m.bytes->size());
  }
};
}  // namespace ros::serialization

namespace ndtkit::io {

std::size_t write_rosbag1(const ScanSource& drive, const std::filesystem::path& tmp,
                          const RecordingWriteOptions& o, const std::vector<std::size_t>& frames) {
  try {
    rosbag::Bag bag(tmp.string(), rosbag::bagmode::Write);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const std::int64_t ns = std::llround(drive.stamp(frames[k]) * 1e9);
      if (ns < 0 || ns / 1'000'000'000 > 4294967295LL)
        throw InvalidArgument(
            fmt::format("{}: scan {}: a stamp a ROS 1 time cannot hold", drive.name(), frames[k]));
      const std::vector<std::uint8_t> msg =
          encode_point_cloud2(drive.scan(frames[k]), ns, o.frame_id, RosEncoding::ros1);
      // rosbag logs no message at time 0 (ros::TIME_MIN is 1 ns); the header keeps the stamp.
      const std::int64_t log = std::max<std::int64_t>(ns, 1);
      const ros::Time t(static_cast<std::uint32_t>(log / 1'000'000'000),
                        static_cast<std::uint32_t>(log % 1'000'000'000));
      bag.write(o.lidar_topic, t, detail::Ros1PointCloud2Bytes{&msg});
      if (o.progress) o.progress(k + 1, frames.size());
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw IoError(fmt::format("{}: ROS 1 bag: {}", tmp.string(), e.what()));
  }
  return frames.size();
}

}  // namespace ndtkit::io
