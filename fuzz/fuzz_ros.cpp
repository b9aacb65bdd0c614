// SPDX-License-Identifier: BSD-3-Clause
// ROS messages and recordings (io/ros_messages.hpp, io/bag.hpp, io/bag_drive.hpp): the first
// byte picks PointCloud2, NavSatFix, Imu or VelodyneScan, in CDR (0-3) or the ROS 1
// serialization (4-7); the input as a rosbag2 database (8), an MCAP file (9) or a ROS 1 bag (10),
// its every message read and opened as a drive with its every scan read; a TFMessage, an Ouster
// PacketMsg or a String in CDR (11) or ROS 1 (12).
#include "fuzz_input.hpp"
#include "ndtkit/io/bag_drive.hpp"
#include "ndtkit/io/ros_messages.hpp"

namespace {

void read_recording(std::unique_ptr<ndtkit::io::BagReader> bag) {
  for (std::size_t t = 0; t < bag->topics().size(); ++t)
    for (const auto& m : bag->messages(t))
      ndtkit::fuzz::refuse_or_read([&] { (void)bag->read(m); });
  const ndtkit::io::BagDrive drive(std::move(bag));
  (void)drive.summary();
  for (std::size_t i = 0; i < drive.size(); ++i)
    ndtkit::fuzz::refuse_or_read([&] { (void)drive.scan(i); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  const fuzz::Split s = fuzz::split(data, size, 13);
  const std::span<const std::uint8_t> bytes(s.data, s.size);
  const io::RosEncoding enc =
      s.which < 4 || s.which == 11 ? io::RosEncoding::cdr : io::RosEncoding::ros1;
  static const auto db3 = fuzz::input_path("in.db3"), mcap = fuzz::input_path("in.mcap"),
                    bag = fuzz::input_path("in.bag");
  fuzz::refuse_or_read([&] {
    switch (s.which) {
      case 0:
      case 4: {
        const io::RosCloud c = io::decode_point_cloud2(bytes, enc, "fuzz");
        c.cloud.check_consistent();
        break;
      }
      case 1:
      case 5:
        (void)io::decode_nav_sat_fix(bytes, enc, "fuzz");
        break;
      case 2:
      case 6:
        (void)io::decode_imu(bytes, enc, "fuzz");
        break;
      case 3:
      case 7:
        (void)io::decode_velodyne_scan(bytes, enc, "fuzz");
        break;
      case 8:
        read_recording(io::open_rosbag2(fuzz::write_input(db3, s.data, s.size)));
        break;
      case 9:
        read_recording(io::open_rosbag2(fuzz::write_input(mcap, s.data, s.size)));
        break;
      case 10:
        read_recording(io::open_rosbag1(fuzz::write_input(bag, s.data, s.size)));
        break;
      default:
        fuzz::refuse_or_read([&] { (void)io::decode_tf_message(bytes, enc, "fuzz"); });
        fuzz::refuse_or_read([&] { (void)io::decode_packet_msg(bytes, enc, "fuzz"); });
        fuzz::refuse_or_read([&] { (void)io::decode_string(bytes, enc, "fuzz"); });
    }
  });
  return 0;
}
