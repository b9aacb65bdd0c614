// SPDX-License-Identifier: BSD-3-Clause
// Ouster captures and packets: the fields of ouster-sdk's own sample captures against the
// digests ouster-sdk wrote of them, the frames each holds, damage and broken metadata.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <openssl/evp.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/bag_drive.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/io/ouster_pcap.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::io;
using ndtkit::test::data_dir;
using ndtkit::test::error_of;
namespace fs = std::filesystem;

namespace {

template <typename T>
std::string md5(const std::vector<T>& v) {
  unsigned char d[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(v.data(), v.size() * sizeof(T), d, &n, EVP_md5(), nullptr);
  std::string hex;
  for (unsigned int i = 0; i < n; ++i) hex += fmt::format("{:02x}", d[i]);
  return hex;
}

/// ouster-sdk's digest of each field of a frame (its LidarScan's types: io/ouster.hpp).
std::map<std::string, std::string> digests(const OusterFrame& f) {
  std::map<std::string, std::string> d{{"FRAME_ID", std::to_string(f.frame_id)},
                                       {"TIMESTAMP", md5(f.timestamp_ns)},
                                       {"MEASUREMENT_ID", md5(f.measurement_id)},
                                       {"STATUS", md5(f.status)},
                                       {"RANGE", md5(f.range)},
                                       {"SIGNAL", md5(f.signal)},
                                       {"NEAR_IR", md5(f.near_ir)},
                                       {"REFLECTIVITY", md5(f.reflectivity)}};
  if (!f.range2.empty()) {
    d["RANGE2"] = md5(f.range2), d["SIGNAL2"] = md5(f.signal2);
    d["REFLECTIVITY2"] = md5(f.reflectivity2);
  }
  return d;
}

void write_bytes(const fs::path& path, const std::vector<std::uint8_t>& b) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

}  // namespace

// The two captures ouster-sdk ships digests for: every field of the frame, bit for bit.
TEST(OusterPcap, FieldsMatchOusterSdkDigests) {
  NDTKIT_REQUIRE_DATA(dir, "formats/ouster_pcap");
  for (const char* stem : {"OS-1-32-G_v2.1.1_1024x10", "OS-0-32-U1_v2.2.0_1024x10"}) {
    SCOPED_TRACE(stem);
    const OusterPcap pcap(dir / (std::string(stem) + ".pcap"));
    ASSERT_EQ(pcap.size(), 1u);
    const OusterFrame f = pcap.frame(0);
    EXPECT_EQ(f.valid_columns, 1024u);
    std::ifstream in(dir / (std::string(stem) + "_digest.json"));
    const nlohmann::json want = nlohmann::json::parse(in)["scans"][0];
    const auto got = digests(f);
    std::size_t compared = 0;
    for (const auto& [field, hash] : want.items()) {
      if (field == "ENCODER_COUNT") continue;  // ouster-sdk's own check leaves it out
      ASSERT_TRUE(got.count(field)) << field;
      EXPECT_EQ(got.at(field), hash.get<std::string>()) << field;
      ++compared;
    }
    EXPECT_EQ(compared, got.size());
  }
}

// Each capture's packets, frames and points against its SOURCE.txt; per-point times monotone.
TEST(OusterPcap, RealCapturesHoldTheirFrames) {
  NDTKIT_REQUIRE_DATA(dir, "formats/ouster_pcap");
  struct Want {
    const char* file;
    const char* product;
    OusterProfile profile;
    std::size_t lidar, imu, frames;
    int first_frame_id;
  };
  for (const Want& w :
       {Want{"OS-1-128_v2.3.0_1024x10_lb_n3.pcap", "OS-1-128", OusterProfile::rng15_rfl8_nir8, 192,
             30, 3, 1795},
        Want{"OS-0-32-U1_v2.2.0_1024x10.pcap", "OS-0-32-U1",
             OusterProfile::rng19_rfl8_sig16_nir16_dual, 64, 10, 1, 1453},
        Want{"OS-1-32-G_v2.1.1_1024x10.pcap", "OS-1-32-G", OusterProfile::legacy, 64, 0, 1, 638}}) {
    SCOPED_TRACE(w.file);
    const auto d = open_scan_source(dir / w.file, DriveOptions{});
    const auto* pcap = dynamic_cast<const OusterPcap*>(d.get());
    ASSERT_TRUE(pcap);
    EXPECT_EQ(pcap->metadata().product_line, w.product);
    EXPECT_EQ(pcap->metadata().profile, w.profile);
    EXPECT_EQ(pcap->capture().lidar_packets, w.lidar);
    EXPECT_EQ(pcap->capture().imu_packets, w.imu);
    EXPECT_EQ(pcap->capture().malformed_packets + pcap->capture().partial_frames, 0u);
    EXPECT_TRUE(pcap->capture().damage.empty());
    ASSERT_EQ(d->size(), w.frames);
    for (std::size_t i = 0; i < d->size(); ++i) {
      EXPECT_EQ(pcap->frame(i).frame_id, w.first_frame_id + int(i));
      const PointCloud c = d->scan(i);
      c.check_consistent();
      ASSERT_TRUE(c.has_time() && c.has_ring());
      EXPECT_TRUE(std::is_sorted(c.time.begin(), c.time.end()));
      // 1024 columns 97.6 us apart: the last fires 99.9 ms after the first.
      EXPECT_NEAR(c.time.back(), 1023 * 0.1 / 1024, 1e-3);
      const std::size_t pixels = 1024u * pcap->metadata().pixels_per_column;
      EXPECT_GT(c.size(), pixels / 2);
      EXPECT_LE(c.size(), pixels);
      if (i > 0) {
        EXPECT_NEAR(d->stamp(i) - d->stamp(i - 1), 0.1, 2e-3);
      }
    }
  }
}

// Cut at many bytes and with bytes flipped: read up to the damage, never a crash.
TEST(OusterPcap, DamageIsReadUpToAndNamed) {
  NDTKIT_REQUIRE_DATA(dir, "formats/ouster_pcap");
  const fs::path src = dir / "OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  const std::vector<std::uint8_t> bytes = read_file_bytes(src);
  const test::TempDir t("ouster_damage");
  fs::copy_file(dir / "OS-1-128_v2.3.0_1024x10.json", t / "OS-1-128_v2.3.0_1024x10.json");
  const fs::path f = t / "OS-1-128_v2.3.0_1024x10_cut.pcap";
  std::mt19937 rng(11);
  std::size_t frames = 0, damaged = 0;
  for (std::size_t cut = 24; cut < bytes.size(); cut += 1 + rng() % 60000) {
    write_bytes(f, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + long(cut)));
    try {
      const OusterPcap p(f);
      EXPECT_GE(p.size(), frames) << cut;  // a longer prefix never holds fewer frames
      frames = p.size();
      for (std::size_t i = 0; i < p.size(); ++i) p.scan(i).check_consistent();
      if (!p.capture().damage.empty()) {
        ++damaged;
        EXPECT_NE(p.summary().warnings.back().find("offset"), std::string::npos);
      }
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(damaged, 10u);
  std::vector<std::uint8_t> flipped = bytes;
  for (int k = 0; k < 2000; ++k) flipped[24 + rng() % (flipped.size() - 24)] ^= 0xFF;
  write_bytes(f, flipped);
  const std::string e = error_of([&] {
    const OusterPcap p(f);
    for (std::size_t i = 0; i < p.size(); ++i) p.scan(i).check_consistent();
  });
  EXPECT_TRUE(e.empty() || e.find(f.string()) != std::string::npos) << e;
}

// Broken or foreign metadata is named: the file, and the key or the size that is wrong.
TEST(OusterMetadata, ErrorsNameTheFileAndTheKey) {
  NDTKIT_REQUIRE_DATA(src, "formats/ouster_pcap/OS-1-32-G_v2.1.1_1024x10.json");
  const std::vector<std::uint8_t> b = read_file_bytes(src);
  const std::string text(b.begin(), b.end());
  const OusterMetadata m = parse_ouster_metadata(text, "m.json");
  EXPECT_EQ(m.profile, OusterProfile::legacy);
  EXPECT_EQ(m.packet_bytes(), 6464u);
  EXPECT_DOUBLE_EQ(m.beam_to_lidar_mm(0, 3), 15.806);
  EXPECT_DOUBLE_EQ(m.lidar_to_sensor_mm(2, 3), 36.18);
  EXPECT_NE(error_of([&] {
              parse_ouster_metadata(text.substr(0, 200), "m.json");
            }).find("m.json: not JSON"),
            std::string::npos);
  auto without = [&](const std::string& key) {
    nlohmann::json j = nlohmann::json::parse(text);
    j.erase(key);
    return error_of([&] { parse_ouster_metadata(j.dump(), "m.json"); });
  };
  EXPECT_NE(without("beam_altitude_angles")
                .find("m.json: Ouster metadata without "
                      "beam_altitude_angles"),
            std::string::npos);
  EXPECT_NE(without("lidar_to_sensor_transform").find("lidar_to_sensor_transform"),
            std::string::npos);
  nlohmann::json j = nlohmann::json::parse(text);
  j["data_format"]["udp_profile_lidar"] = "FUSA_RNG15_RFL8_NIR8_DUAL";
  EXPECT_NE(error_of([&] {
              parse_ouster_metadata(j.dump(), "m.json");
            }).find("FUSA_RNG15_RFL8_NIR8_DUAL is not decoded"),
            std::string::npos);
  j = nlohmann::json::parse(text);
  j["beam_azimuth_angles"].erase(0);
  EXPECT_NE(error_of([&] { parse_ouster_metadata(j.dump(), "m.json"); }).find("31 azimuths"),
            std::string::npos);
}

// The rays: a column's points lie on their beam's cone; the lidar-to-sensor turn and lift.
TEST(OusterRays, PointsFollowTheBeamAngles) {
  OusterMetadata m;
  m.columns_per_frame = 512, m.pixels_per_column = 2, m.column_last = 511;
  m.beam_altitude_deg = {10.0, -10.0}, m.beam_azimuth_deg = {0.0, 0.0};
  m.beam_to_lidar_mm(0, 3) = 20.0;
  m.lidar_to_sensor_mm(2, 3) = 30.0;
  const OusterRays r = ouster_rays(m);
  EXPECT_EQ(r.ring[0], 1u);
  EXPECT_EQ(r.ring[1], 0u);
  // Column 0 looks along +x; a quarter turn of columns later, along -y (clockwise from above).
  for (std::size_t v : {0u, 128u}) {
    const Eigen::Vector3f p = 10.0f * r.direction[v] + r.offset_m[v];
    const Eigen::Vector3f along(v == 0 ? 1.0f : 0.0f, v == 0 ? 0.0f : -1.0f, 0.0f);
    // The range counts from the lidar's origin; the beam leaves 20 mm out from it.
    EXPECT_NEAR(p.dot(along), 0.02 + 9.98 * std::cos(10 * M_PI / 180), 1e-4);
    EXPECT_NEAR(p.z(), 0.03 + 9.98 * std::sin(10 * M_PI / 180), 1e-4);
  }
}

// ouster-ros's recording of one 512x10 frame: packets on the lidar topic (the IMU's topic has
// the same type), the metadata (nested layout) from the recording's own topic.
TEST(OusterBag, PacketTopicsHoldFrames) {
  NDTKIT_REQUIRE_DATA(bag, "formats/rosbag1/ouster_512x10_raw.bag");
  const auto d = open_scan_source(bag, DriveOptions{});
  const auto* b = dynamic_cast<const BagDrive*>(d.get());
  ASSERT_TRUE(b);
  const DriveSummary s = d->summary();
  EXPECT_EQ(s.sensor, "OS-0-128");
  ASSERT_EQ(d->size(), 1u);
  const OusterFrame f = b->ouster_frame(0);
  EXPECT_EQ(f.width, 512);
  EXPECT_EQ(f.height, 128);
  EXPECT_EQ(f.valid_columns, 512u);
  const PointCloud c = d->scan(0);
  c.check_consistent();
  EXPECT_TRUE(std::is_sorted(c.time.begin(), c.time.end()));
  EXPECT_NEAR(c.time.back(), 511 * 0.1 / 512, 1e-3);
  EXPECT_GT(c.size(), 20000u);
  DriveOptions wrong;
  wrong.ouster.metadata = data_dir() / "formats/ouster_pcap/OS-1-32-G_v2.1.1_1024x10.json";
  // A metadata file of another sensor: every packet has the wrong size, and none is a frame.
  const auto other = open_scan_source(bag, wrong);
  EXPECT_EQ(other->size(), 0u);
  EXPECT_NE(other->summary().warnings.back().find("not the 6464 B of a LEGACY packet"),
            std::string::npos);
}
