// SPDX-License-Identifier: BSD-3-Clause
// ROS messages and rosbag2 databases (io/ros_messages.hpp, io/bag_drive.hpp): the first byte
// picks PointCloud2, NavSatFix, Imu or VelodyneScan, in CDR (0-3) or the ROS 1 serialization
// (4-7), or the input as a rosbag2 database (8), an MCAP file (9) or a ROS 1 bag (10): its
// every message read, and opened as a drive with its every scan read.
#include "fuzz_input.hpp"
#include "ndtkit/io/bag_drive.hpp"
#include "ndtkit/io/ros_messages.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  const fuzz::Split s = fuzz::split(data, size, 11);
  const std::span<const std::uint8_t> bytes(s.data, s.size);
  const io::RosEncoding enc = s.which < 4 ? io::RosEncoding::cdr : io::RosEncoding::ros1;
  fuzz::refuse_or_read([&] {
    switch (s.which >= 8 ? s.which - 4 : s.which % 4) {
      case 0: {
        const io::RosCloud c = io::decode_point_cloud2(bytes, enc, "fuzz");
        c.cloud.check_consistent();
        break;
      }
      case 1:
        (void)io::decode_nav_sat_fix(bytes, enc, "fuzz");
        break;
      case 2:
        (void)io::decode_imu(bytes, enc, "fuzz");
        break;
      case 3:
        (void)io::decode_velodyne_scan(bytes, enc, "fuzz");
        break;
      default: {
        static const auto in = fuzz::input_path("in.db3");
        const io::BagDrive drive(io::open_rosbag2(fuzz::write_input(in, s.data, s.size)));
        (void)drive.summary();
        for (std::size_t i = 0; i < drive.size(); ++i)
          fuzz::refuse_or_read([&] { (void)drive.scan(i); });
      }
    }
  });
  return 0;
}
