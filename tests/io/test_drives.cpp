// SPDX-License-Identifier: BSD-3-Clause
// Drives by path: Velodyne packets and captures (the real samples in shared/data/formats), scan
// folders, text clouds, the KITTI-layout writer and the detection of a drive's kind.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/kitti_writer.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/io/scan_folder.hpp"
#include "ndtkit/io/velodyne.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::io;
using ndtkit::test::error_of;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// A data packet: block b at azimuth az0 + b * step (centidegrees), every channel at `range_raw`
/// (2 mm units) except channel 5 of block 0 (no return).
std::vector<std::uint8_t> packet(std::uint16_t az0, int step, std::uint16_t range_raw,
                                 std::uint8_t mode, std::uint8_t product, std::uint32_t t_us) {
  std::vector<std::uint8_t> p(kVelodynePacketBytes, 0);
  for (int b = 0; b < 12; ++b) {
    std::uint8_t* blk = p.data() + 100 * b;
    blk[0] = 0xFF, blk[1] = 0xEE;
    const int az = (az0 + b * step) % 36000;
    blk[2] = az & 0xFF, blk[3] = az >> 8;
    for (int ch = 0; ch < 32; ++ch) {
      const std::uint16_t r = (b == 0 && ch == 5) ? 0 : range_raw;
      blk[4 + 3 * ch] = r & 0xFF, blk[5 + 3 * ch] = r >> 8, blk[6 + 3 * ch] = std::uint8_t(ch);
    }
  }
  for (int k = 0; k < 4; ++k) p[1200 + k] = (t_us >> (8 * k)) & 0xFF;
  p[1204] = mode, p[1205] = product;
  return p;
}

void write_bytes(const fs::path& path, const std::vector<std::uint8_t>& b) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

/// Every scan of `d` read (the reader may refuse with an ndtkit error, never anything else).
std::size_t read_all(const ScanSource& d) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    try {
      n += d.scan(i).size();
    } catch (const Error&) {
    }
  }
  return n;
}

}  // namespace

TEST(Velodyne, PacketPointsFollowTheLaserTable) {
  const VelodyneCalibration cal = velodyne_calibration(VelodyneModel::vlp16);
  const auto p = packet(9000, 40, 5000, 0x37, 0x22, 1000);  // 90 deg, 10 m
  PointCloud c;
  const std::size_t n =
      decode_velodyne_blocks(p, cal, VelodyneReturnMode::strongest, 0, 12, 9480, 1.0, 1.0, c);
  ASSERT_EQ(n, 12u * 32 - 1);
  c.check_consistent();
  // Block 0, channel 0: laser 0 (-15 deg), azimuth 90 deg: straight right (y = -r cos(el)).
  EXPECT_NEAR(c.xyz[0].norm(), 10.0, 1e-4);
  EXPECT_NEAR(c.xyz[0].x(), 0.0, 1e-4);
  EXPECT_NEAR(c.xyz[0].y(), -10.0 * std::cos(15 * kDeg), 1e-4);
  EXPECT_NEAR(c.xyz[0].z(), -10.0 * std::sin(15 * kDeg), 1e-4);
  EXPECT_EQ(c.ring[0], 0);  // the lowest beam
  EXPECT_EQ(c.ring[1], 8);  // laser 1 (+1 deg) is the ninth from below
  EXPECT_FLOAT_EQ(c.time[0], 0.0f);
  // Channel 16 of block 0 (index 15 here: channel 5 had no return) is the second firing.
  EXPECT_NEAR(c.time[15], 55.296e-6, 1e-9);
  // Its azimuth is half way to the next block's (0.2 deg of 0.4).
  EXPECT_NEAR(std::atan2(-c.xyz[15].y(), c.xyz[15].x()) / kDeg, 90.2, 1e-3);
  EXPECT_TRUE(std::is_sorted(c.time.begin(), c.time.end()));
  EXPECT_NEAR(c.time.back(), 11 * 110.592e-6 + 55.296e-6 + 15 * 2.304e-6, 1e-9);
}

TEST(Velodyne, DualReturnDropsRepeatsAndSharesFiringTimes) {
  const VelodyneCalibration cal = velodyne_calibration(VelodyneModel::hdl32e);
  auto p = packet(0, 0, 4000, 0x39, 0x21, 0);
  for (int b = 0; b < 12; b += 2)  // pairs at one azimuth: blocks 2k+1 repeat 2k except channel 7
    for (int ch = 0; ch < 32; ++ch)
      p[100 * (b + 1) + 2] = p[100 * b + 2], p[100 * (b + 1) + 3] = p[100 * b + 3];
  for (int b = 0; b < 12; ++b) {
    const int az = 20 * (b / 2);
    p[100 * b + 2] = az & 0xFF, p[100 * b + 3] = az >> 8;
    if (b % 2) p[100 * b + 4 + 3 * 7] = 0x10;  // a different second return on channel 7
  }
  PointCloud c;
  decode_velodyne_blocks(p, cal, VelodyneReturnMode::dual, 0, 12, std::nullopt, 0.0, 0.0, c);
  EXPECT_EQ(c.size(),
            6u * 32 - 1 + 7);  // six firings; block 0 has no return on channel 5, block 1 does
  EXPECT_TRUE(std::is_sorted(c.time.begin(), c.time.end()));
  EXPECT_NEAR(c.time.back(), 5 * 46.08e-6 + 31 * 1.152e-6, 1e-9);
}

TEST(Velodyne, ModelFromIdAndPacketSpacing) {
  using M = VelodyneReturnMode;
  EXPECT_EQ(detect_velodyne_model(0x22, 0, M::strongest), VelodyneModel::vlp16);
  EXPECT_EQ(detect_velodyne_model(0x21, 553, M::strongest), VelodyneModel::hdl32e);
  EXPECT_EQ(detect_velodyne_model(0x21, 1327, M::strongest), VelodyneModel::vlp16);
  EXPECT_EQ(detect_velodyne_model(0x21, 664, M::dual), VelodyneModel::vlp16);
  EXPECT_EQ(detect_velodyne_model(0x21, 276, M::dual), VelodyneModel::hdl32e);
  EXPECT_EQ(detect_velodyne_model(0x28, 663, M::strongest), VelodyneModel::vlp32c);
  EXPECT_EQ(detect_velodyne_model(0xa1, 0, M::strongest), VelodyneModel::vls128);
  EXPECT_FALSE(detect_velodyne_model(0xa0, 0, M::strongest));  // an id of no decoded model
  EXPECT_NEAR(velodyne_packet_period_s(VelodyneModel::vlp16, M::strongest), 1327.104e-6, 1e-12);
  EXPECT_EQ(parse_velodyne_model("VLP-16"), VelodyneModel::vlp16);
  EXPECT_NE(
      error_of([] { parse_velodyne_model("hdl64e"); }).find("VLP-16, HDL-32E, VLP-32C and VLS-128"),
      std::string::npos);
  EXPECT_FALSE(parse_velodyne_header(std::vector<std::uint8_t>(1206, 0)));
}

TEST(Velodyne, CalibrationYamlOfTheRosDriver) {
  NDTKIT_REQUIRE_DATA(yaml, "formats/rosbag2_sqlite/nebula_velodyne_vlp16/VLP16.yaml");
  const VelodyneCalibration file = read_velodyne_calibration(yaml, VelodyneModel::vlp16);
  const VelodyneCalibration table = velodyne_calibration(VelodyneModel::vlp16);
  for (std::size_t i = 0; i < 16; ++i) {
    EXPECT_NEAR(file.lasers[i].elevation_rad, table.lasers[i].elevation_rad, 1e-12);
    EXPECT_EQ(file.lasers[i].ring, table.lasers[i].ring);
  }
  EXPECT_NE(
      error_of([&] { read_velodyne_calibration(yaml, VelodyneModel::hdl32e); }).find("16 lasers"),
      std::string::npos);
}

// The real captures against what their SOURCE.txt states.
TEST(VelodynePcap, RealCapturesHoldTheirSweeps) {
  NDTKIT_REQUIRE_DATA(dir, "formats/velodyne_pcap");
  struct Want {
    const char* file;
    VelodyneModel model;
    std::size_t data, position, scans;
    double rate_hz;
  };
  for (const Want& w :
       {Want{"vlp-16-test-90deg-1-50-frames.pcap", VelodyneModel::vlp16, 1902, 367, 50, 20.0},
        Want{"hdl32_example.pcap", VelodyneModel::hdl32e, 876, 100, 5, 11.7},
        Want{"velodyne_example.pcap", VelodyneModel::vlp16, 84, 0, 0, 0}}) {
    SCOPED_TRACE(w.file);
    const auto d = open_scan_source(dir / w.file);
    const auto* pcap = dynamic_cast<const VelodynePcap*>(d.get());
    ASSERT_TRUE(pcap);
    EXPECT_EQ(pcap->capture().model, w.model);
    EXPECT_EQ(pcap->capture().data_packets, w.data);
    EXPECT_EQ(pcap->capture().position_packets, w.position);
    EXPECT_EQ(pcap->capture().malformed_packets, 0u);
    EXPECT_TRUE(pcap->capture().damage.empty());
    ASSERT_EQ(d->size(), w.scans);
    if (w.scans == 0) continue;
    EXPECT_NEAR(1.0 / d->sweep_period_s(), w.rate_hz, 0.1);
    for (std::size_t i = 0; i < d->size(); ++i) {
      const PointCloud c = d->scan(i);
      c.check_consistent();
      ASSERT_TRUE(c.has_time() && c.has_ring());
      EXPECT_TRUE(std::is_sorted(c.time.begin(), c.time.end())) << "scan " << i;
      EXPECT_GE(c.time.front(), 0.0f);
      EXPECT_LT(c.time.back(), 1.02 * d->sweep_period_s());
      EXPECT_GT(c.size(), w.model == VelodyneModel::vlp16 ? 13000u : 43000u);
      if (i > 0) {
        EXPECT_NEAR(d->stamp(i) - d->stamp(i - 1), d->sweep_period_s(), 2e-3);
      }
    }
  }
}

// Cut at many bytes and with bytes flipped: read up to the damage, which is named.
TEST(VelodynePcap, DamageIsReadUpToAndNamed) {
  NDTKIT_REQUIRE_DATA(src, "formats/velodyne_pcap/hdl32_example.pcap");
  const std::vector<std::uint8_t> bytes = read_file_bytes(src);
  const test::TempDir d("pcap_damage");
  std::mt19937 rng(7);
  std::size_t scans = 0, damaged = 0;  // a longer prefix never holds fewer scans
  for (std::size_t cut = 0; cut < bytes.size(); cut += 1 + rng() % 20000) {
    const fs::path f = d / "cut.pcap";
    write_bytes(f, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + long(cut)));
    try {
      const VelodynePcap p(f);
      EXPECT_EQ(read_all(p) > 0, p.size() > 0);
      EXPECT_GE(p.size(), scans) << cut;
      scans = p.size();
      if (!p.capture().damage.empty()) {
        ++damaged;
        EXPECT_NE(p.summary().warnings.back().find("offset"), std::string::npos);
      }
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos);
    }
  }
  EXPECT_GE(scans, 4u);  // the last cuts keep all or all but the last of the 5 sweeps
  EXPECT_LE(scans, 5u);
  EXPECT_GT(damaged, 20u);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<std::uint8_t> b = bytes;
    for (int k = 0; k < 20; ++k) b[24 + rng() % (b.size() - 24)] ^= std::uint8_t(1 + rng() % 255);
    write_bytes(d / "flip.pcap", b);
    try {
      const VelodynePcap p(d / "flip.pcap");
      read_all(p);
    } catch (const Error&) {
    }
  }
}

TEST(VelodynePcap, ConvertedDriveReadsTheSame) {
  NDTKIT_REQUIRE_DATA(src, "formats/velodyne_pcap/hdl32_example.pcap");
  const test::TempDir d("pcap_convert");
  const auto pcap = open_scan_source(src);
  const KittiWriteReport r = write_kitti_drive(*pcap, d / "kitti");
  EXPECT_EQ(r.scans, 5u);
  const KittiSequence k(d / "kitti");
  ASSERT_EQ(k.size(), pcap->size());
  ASSERT_TRUE(k.has_point_times());
  for (std::size_t i = 0; i < k.size(); ++i) {
    const PointCloud a = pcap->scan(i), b = k.scan(i);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.xyz, b.xyz);
    EXPECT_EQ(a.time, b.time);
    EXPECT_DOUBLE_EQ(pcap->stamp(i), k.stamp(i));
  }
}

TEST(ScanFolder, NameOrderStampsAndChannels) {
  const test::TempDir d("scan_folder");
  PointCloud c;
  for (int i = 0; i < 10; ++i) {
    c.xyz.emplace_back(float(i), 1.0f, 2.0f);
    c.intensity.push_back(float(i));
    c.time.push_back(0.01f * float(i));
  }
  // Nanosecond stamps as names; 9 digits before 10 as numbers.
  for (const char* n : {"1673400472138016708", "1673400472238016708", "1673400472338016708"})
    write_pcd(d / (std::string(n) + ".pcd"), c);
  const ScanFolder f(d.path());
  ASSERT_EQ(f.size(), 3u);
  EXPECT_TRUE(f.has_point_times());
  EXPECT_NEAR(f.stamp(1) - f.stamp(0), 0.1, 1e-6);
  EXPECT_EQ(open_scan_source(d.path())->summary().kind, "scan folder");
  // Index names are no stamps; a times.txt is.
  const test::TempDir e("scan_folder_idx");
  for (const char* n : {"scan_2.xyz", "scan_10.xyz", "scan_1.xyz"})
    write_file_atomic(
        e / n, std::string("x,y,z,intensity,foo\n1,2,3,4,5\n# note\n") + n[5] + ",0,0,1,9\n");
  const ScanFolder g(e.path());
  EXPECT_EQ(g.scan_name(0), (e / "scan_1.xyz").string());
  EXPECT_EQ(g.scan_name(2), (e / "scan_10.xyz").string());
  EXPECT_FALSE(g.recorded_stamp(0));
  EXPECT_EQ(g.scan(2).size(), 2u);
  write_file_atomic(e / "times.txt", std::string("0.5\n0.6\n0.7\n"));
  EXPECT_DOUBLE_EQ(ScanFolder(e.path()).stamp(2), 0.7);
  write_file_atomic(e / "times.txt", std::string("0.5\n0.6\n"));
  EXPECT_NE(error_of([&] { ScanFolder x(e.path()); }).find("2 stamps for 3 scans"),
            std::string::npos);
  write_kitti_bin(e / "other.bin", c);
  EXPECT_NE(error_of([&] { ScanFolder x(e.path()); }).find("several kinds"), std::string::npos);
}

TEST(TextCloud, ColumnsHeaderAndErrorsNameTheLine) {
  const test::TempDir d("text_cloud");
  write_file_atomic(d / "a.csv", std::string("# x y z\n1 2 3\n4;5;6\nnan 1 1\n"));
  CloudReadReport rep;
  const PointCloud a = read_cloud(d / "a.csv", &rep);
  EXPECT_EQ(a.size(), 2u);
  EXPECT_EQ(rep.dropped_non_finite, 1u);
  write_file_atomic(d / "b.xyz", std::string("X Y Z T ring\n1 2 3 0.05 7\n"));
  const PointCloud b = read_cloud(d / "b.xyz");
  ASSERT_TRUE(b.has_time() && b.has_ring());
  EXPECT_FLOAT_EQ(b.time[0], 0.05f);
  EXPECT_EQ(b.ring[0], 7);
  write_file_atomic(d / "c.xyz", std::string("1 2 3 4\n1 2 3\n"));
  EXPECT_NE(error_of([&] { read_cloud(d / "c.xyz"); }).find("c.xyz:2"), std::string::npos);
  write_file_atomic(d / "e.xyz", std::string("a b c\n"));
  EXPECT_NE(error_of([&] { read_cloud(d / "e.xyz"); }).find("no x, y and z"), std::string::npos);
}

TEST(OpenDrive, KindFromTheContent) {
  const test::TempDir d("open_drive");
  write_file_atomic(d / "x.dat", std::string("#ROSBAG V2.0\n"));
  EXPECT_NE(error_of([&] { open_scan_source(d / "x.dat"); }).find("ROS 1 bag"), std::string::npos);
  write_file_atomic(d / "y.pcap", std::string("not a capture at all"));
  EXPECT_NE(error_of([&] { open_scan_source(d / "y.pcap"); }).find("not a drive"),
            std::string::npos);
  fs::create_directories(d / "bag");
  write_file_atomic(d / "bag" / "metadata.yaml",
                    std::string("rosbag2_bagfile_information:\n  storage_identifier: bogus\n"));
  EXPECT_NE(error_of([&] { open_scan_source(d / "bag"); }).find("storage 'bogus'"),
            std::string::npos);
  // A capture of packets for another port holds no sweep: named.
  std::vector<std::uint8_t> pcap = {0xd4, 0xc3, 0xb2, 0xa1, 2,    0,    4, 0, 0, 0, 0, 0,
                                    0,    0,    0,    0,    0xff, 0xff, 0, 0, 1, 0, 0, 0};
  write_bytes(d / "empty.pcap", pcap);
  EXPECT_NE(error_of([&] { open_scan_source(d / "empty.pcap"); }).find("no Velodyne data packet"),
            std::string::npos);
}
