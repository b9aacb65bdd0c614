// SPDX-License-Identifier: BSD-3-Clause
// Recordings: CDR messages of any point layout, rosbag2 sqlite3 files written by rosbag2 itself,
// by the Python rosbags library and by nebula's recorder, and nebula's decoded reference cloud.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <unordered_map>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/bag.hpp"
#include "ndtkit/io/bag_drive.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/io/ros_messages.hpp"
#include "ndtkit/io/velodyne.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::io;
using ndtkit::test::error_of;
namespace fs = std::filesystem;

namespace {

/// A little-endian CDR writer for the tests' messages.
struct Cdr {
  std::vector<std::uint8_t> b = {0, 1, 0, 0};
  template <typename T>
  void put(T v) {
    while ((b.size() - 4) % sizeof(T)) b.push_back(0);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof(T));
  }
  void str(const std::string& s) {
    put<std::uint32_t>(std::uint32_t(s.size() + 1));
    b.insert(b.end(), s.begin(), s.end());
    b.push_back(0);
  }
};

/// A PointCloud2 of 3 points: x y z FLOAT64, intensity UINT8, t UINT32 (ns, Ouster's layout).
std::vector<std::uint8_t> cloud_message() {
  Cdr m;
  m.put<std::int32_t>(100), m.put<std::uint32_t>(500'000'000), m.str("os_lidar");
  m.put<std::uint32_t>(1), m.put<std::uint32_t>(3);  // height, width
  m.put<std::uint32_t>(5);
  const std::pair<const char*, std::pair<std::uint32_t, std::uint8_t>> fields[] = {
      {"x", {0, 8}}, {"y", {8, 8}}, {"z", {16, 8}}, {"intensity", {24, 2}}, {"t", {28, 6}}};
  for (const auto& [name, f] : fields)
    m.str(name), m.put(f.first), m.put(f.second), m.put<std::uint32_t>(1);
  m.put<std::uint8_t>(0), m.put<std::uint32_t>(32), m.put<std::uint32_t>(96);
  m.put<std::uint32_t>(96);
  for (int i = 0; i < 3; ++i) {
    std::uint8_t p[32] = {};
    const double xyz[3] = {1.0 + i, i == 1 ? 0.0 : -2.0, 0.5};
    std::memcpy(p, xyz, 24);
    p[24] = std::uint8_t(10 * i);
    const std::uint32_t t = 2'000'000u + 50'000'000u * i;  // 2 ms, 52 ms, 102 ms
    std::memcpy(p + 28, &t, 4);
    m.b.insert(m.b.end(), p, p + 32);
  }
  m.put<std::uint8_t>(1);
  return m.b;
}

}  // namespace

TEST(RosMessages, PointCloud2OfAnyLayoutAndTimesInTheirUnits) {
  const RosCloud c = decode_point_cloud2(cloud_message(), RosEncoding::cdr, "test");
  ASSERT_EQ(c.cloud.size(), 3u);
  EXPECT_EQ(c.header.frame_id, "os_lidar");
  EXPECT_EQ(c.cloud.xyz[2], Vec3f(3.0f, -2.0f, 0.5f));
  EXPECT_FLOAT_EQ(c.cloud.intensity[1], 10.0f);
  // The scan starts at its first point, 2 ms after the header stamp.
  EXPECT_EQ(c.stamp_ns, 100'502'000'000);
  EXPECT_FLOAT_EQ(c.cloud.time[2], 0.1f);
  // Every cut is refused naming the message, never read past the end.
  const auto full = cloud_message();
  for (std::size_t n = 0; n < full.size(); ++n) {
    const std::vector<std::uint8_t> cut(full.begin(), full.begin() + long(n));
    EXPECT_NE(error_of([&] {
                decode_point_cloud2(cut, RosEncoding::cdr, "topic /x message 3");
              }).find("topic /x message 3"),
              std::string::npos)
        << n;
  }
  auto bad = full;
  bad[1] = 0;  // big-endian CDR
  EXPECT_NE(
      error_of([&] { decode_point_cloud2(bad, RosEncoding::cdr, "m"); }).find("little-endian"),
      std::string::npos);
  EXPECT_EQ(ros_type("sensor_msgs/msg/PointCloud2"), RosType::point_cloud2);
  EXPECT_EQ(ros_type("sensor_msgs/NavSatFix"), RosType::nav_sat_fix);
}

TEST(Rosbag2, TopicsAndCountsOfRosbag2sOwnFiles) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag2_sqlite");
  {  // Humble's table layout, with metadata.yaml
    const auto bag = open_rosbag2(dir / "rosbag2_talker");
    std::map<std::string, std::size_t> n;
    for (const BagTopic& t : bag->topics()) n[t.name] = t.messages;
    EXPECT_EQ(n["/topic"], 10u);
    EXPECT_EQ(n["/rosout"], 10u);
    EXPECT_EQ(n["/parameter_events"], 0u);
    EXPECT_NE(error_of([&] { open_scan_source(dir / "rosbag2_talker"); }).find("no lidar topic"),
              std::string::npos);
  }
  {  // the old layout (topics and messages only)
    const auto bag = open_rosbag2(dir / "rosbag2_convert_a");
    std::map<std::string, std::size_t> n;
    for (const BagTopic& t : bag->topics()) n[t.name] = t.messages;
    EXPECT_EQ(n["a_empty"], 100u);
    EXPECT_EQ(n["b_basictypes"], 50u);
  }
  {  // split into three files, without metadata.yaml: all read, in time order
    const auto bag = open_rosbag2(dir / "rosbag2_multiple_files");
    ASSERT_EQ(bag->topics().size(), 1u);
    const auto refs = bag->messages(0);
    EXPECT_EQ(refs.size(), 1324u + 1324 + 529);
    for (std::size_t i = 1; i < refs.size(); ++i) ASSERT_LE(refs[i - 1].stamp_ns, refs[i].stamp_ns);
    EXPECT_FALSE(bag->read(refs.back()).empty());
  }
}

TEST(Rosbag2, SensorMessagesOfTheRosbagsLibrary) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag2_sqlite/synthetic_rosbags_rs");
  const BagDrive d(open_rosbag2(dir));
  ASSERT_EQ(d.size(), 2u);
  ReadReport rep;
  EXPECT_TRUE(d.scan(0, &rep).empty());  // its 3 points are all zeros: no returns
  EXPECT_EQ(rep.dropped_non_finite, 3u);
  ASSERT_TRUE(d.geodetic_origin());
  EXPECT_DOUBLE_EQ(d.geodetic_origin()->latitude_deg, 37.7749);
  EXPECT_DOUBLE_EQ(d.geodetic_origin()->longitude_deg, -122.4194);
  const auto fixes = d.gnss(GnssKind::online);
  ASSERT_EQ(fixes.size(), 2u);
  EXPECT_LT(fixes[1].position.norm(), 1e-6);  // the same place twice
  EXPECT_TRUE(d.gnss(GnssKind::ppk).empty());
  ASSERT_EQ(d.imu().size(), 2u);
  EXPECT_NE(error_of([&] {
              BagDrive(open_rosbag2(dir), {"/nothing", "", "", {}, {}, {}});
            }).find("no topic /nothing"),
            std::string::npos);
  // In another origin's frame (a map's): 0.001 deg north of the fixes, 111.0 m at 37.8 deg.
  BagDriveConfig at;
  at.geodetic_origin = Geodetic{37.7759, -122.4194, 0.0};
  const BagDrive moved(open_rosbag2(dir), at);
  EXPECT_EQ(moved.geodetic_origin(), at.geodetic_origin);
  const auto there = moved.gnss(GnssKind::online);
  ASSERT_EQ(there.size(), 2u);
  EXPECT_NEAR(there[0].position.y(), -111.0, 0.1);
  EXPECT_NEAR(there[0].position.x(), 0.0, 1e-6);
  const Eigen::Vector3d back = LocalEnu(*at.geodetic_origin).to_enu(*d.geodetic_origin());
  EXPECT_LT((there[0].position - back).norm(), 1e-6);
}

// nebula's VLP-16 packets (dual return) against the cloud nebula's decoder made of them.
TEST(Rosbag2, VelodynePacketsAgainstNebulasReferenceCloud) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag2_sqlite/nebula_velodyne_vlp16");
  const auto d = open_scan_source(dir / "1673400471837873222");
  ASSERT_EQ(d->size(), 4u);
  EXPECT_EQ(d->summary().sensor, "VLP-16");
  EXPECT_NEAR(1.0 / d->sweep_period_s(), 10.0, 0.05);
  const PointCloud ref =
      read_pcd(dir / "1673400472138016708.pcd");  // the sweep ending in message 4
  const PointCloud ours = d->scan(3);
  EXPECT_NEAR(double(ours.size()), double(ref.size()), 0.005 * double(ref.size()));
  EXPECT_TRUE(std::is_sorted(ours.time.begin(), ours.time.end()));
  std::size_t within_1cm = 0;
  double worst = 0;
  for (const Vec3f& p : ref.xyz) {
    double best = 1e9;
    for (const Vec3f& q : ours.xyz) best = std::min(best, double((p - q).squaredNorm()));
    within_1cm += best < 1e-4;
    worst = std::max(worst, std::sqrt(best));
  }
  EXPECT_GT(double(within_1cm) / double(ref.size()), 0.95);
  EXPECT_LT(worst, 0.05);
}

namespace {

/// For each point of `ref`, the distance to the nearest point of `ours`, capped at 0.2 m (a grid
/// of 0.2 m cells, the 27 around each point).
std::vector<double> nearest_distances(const PointCloud& ref, const PointCloud& ours) {
  const auto key = [](const Vec3f& p) {
    const Eigen::Vector3i c = (p / 0.2f).array().floor().cast<int>();
    return (std::int64_t(c.x()) * 73856093) ^ (std::int64_t(c.y()) * 19349663) ^
           (std::int64_t(c.z()) * 83492791);
  };
  std::unordered_map<std::int64_t, std::vector<Vec3f>> grid;
  for (const Vec3f& q : ours.xyz) grid[key(q)].push_back(q);
  std::vector<double> d;
  for (const Vec3f& p : ref.xyz) {
    double best = 0.04;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(key(p + 0.2f * Vec3f(float(dx), float(dy), float(dz))));
          if (it == grid.end()) continue;
          for (const Vec3f& q : it->second) best = std::min(best, double((p - q).squaredNorm()));
        }
    d.push_back(std::sqrt(best));
  }
  std::sort(d.begin(), d.end());
  return d;
}

}  // namespace

// nebula's VLP-32C packets (a sensor set to a forward view: each turn's packets cover 270-91
// degrees) against nebula's cloud of the first view. Sweeps cut behind the vehicle (scan phase
// 180 degrees). nebula keeps the points whose block azimuth is in 270-90 degrees; the lasers'
// azimuth offsets (up to 4.2 degrees) move points across that border, so both clouds are
// compared inside 275-85 degrees and 0.4-49.5 m. There the point counts agree to 0.1 %; the
// positions differ by up to 5 cm because nebula gives each of the 32 lasers its own 2.304 us
// slot of the firing (73.7 us, longer than the 55.3 us firing cycle), where ndtkit fires them
// in pairs (the VLP-32C manual's timing, as the ROS velodyne driver does): nebula's azimuths
// are up to 0.12 degrees larger for the last lasers.
TEST(Rosbag2, NebulaVlp32cPacketsMatchNebulasCloud) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag2_sqlite/nebula_velodyne_vlp32c");
  DriveOptions o;
  o.velodyne.calibration = dir / "VLP32.yaml";
  o.velodyne.scan_phase_deg = 180;
  const auto d = open_scan_source(dir / "1713492677464078412", o);
  EXPECT_EQ(d->summary().sensor, "VLP-32C");
  ASSERT_EQ(d->size(), 5u);  // each turn's view; the last message's last blocks start a sixth
  const PointCloud all = d->scan(0);
  EXPECT_TRUE(std::is_sorted(all.time.begin(), all.time.end()));
  const auto inside = [](const PointCloud& c) {
    std::vector<std::uint8_t> keep(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Vec3f& p = c.xyz[i];
      const double az = std::fmod(std::atan2(-p.y(), p.x()) * 180 / M_PI + 360.0, 360.0);
      keep[i] = (az >= 275 || az <= 85) && p.norm() <= 49.5;
    }
    return select(c, keep);
  };
  const PointCloud ours = inside(all);
  const PointCloud ref = inside(read_pcd(dir / "1713492677464078412.pcd"));
  EXPECT_NEAR(double(ours.size()), double(ref.size()), 0.001 * double(ref.size()));
  const std::vector<double> nn = nearest_distances(ref, ours);
  const auto share_within = [&](double m) {
    return double(std::upper_bound(nn.begin(), nn.end(), m) - nn.begin()) / double(nn.size());
  };
  EXPECT_GT(share_within(0.01), 0.8);  // measured: 82.8 %
  EXPECT_LT(nn[nn.size() * 99 / 100], 0.03);
  EXPECT_LT(nn.back(), 0.05);
}

// nebula's VLS-128 packets against nebula's cloud of the first whole turn. The point counts
// agree to 1 %. The four banks of a firing sequence share one azimuth and fire their lasers 8 at
// a time over its 53.3 us; ndtkit turns each group of 8 by its firing time, as the ROS velodyne
// driver does. nebula turns only the fourth bank's (it interpolates from each block to the next,
// which in the first three banks holds the same azimuth): for lasers 0-7 (fired first) and
// 96-127 both agree; for lasers 8-95 nebula's azimuths trail by 0.0104 degrees a group.
TEST(Rosbag2, NebulaVls128PacketsMatchNebulasCloud) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag2_sqlite/nebula_velodyne_vls128");
  DriveOptions o;
  o.velodyne.calibration = dir / "VLS128.yaml";
  o.velodyne.min_range_m = 0.3;  // nebula's test settings
  o.velodyne.max_range_m = 300;
  const auto d = open_scan_source(dir / "1614315746471294674", o);
  EXPECT_EQ(d->summary().sensor, "VLS-128");
  ASSERT_EQ(d->size(), 3u);
  const PointCloud ours = d->scan(0);
  EXPECT_TRUE(std::is_sorted(ours.time.begin(), ours.time.end()));
  const PointCloud ref = read_pcd(dir / "1585897255376374245.pcd");
  EXPECT_NEAR(double(ours.size()), double(ref.size()), 0.01 * double(ref.size()));
  // Each of nebula's points' laser, by its elevation.
  const VelodyneCalibration cal =
      read_velodyne_calibration(dir / "VLS128.yaml", VelodyneModel::vls128);
  std::vector<std::uint8_t> agreeing(ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const double e = std::asin(ref.xyz[i].z() / ref.xyz[i].norm());
    std::size_t best = 0;
    for (std::size_t l = 1; l < cal.lasers.size(); ++l)
      if (std::abs(cal.lasers[l].elevation_rad - e) < std::abs(cal.lasers[best].elevation_rad - e))
        best = l;
    agreeing[i] = best < 8 || best >= 96;
  }
  const PointCloud same = select(ref, agreeing);
  const std::vector<double> nn = nearest_distances(same, ours);
  const double within = double(std::upper_bound(nn.begin(), nn.end(), 0.01) - nn.begin());
  EXPECT_GT(within / double(nn.size()), 0.7);  // measured: 73.1 %
  EXPECT_LT(nn[nn.size() / 2], 0.005);         // measured: see docs/drives.md
  EXPECT_GT(same.size(), ref.size() / 4);
}

TEST(Rosbag2, DamagedDatabasesAreRefusedNamingTheFile) {
  NDTKIT_REQUIRE_DATA(
      src,
      "formats/rosbag2_sqlite/nebula_velodyne_vlp16/1673400471837873222/1673400471837873222_0.db3");
  const std::vector<std::uint8_t> bytes = read_file_bytes(src);
  const test::TempDir d("bag_damage");
  for (const std::size_t cut :
       {std::size_t{0}, std::size_t{100}, std::size_t{4096}, bytes.size() / 2, bytes.size() - 1}) {
    write_file_atomic(d / "cut.db3", std::span<const std::uint8_t>(bytes.data(), cut));
    try {
      const auto drive = open_scan_source(d / "cut.db3");
      for (std::size_t i = 0; i < drive->size(); ++i) (void)drive->scan(i);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut.db3"), std::string::npos) << e.what();
    }
  }
}

TEST(RosMessages, PointCloud2WrittenAndReadInBothSerializations) {
  PointCloud c;
  for (int i = 0; i < 50; ++i) {
    c.xyz.emplace_back(0.1f * i, -3.0f + i, 0.25f);
    c.intensity.push_back(float(i % 7));
    c.ring.push_back(std::uint16_t(i % 16));
    c.time.push_back(0.002f * float(i));
  }
  for (const RosEncoding enc : {RosEncoding::cdr, RosEncoding::ros1}) {
    const RosCloud r = decode_point_cloud2(
        encode_point_cloud2(c, 1'600'000'000'123'456'789, "velodyne", enc), enc, "m");
    EXPECT_EQ(r.header.frame_id, "velodyne");
    EXPECT_EQ(r.stamp_ns, 1'600'000'000'123'456'789);
    EXPECT_EQ(r.cloud.xyz, c.xyz);
    EXPECT_EQ(r.cloud.intensity, c.intensity);
    EXPECT_EQ(r.cloud.ring, c.ring);
    EXPECT_EQ(r.cloud.time, c.time);
  }
}

namespace {

/// Every message of every topic of `bag`, by topic name, in order.
std::map<std::string, std::vector<std::vector<std::uint8_t>>> all_messages(const BagReader& bag) {
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> out;
  for (std::size_t t = 0; t < bag.topics().size(); ++t)
    for (const BagMessageRef& m : bag.messages(t)) out[bag.topics()[t].name].push_back(bag.read(m));
  return out;
}

}  // namespace

// rosbag2's MCAP files against its sqlite3 files of the same recordings: the same messages.
TEST(Mcap, TheSameMessagesAsTheSqliteRecording) {
  NDTKIT_REQUIRE_DATA(dir, "formats");
  // rosbag2's own conversions hold the same bytes; the rosbags library wrote its made-up
  // messages twice, with other stamps: the same topics and counts.
  for (const char* rec : {"rosbag2_talker", "rosbag2_multiple_files", "synthetic_rosbags_rs"}) {
    SCOPED_TRACE(rec);
    const auto mcap = open_rosbag2(dir / "mcap" / rec),
               db = open_rosbag2(dir / "rosbag2_sqlite" / rec);
    EXPECT_NE(mcap->kind().find("indexed from the summary"), std::string::npos);
    const auto a = all_messages(*mcap), b = all_messages(*db);
    EXPECT_EQ(a.size(), b.size());
    for (const auto& [topic, msgs] : b) {
      ASSERT_TRUE(a.count(topic)) << topic;
      if (std::string(rec) == "synthetic_rosbags_rs")
        EXPECT_EQ(a.at(topic).size(), msgs.size()) << topic;
      else
        EXPECT_EQ(a.at(topic), msgs) << topic;
    }
  }
  const auto talker = all_messages(*open_rosbag2(dir / "mcap/rosbag2_talker/talker.mcap"));
  EXPECT_EQ(talker.at("/topic").size(), 10u);
  const auto split = open_rosbag2(dir / "mcap/rosbag2_multiple_files");
  EXPECT_EQ(split->topics().at(0).messages, 1324u + 1324 + 529);
  const BagDrive d(open_rosbag2(dir / "mcap/synthetic_rosbags_rs"));
  ASSERT_TRUE(d.geodetic_origin());
  EXPECT_DOUBLE_EQ(d.geodetic_origin()->latitude_deg, 37.7749);
  EXPECT_EQ(d.size(), 2u);
}

// Without its summary the file is scanned record by record, to the same messages; cut or with
// bytes flipped, it is read up to the damage, which is named.
TEST(Mcap, ScannedWithoutSummaryAndReadUpToDamage) {
  NDTKIT_REQUIRE_DATA(src, "formats/mcap/rosbag2_libmcap/topics_and_services.mcap");
  const std::vector<std::uint8_t> bytes = read_file_bytes(src);
  std::uint64_t summary_start;  // the footer's first field
  std::memcpy(&summary_start, bytes.data() + bytes.size() - 8 - 20, 8);
  ASSERT_GT(summary_start, 8u);
  const test::TempDir d("mcap_damage");
  write_file_atomic(d / "no_summary.mcap",
                    std::span<const std::uint8_t>(bytes.data(), summary_start));
  const auto scanned = open_mcap({d / "no_summary.mcap"}, "x");
  EXPECT_NE(scanned->kind().find("indexed from the records"), std::string::npos);
  EXPECT_TRUE(scanned->warnings().empty());
  EXPECT_EQ(all_messages(*scanned), all_messages(*open_mcap({src}, "y")));
  std::set<std::size_t> boundaries;  // a cut between records leaves a shorter whole file
  for (std::size_t at = 8; at + 9 <= bytes.size();) {
    boundaries.insert(at);
    std::uint64_t len;
    std::memcpy(&len, bytes.data() + at + 1, 8);
    at += 9 + len;
  }
  for (std::size_t cut = 9; cut < bytes.size(); cut += 997) {
    write_file_atomic(d / "cut.mcap", std::span<const std::uint8_t>(bytes.data(), cut));
    try {
      const auto bag = open_mcap({d / "cut.mcap"}, "cut");
      if (cut < summary_start && !boundaries.count(cut)) {
        ASSERT_EQ(bag->warnings().size(), 1u) << cut;
        EXPECT_NE(bag->warnings()[0].find("cut.mcap: read up to damage at offset"),
                  std::string::npos);
      }
      (void)all_messages(*bag);
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("cut.mcap"), std::string::npos) << e.what();
    }
  }
  std::mt19937 rng(3);
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<std::uint8_t> b = bytes;
    for (int k = 0; k < 4; ++k) b[8 + rng() % (b.size() - 8)] ^= std::uint8_t(1 + rng() % 255);
    write_file_atomic(d / "flip.mcap", b);
    try {
      (void)all_messages(*open_mcap({d / "flip.mcap"}, "flip"));
    } catch (const Error&) {
    }
  }
}

// ROS 1 bags written by rosbag (and rosbag.js's fixtures): every compression, unsorted chunks,
// several connections per topic, an empty bag.
TEST(Rosbag1, TopicsCountsAndCompressions) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag1");
  const auto plain = open_rosbag1(dir / "rosbagjs_example.bag");
  std::size_t total = 0;
  for (const BagTopic& t : plain->topics()) total += t.messages;
  EXPECT_EQ(plain->topics().size(), 9u);  // 12 connections on 9 topics (parsed by hand here)
  EXPECT_EQ(total, 8647u);
  const auto messages = all_messages(*plain);
  EXPECT_EQ(all_messages(*open_rosbag1(dir / "rosbagjs_example-bz2.bag")), messages);
  EXPECT_EQ(all_messages(*open_rosbag1(dir / "rosbagjs_example-lz4.bag")), messages);
  const auto unsorted = open_rosbag1(dir / "rosbagjs_example-unsorted-chunks.bag");
  const auto refs = unsorted->messages(0);
  ASSERT_EQ(refs.size(), 3u);
  EXPECT_LT(refs[0].stamp_ns, refs[1].stamp_ns);
  EXPECT_LT(refs[1].stamp_ns, refs[2].stamp_ns);
  EXPECT_TRUE(open_rosbag1(dir / "rosbagjs_no-messages.bag")->topics().empty());
  const auto ouster = open_rosbag1(dir / "ouster_512x10_raw.bag");
  std::map<std::string, std::size_t> n;
  for (const BagTopic& t : ouster->topics()) n[t.name] = t.messages;
  EXPECT_EQ(n["/os_node0/lidar_packets"], 32u);
  EXPECT_EQ(n["/os_node0/imu_packets"], 10u);
  // ouster_ros/PacketMsg (uint8[] buf): a 4-byte length, then one 8448-byte lidar packet.
  EXPECT_EQ(ouster->read(ouster->messages(1).at(0)).size(), 4u + 8448);
  // The packets are a drive (tests/io/test_ouster.cpp); a topic the recording lacks is named.
  EXPECT_NE(error_of([&] {
              DriveOptions o;
              o.lidar_topic = "/os_node0/points";
              open_scan_source(dir / "ouster_512x10_raw.bag", o);
            }).find("no topic /os_node0/points; it holds"),
            std::string::npos);
}

// A bag cut short has no index, which librosbag needs: its records are read up to the cut, the
// damage named with its offset; every message read is one of the whole bag's, byte for byte.
TEST(Rosbag1, CutBagsAreReadUpToTheDamage) {
  NDTKIT_REQUIRE_DATA(dir, "formats/rosbag1");
  const test::TempDir d("bag1_damage");
  for (const char* name : {"rosbagjs_example.bag", "rosbagjs_example-lz4.bag"}) {
    SCOPED_TRACE(name);
    const std::vector<std::uint8_t> bytes = read_file_bytes(dir / name);
    const auto whole = open_rosbag1(dir / name);
    std::set<std::pair<std::int64_t, std::vector<std::uint8_t>>> known;
    for (std::size_t t = 0; t < whole->topics().size(); ++t)
      for (const BagMessageRef& m : whole->messages(t)) known.insert({m.stamp_ns, whole->read(m)});
    std::size_t last = 0, partial = 0;
    for (std::size_t cut = 13; cut < bytes.size(); cut += 1 + cut / 3) {
      write_file_atomic(d / "cut.bag", std::span<const std::uint8_t>(bytes.data(), cut));
      try {
        const auto bag = open_rosbag1(d / "cut.bag");
        ASSERT_FALSE(bag->warnings().empty());
        EXPECT_NE(bag->warnings()[0].find("cut.bag: read without its index"), std::string::npos);
        std::size_t n = 0;
        for (std::size_t t = 0; t < bag->topics().size(); ++t)
          for (const BagMessageRef& m : bag->messages(t)) {
            EXPECT_TRUE(known.count({m.stamp_ns, bag->read(m)})) << cut;
            ++n;
          }
        EXPECT_GE(n, last) << cut;  // a longer prefix never holds fewer messages
        last = n;
        partial += n > 0 && n < known.size();
      } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("cut.bag"), std::string::npos) << e.what();
      }
    }
    // Uncompressed: the one chunk's records up to the cut; lz4: the chunk whole or nothing.
    EXPECT_EQ(partial > 0, std::string(name) == "rosbagjs_example.bag");
  }
}

// tf2_msgs/TFMessage in both serializations: rosbag.js's turtlesim session (ROS 1: /tf_static
// holds turtle1 -> carrot 1 m ahead; /tf the turtles on the plane) and the rosbags library's
// synthetic CDR message (test_frame -> child_frame at 1, 2, 3).
TEST(RosMessages, TfMessagesOfRealRecordings) {
  NDTKIT_REQUIRE_DATA(ros1, "formats/rosbag1/rosbagjs_example.bag");
  NDTKIT_REQUIRE_DATA(cdr, "formats/rosbag2_sqlite/synthetic_rosbags_rs");
  const auto all = [](const BagReader& bag, const std::string& topic) {
    std::vector<FrameTransform> out;
    for (std::size_t t = 0; t < bag.topics().size(); ++t)
      if (bag.topics()[t].name == topic)
        for (const BagMessageRef& m : bag.messages(t))
          for (const FrameTransform& f :
               decode_tf_message(bag.read(m), bag.topics()[t].encoding, topic))
            out.push_back(f);
    return out;
  };
  const auto bag1 = open_rosbag1(ros1);
  const std::vector<FrameTransform> st = all(*bag1, "/tf_static");
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].parent, "turtle1");
  EXPECT_EQ(st[0].child, "carrot");
  EXPECT_TRUE(st[0].T_parent_child.isApprox(Eigen::Isometry3d(Eigen::Translation3d(1, 0, 0))));
  const std::vector<FrameTransform> tf = all(*bag1, "/tf");
  EXPECT_EQ(tf.size(), 2688u);
  for (const FrameTransform& f : tf) {
    EXPECT_EQ(f.parent, "world");
    EXPECT_NEAR(f.T_parent_child.translation().z(), 0.0, 1e-9);
  }
  const std::vector<FrameTransform> c = all(*open_rosbag2(cdr), "/test/tf2_msgs/tf_message");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].parent, "test_frame");
  EXPECT_EQ(c[0].child, "child_frame");
  EXPECT_TRUE(c[0].T_parent_child.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
}

// A lidar and an IMU on one vehicle: the IMU's axes in the lidar's through the vehicle frame.
TEST(TfTree, TransformsBetweenFramesOfOneTree) {
  TfTree tree;
  const Eigen::Isometry3d T_base_lidar =
      Eigen::Translation3d(1.2, 0, 1.8) * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d T_base_imu =
      Eigen::Translation3d(0.3, 0.1, 0.5) * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX());
  tree.add({"base_link", "lidar", T_base_lidar});
  tree.add({"base_link", "imu", T_base_imu});
  tree.add({"map", "other", Eigen::Isometry3d::Identity()});
  const auto T = tree.transform("lidar", "imu");
  ASSERT_TRUE(T);
  EXPECT_TRUE(T->isApprox(T_base_lidar.inverse() * T_base_imu));
  EXPECT_EQ(tree.root_of("lidar").first, "base_link");
  EXPECT_FALSE(tree.transform("lidar", "other"));                   // another tree
  EXPECT_FALSE(tree.transform("lidar", "camera"));                  // a frame it lacks
  tree.add({"lidar", "base_link", Eigen::Isometry3d::Identity()});  // a loop: no hang
  EXPECT_NO_THROW((void)tree.root_of("imu"));
}

// librosbag allocates what a record's header says before checking it against the file: a
// damaged index is found first and the bag read record by record instead.
TEST(Rosbag1, ADamagedIndexIsNotGivenToLibrosbag) {
  NDTKIT_REQUIRE_DATA(src, "formats/rosbag1/rosbagjs_example-lz4.bag");
  std::vector<std::uint8_t> bytes = read_file_bytes(src);
  const std::string key = "index_pos=";
  const auto at = std::search(bytes.begin(), bytes.end(), key.begin(), key.end());
  ASSERT_NE(at, bytes.end());
  std::uint64_t index = 0;
  std::memcpy(&index, &*(at + long(key.size())), 8);
  ASSERT_LT(index + 4, bytes.size());
  const std::uint32_t huge = 0xfffffff0u;  // the first connection record's header length
  std::memcpy(bytes.data() + index, &huge, 4);
  const test::TempDir d("bag1_index");
  write_file_atomic(d / "damaged.bag", bytes);
  const auto bag = open_rosbag1(d / "damaged.bag");
  ASSERT_FALSE(bag->warnings().empty());
  EXPECT_NE(bag->warnings()[0].find("its index is damaged: index: offset"), std::string::npos)
      << bag->warnings()[0];
  std::size_t n = 0;
  for (std::size_t t = 0; t < bag->topics().size(); ++t) n += bag->messages(t).size();
  EXPECT_EQ(n, 8647u);  // the chunk before the index is whole
}
