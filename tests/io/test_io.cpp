// SPDX-License-Identifier: BSD-3-Clause
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::io;
using ndtkit::test::error_of;
namespace fs = std::filesystem;

namespace {

PointCloud sample_cloud(bool labels) {
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.xyz.emplace_back(0.1f * i, -0.2f * i, 0.01f * i * i);
    c.intensity.push_back(0.5f * i);
    if (labels) c.label.push_back(Label::pack(40 + i % 3, i));
  }
  return c;
}

void write_raw(const fs::path& p, const void* data, std::size_t n) {
  std::ofstream(p, std::ios::binary).write(static_cast<const char*>(data), n);
}

}  // namespace

TEST(Kitti, BinRoundTripAndNonFiniteDrop) {
  const ndtkit::test::TempDir d("kitti_bin");
  PointCloud c = sample_cloud(false);
  c.xyz[5].x() = std::numeric_limits<float>::quiet_NaN();
  c.xyz[7].z() = std::numeric_limits<float>::infinity();
  write_kitti_bin(d / "a.bin", c);
  ReadReport rep;
  const PointCloud r = read_kitti_bin(d / "a.bin", &rep);
  EXPECT_EQ(rep.points_read, 100u);
  EXPECT_EQ(rep.dropped_non_finite, 2u);
  ASSERT_EQ(r.size(), 98u);
  EXPECT_EQ(r.xyz[5], c.xyz[6]);
}

// One corrupt point never costs its scan: NaN, inf and finite values beyond any lidar's range
// are dropped with their label and time and counted; the other points keep their own times.
TEST(Kitti, BadPointsAreDroppedWithTheirTimes) {
  const ndtkit::test::TempDir d("kitti_bad_points");
  fs::create_directories(d / "velodyne");
  fs::create_directories(d / "point_times");
  PointCloud c = sample_cloud(false);
  c.xyz[3].x() = 1e30f;                                       // finite, far beyond any return
  c.xyz[5].y() = std::numeric_limits<float>::quiet_NaN();     // non-finite
  c.xyz[8].z() = -static_cast<float>(kMaxReturnRange_m) * 2;  // beyond the bound
  write_kitti_bin(d / "velodyne" / "000000.bin", c);
  std::vector<float> times(c.size());
  for (std::size_t i = 0; i < times.size(); ++i) times[i] = 0.001f * float(i);
  times[10] = std::numeric_limits<float>::quiet_NaN();  // a point without a time
  write_raw(d / "point_times" / "000000.bin", times.data(), 4 * times.size());
  const KittiSequence seq(d);
  ASSERT_TRUE(seq.has_point_times());
  ReadReport rep;
  const PointCloud r = seq.scan(0, &rep);
  EXPECT_EQ(rep.points_read, 100u);
  EXPECT_EQ(rep.dropped_non_finite, 2u);  // the NaN coordinate and the NaN time
  EXPECT_EQ(rep.dropped_out_of_range, 2u);
  EXPECT_EQ(rep.dropped(), 4u);
  ASSERT_EQ(r.size(), 96u);
  ASSERT_EQ(r.time.size(), r.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i == 3 || i == 5 || i == 8 || i == 10) continue;
    EXPECT_EQ(r.xyz[k], c.xyz[i]) << i;
    EXPECT_EQ(r.time[k], times[i]) << i;
    ++k;
  }
}

TEST(Kitti, TruncatedBinAndLabelMismatchAreErrors) {
  const ndtkit::test::TempDir d("kitti_bad");
  const float v[5] = {1, 2, 3, 4, 5};
  write_raw(d / "t.bin", v, sizeof(v));
  const std::string msg = error_of([&] { read_kitti_bin(d / "t.bin"); });
  EXPECT_NE(msg.find("t.bin"), std::string::npos);
  EXPECT_NE(msg.find("truncated"), std::string::npos);
  write_kitti_bin(d / "a.bin", sample_cloud(false));
  write_labels(d / "a.label", std::vector<std::uint32_t>(99, 40));
  EXPECT_NE(error_of([&] { read_labelled_scan(d / "a.bin", d / "a.label"); }).find("99 labels"),
            std::string::npos);
  write_raw(d / "b.label", v, 6);
  EXPECT_THROW(read_labels(d / "b.label"), FormatError);
  EXPECT_THROW(read_kitti_bin(d / "missing.bin"), IoError);
  write_raw(d / "empty.bin", v, 0);
  EXPECT_TRUE(read_kitti_bin(d / "empty.bin").empty());
  // A directory where a file belongs: an ifstream opens it; the reader must say what it is.
  fs::create_directories(d / "dir.bin");
  EXPECT_NE(error_of([&] { read_kitti_bin(d / "dir.bin"); }).find("dir.bin: is a directory"),
            std::string::npos);
}

TEST(Kitti, PosesCalibAndFrameRange) {
  const ndtkit::test::TempDir d("kitti_poses");
  std::vector<Eigen::Isometry3d> P = {Eigen::Isometry3d::Identity(),
                                      lie::pose_from_xyzrpy(1.0 / 3.0, 2, 3, 0.1, 0.2, 0.3)};
  write_kitti_poses(d / "poses.txt", P);
  const auto back = read_kitti_poses(d / "poses.txt");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].matrix(), P[1].matrix());  // full precision: bit-exact
  std::ofstream(d / "bad.txt") << "1 2 3\n";
  EXPECT_NE(error_of([&] { read_kitti_poses(d / "bad.txt"); }).find("bad.txt:1"),
            std::string::npos);
  std::ofstream(d / "zero.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 0 1 0 0 0 2 0 0 0 3\n";
  EXPECT_NE(error_of([&] {
              read_kitti_poses(d / "zero.txt");
            }).find("zero.txt:2: the 3x3 part is not a rotation"),
            std::string::npos);
  std::ofstream(d / "mirror.txt") << "-1 0 0 0 0 1 0 0 0 0 1 0\n";  // orthonormal, det -1
  EXPECT_NE(error_of([&] { read_kitti_poses(d / "mirror.txt"); }).find("mirror.txt:1"),
            std::string::npos);
  std::ofstream(d / "calib.txt") << "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n";
  EXPECT_NE(error_of([&] { read_kitti_calib_tr(d / "calib.txt"); }).find("Tr"), std::string::npos);
  EXPECT_EQ(parse_frame_range("0:", 5), (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(parse_frame_range("1:5:2", 10), (std::vector<std::size_t>{1, 3}));
  EXPECT_THROW(parse_frame_range("a:b", 5), InvalidArgument);
  EXPECT_THROW(parse_frame_range("7:9", 5), InvalidArgument);
  EXPECT_THROW(parse_frame_range("0:4:0", 5), InvalidArgument);
}

TEST(ScanSource, ReplacedPosesAndTheMissingStampRule) {
  const ndtkit::test::TempDir d("kitti_set_poses");
  fs::create_directories(d / "velodyne");
  write_kitti_bin(d / "velodyne" / "000000.bin", sample_cloud(false));
  write_kitti_bin(d / "velodyne" / "000001.bin", sample_cloud(false));
  const KittiSequence seq(d);
  EXPECT_FALSE(seq.has_poses());
  EXPECT_THROW(seq.T_lidar0_lidar(0), InvalidArgument);
  // No times.txt: scan i is at i sweep periods, the one rule for a missing stamp.
  EXPECT_FALSE(seq.recorded_stamp(1).has_value());
  EXPECT_EQ(seq.stamps(), (std::vector<double>{0.0, 0.1}));
  const std::vector<Eigen::Isometry3d> P = {Eigen::Isometry3d::Identity(),
                                            lie::pose_from_xyzrpy(0.7, 0.01, 0, 0, 0, 0.02)};
  // A count mismatch names where the poses come from.
  EXPECT_NE(error_of([&] { WithPoses(seq, {P[0]}, "odometry.tum"); }).find("odometry.tum: 1 poses"),
            std::string::npos);
  const WithPoses posed(seq, P, "odometry.tum");
  ASSERT_TRUE(posed.has_poses());
  EXPECT_EQ(posed.T_lidar0_lidar(1).matrix(), P[1].matrix());
  EXPECT_EQ(posed.size(), 2u);
  EXPECT_EQ(posed.scan(1).xyz, seq.scan(1).xyz);
  EXPECT_EQ(posed.scan_name(1), (d / "velodyne" / "000001.bin").string());
  // Side streams: absent files are empty lists, or an error naming the file when required.
  EXPECT_TRUE(posed.gnss(GnssKind::ppk).empty());
  EXPECT_NE(error_of([&] {
              posed.gnss(GnssKind::ppk, Need::required);
            }).find("gnss_ppk.txt does not exist"),
            std::string::npos);
  EXPECT_NE(error_of([&] { posed.imu(Need::required); }).find("imu.txt does not exist"),
            std::string::npos);
  // The factory opens the folder and names a path that is no drive.
  EXPECT_EQ(open_scan_source(d.path())->size(), 2u);
  EXPECT_NE(error_of([&] { open_scan_source(d / "nothing"); }).find("does not exist"),
            std::string::npos);
  // Its velodyne/ folder alone is a folder of scan files.
  EXPECT_EQ(open_scan_source(d / "velodyne")->summary().kind, "scan folder");
  fs::create_directories(d / "empty");
  EXPECT_NE(error_of([&] { open_scan_source(d / "empty"); }).find("no velodyne/ folder"),
            std::string::npos);
}

TEST(Kitti, RealSequenceLidarPoses) {
  NDTKIT_REQUIRE_DATA(dir, "kitti00_first16");
  const KittiSequence seq(dir);
  ASSERT_EQ(seq.size(), 16u);
  EXPECT_TRUE(seq.has_labels());
  ReadReport rep;
  const PointCloud s0 = seq.scan(0, &rep);
  EXPECT_GT(s0.size(), 100000u);
  EXPECT_EQ(s0.label.size(), s0.size());
  EXPECT_EQ(rep.points_read, s0.size() + rep.dropped_non_finite);
  // Lidar poses: identity first; the car drives forward along lidar x (KITTI camera z).
  EXPECT_NEAR((seq.T_lidar0_lidar(0).matrix() - Eigen::Matrix4d::Identity()).norm(), 0.0, 1e-6);
  const Eigen::Vector3d t15 = seq.T_lidar0_lidar(15).translation();
  EXPECT_GT(t15.x(), 12.0);
  EXPECT_LT(std::abs(t15.z()), 0.5);
  EXPECT_NEAR(*seq.recorded_stamp(1) - *seq.recorded_stamp(0), 0.1, 0.01);
}

TEST(CloudFile, PcdAllEncodingsRoundTrip) {
  const ndtkit::test::TempDir d("pcd");
  const PointCloud c = sample_cloud(true);
  for (const auto enc : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed}) {
    const fs::path p = d / ("c" + std::to_string(static_cast<int>(enc)) + ".pcd");
    write_pcd(p, c, enc);
    const PointCloud r = read_pcd(p);
    ASSERT_EQ(r.size(), c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      EXPECT_NEAR((r.xyz[i] - c.xyz[i]).norm(), 0.0f, 1e-5f);
      EXPECT_EQ(r.label[i], c.label[i]);
    }
  }
  write_ply(d / "c.ply", c);
  EXPECT_EQ(read_ply(d / "c.ply").size(), c.size());
}

TEST(CloudFile, UnknownFieldsAreReportedAndBadFilesRefused) {
  const ndtkit::test::TempDir d("pcd_bad");
  std::ofstream(d / "u.pcd") << "VERSION 0.7\nFIELDS x y z curvature\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                                "POINTS 2\nDATA ascii\n1 2 3 0.5\nnan 0 0 1\n";
  CloudReadReport rep;
  const PointCloud c = read_pcd(d / "u.pcd", &rep);
  EXPECT_EQ(c.size(), 1u);
  EXPECT_EQ(rep.dropped_non_finite, 1u);
  ASSERT_EQ(rep.ignored_fields.size(), 1u);
  EXPECT_EQ(rep.ignored_fields[0], "curvature");
  std::ofstream(d / "g.pcd") << "this is not a pcd\n";
  EXPECT_NE(error_of([&] { read_pcd(d / "g.pcd"); }).find("g.pcd"), std::string::npos);
  std::ofstream(d / "n.pcd") << "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\n"
                                "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2\n";
  EXPECT_NE(error_of([&] { read_pcd(d / "n.pcd"); }).find("x, y, z"), std::string::npos);
  EXPECT_THROW(read_cloud(d / "x.obj"), FormatError);
  EXPECT_THROW(read_pcd(d / "missing.pcd"), IoError);
  // A binary PCD cut short.
  write_pcd(d / "full.pcd", sample_cloud(false), PcdEncoding::binary);
  const auto size = fs::file_size(d / "full.pcd");
  fs::resize_file(d / "full.pcd", std::min<std::uintmax_t>(size, 1000));
  EXPECT_THROW(read_pcd(d / "full.pcd"), FormatError);
}

namespace {

/// Cuts `full` (a file of cloud `c`) shorter, as `cut` (same extension), and reads each cut: it
/// must be refused with a FormatError naming the file or read exactly as `c` (never as other
/// points, never a crash). Cut at every length in the first and last 512 B (the header, the
/// last points, the padding) and at every 13th in between. Returns how many were refused.
std::size_t refused_cuts(const fs::path& full, const fs::path& cut, const PointCloud& c) {
  std::ifstream in(full, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  std::size_t refused = 0;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    if (n >= 512 && n + 512 < bytes.size() && n % 13 != 0) continue;
    write_raw(cut, bytes.data(), n);
    SCOPED_TRACE(fmt::format("{} cut to {} of {} B", full.filename().string(), n, bytes.size()));
    try {
      const PointCloud r = read_cloud(cut);
      bool same = r.size() == c.size();
      for (std::size_t i = 0; same && i < c.size(); ++i)
        same = r.xyz[i] == c.xyz[i] && r.label[i] == c.label[i];
      EXPECT_TRUE(same) << "read as other points";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(cut.filename().string()), std::string::npos) << e.what();
      ++refused;
    }
  }
  return refused;
}

}  // namespace

// What fuzzing found in PCL's readers, refused or read correctly: header keywords in the ASCII
// data (PCL parsed another layout and overflowed the heap), a PLY element without properties (a
// 1e12-step loop) or with more items than bytes (an 85 GB allocation), labels and rings that are
// no ids (undefined casts), a FLOAT64 beyond float range (read as inf).
TEST(CloudFile, WhatFuzzingFoundIsRefusedOrReadCorrectly) {
  const ndtkit::test::TempDir d("fuzz_found");
  std::ofstream(d / "cols.pcd")
      << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nDATA ascii\nCOLUMNS9\n1 2 3\n";
  EXPECT_NE(error_of([&] { read_pcd(d / "cols.pcd"); }).find("data line 1 is not numbers"),
            std::string::npos);
  std::ofstream(d / "hang.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                                   "property float x\nproperty float y\nproperty float z\n"
                                   "element face 999999999990\nend_header\n123456789012";
  EXPECT_NE(error_of([&] { read_ply(d / "hang.ply"); }).find("element face has no properties"),
            std::string::npos);
  std::ofstream(d / "oom.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex "
                                  "4294967285\nproperty float x\nproperty float y\nproperty "
                                  "float z\nend_header\n0123456789abcdef";
  EXPECT_NE(error_of([&] { read_ply(d / "oom.ply"); }).find("the data holds 16 B"),
            std::string::npos);
  std::ofstream(d / "untyped.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 1\nWIDTH 2\nHEIGHT 1\n"
                                      "POINTS 2\nDATA ascii\n0\n3090e1 2 3\n";
  EXPECT_NE(error_of([&] { read_pcd(d / "untyped.pcd"); }).find("TYPE does not match FIELDS"),
            std::string::npos);
  std::ofstream(d / "keyword.pcd", std::ios::binary)
      << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
         "POINTS 1\nDATA binary\nCOLUMNS a b c d e f g h\n0123456789ab";
  EXPECT_NE(error_of([&] { read_pcd(d / "keyword.pcd"); }).find("header keyword COLUMNS"),
            std::string::npos);
  std::ofstream(d / "blank.ply") << "ply\nformat ascii 1.0\n  obj_info x\nelement vertex 1\n"
                                    "property float x\nend_header\n1\n";
  EXPECT_NE(error_of([&] { read_ply(d / "blank.ply"); }).find("starts with blanks"),
            std::string::npos);
  std::ofstream(d / "slow.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex "
                                   "4294967285\npropernd_header\n0123456789abcdef";
  EXPECT_NE(error_of([&] { read_ply(d / "slow.ply"); }).find("no end_header line"),
            std::string::npos);
  std::ofstream(d / "ids.pcd") << "VERSION 0.7\nFIELDS x y z label ring\nSIZE 4 4 4 4 4\n"
                                  "TYPE F F F I F\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n"
                                  "DATA ascii\n1 2 3 -1 1e6\n1 2 3 40 7\n1e39 0 0 1 1\n";
  CloudReadReport rep;
  const PointCloud c = read_pcd(d / "ids.pcd", &rep);
  ASSERT_EQ(c.size(), 2u);  // the third point is beyond float range
  EXPECT_EQ(rep.dropped_non_finite, 1u);
  EXPECT_EQ(c.label[0], 0u);
  EXPECT_EQ(c.ring[0], 0);
  EXPECT_EQ(c.label[1], 40u);
  EXPECT_EQ(c.ring[1], 7);
  EXPECT_EQ(rep.invalid_labels, 1u);
  EXPECT_EQ(rep.invalid_rings, 1u);
}

// The minimised inputs that broke the readers (shared/data/bad_inputs): each is refused with an
// ndtkit error naming the file, or read, never a crash, a hang or an untyped error.
TEST(CloudFile, SharedBadInputsAreRefusedOrRead) {
  NDTKIT_REQUIRE_DATA(dir, "bad_inputs");
  const std::set<std::string> refused{
      "asan-pcd-columns-after-data-read.pcd", "asan-pcd-columns-after-data-write.pcd",
      "hang-ply-element-without-properties.ply", "oom-ply-vertex-count-4294967285.ply"};
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".pcd" && e.path().extension() != ".ply") continue;
    ++files;
    const std::string why = error_of([&] { read_cloud(e.path()); });
    if (refused.count(name) > 0) {
      EXPECT_NE(why.find(name), std::string::npos) << name << ": " << why;
    } else {
      EXPECT_EQ(why, "") << name;
    }
  }
  EXPECT_GE(files, 7u);
}

TEST(CloudFile, ACutPcdIsRefusedOrReadWhole) {
  // A cut in the padding PCL writes after binary data is read whole; any other cut is refused.
  const ndtkit::test::TempDir d("pcd_cut");
  const PointCloud c = sample_cloud(true);
  for (const auto enc : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed}) {
    write_pcd(d / "full.pcd", c, enc);
    const auto size = fs::file_size(d / "full.pcd");
    EXPECT_GT(refused_cuts(d / "full.pcd", d / "cut.pcd", c), size / 13) << int(enc);
  }
}

TEST(CloudFile, ACutPlyIsRefusedOrReadWhole) {
  // Binary (as write_ply writes it) and ASCII.
  const ndtkit::test::TempDir d("ply_cut");
  const PointCloud c = sample_cloud(true);
  std::ostringstream ascii;
  ascii << "ply\nformat ascii 1.0\nelement vertex " << c.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
           "property uint label\nend_header\n";
  for (std::size_t i = 0; i < c.size(); ++i) {
    ascii << fmt::format("{} {} {} {} {}\n", c.xyz[i].x(), c.xyz[i].y(), c.xyz[i].z(),
                         c.intensity[i], c.label[i]);
  }
  std::ofstream(d / "ascii.ply") << ascii.str();
  write_ply(d / "binary.ply", c);
  for (const char* name : {"ascii.ply", "binary.ply"}) {
    const auto size = fs::file_size(d / name);
    EXPECT_GT(refused_cuts(d / name, d / "cut.ply", c), size / 13) << name;
  }
}

TEST(CloudFile, RealScanPairPcdAndPlyAgree) {
  NDTKIT_REQUIRE_DATA(pcd, "scanpair_velodyne_pcd/251370668.pcd");
  NDTKIT_REQUIRE_DATA(ply, "scanpair_velodyne_ply/target.ply");
  const PointCloud a = read_pcd(pcd), b = read_ply(ply);
  EXPECT_EQ(a.size(), 69088u);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.xyz[1000], b.xyz[1000]);
  EXPECT_EQ(a.intensity[1000], b.intensity[1000]);
}

TEST(Trajectory, TumRoundTripFullPrecisionAndErrors) {
  const ndtkit::test::TempDir d("tum");
  Trajectory t;
  for (int i = 0; i < 10; ++i) {
    t.stamps.push_back(1.6e9 + i / 3.0);
    t.poses.push_back(lie::pose_from_xyzrpy(i / 7.0, 1e-9 * i, 100.0 / 3, 0.1 * i, 0.01, -0.3));
  }
  write_tum(d / "t.tum", t);
  const Trajectory r = read_tum(d / "t.tum");
  ASSERT_EQ(r.size(), t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(r.stamps[i], t.stamps[i]);
    EXPECT_EQ(r.poses[i].translation(), t.poses[i].translation());
    EXPECT_NEAR((r.poses[i].linear() - t.poses[i].linear()).norm(), 0.0, 1e-15);
  }
  std::ofstream(d / "bad.tum") << "# c\n1 2 3 4 5 6 7\n";
  EXPECT_NE(error_of([&] { read_tum(d / "bad.tum"); }).find("bad.tum:2"), std::string::npos);
  std::ofstream(d / "q.tum") << "1 0 0 0 0 0 0 2\n";
  EXPECT_NE(error_of([&] { read_tum(d / "q.tum"); }).find("quaternion"), std::string::npos);
}

// write_tum's header names the frames and, when known, where the frame lies on Earth; read_tum
// reads both back, and refuses an origin that is not on Earth.
TEST(Trajectory, TumKeepsItsFramesAndGeodeticOrigin) {
  const ndtkit::test::TempDir d("tum_geo");
  Trajectory t;
  t.frame = "world", t.child_frame = "lidar";
  t.stamps = {0.0, 0.1};
  t.poses = {Eigen::Isometry3d::Identity(), lie::pose_from_xyzrpy(1, 0, 0, 0, 0, 0)};
  EXPECT_EQ(read_tum((write_tum(d / "a.tum", t), d / "a.tum")).geodetic_origin, std::nullopt);
  t.geodetic_origin = Geodetic{60.451812345, -22.266612345, 25.125};
  write_tum(d / "b.tum", t);
  const Trajectory r = read_tum(d / "b.tum");
  EXPECT_EQ(r.frame, "world");
  EXPECT_EQ(r.child_frame, "lidar");
  ASSERT_TRUE(r.geodetic_origin);
  EXPECT_NEAR(r.geodetic_origin->latitude_deg, 60.451812345, 1e-9);
  EXPECT_NEAR(r.geodetic_origin->longitude_deg, -22.266612345, 1e-9);
  EXPECT_NEAR(r.geodetic_origin->altitude_m, 25.125, 1e-4);
  std::ofstream(d / "c.tum") << "# T_world_lidar: t\n# geodetic_origin: 91 0 0\n0 0 0 0 0 0 0 1\n";
  EXPECT_NE(error_of([&] { read_tum(d / "c.tum"); }).find("c.tum:2"), std::string::npos);
}

// The east-north-up frame of an origin: forward and back agree to the micrometre, a degree of
// latitude is the meridian's 111 km, and text that is not a position on Earth is refused.
TEST(Geodetic, LocalEnuRoundTripsAndParsesPositions) {
  const LocalEnu enu(Geodetic{60.45, 22.27, 25.0});
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1234.5, -9876.5, 12.0),
                                   Eigen::Vector3d(-50e3, 80e3, -30.0)}) {
    EXPECT_LT((enu.to_enu(enu.to_geodetic(p)) - p).norm(), 1e-6) << p.transpose();
  }
  const Eigen::Vector3d north = enu.to_enu(Geodetic{60.46, 22.27, 25.0});
  EXPECT_NEAR(north.y(), 1114.2, 0.5);  // 0.01 deg of latitude at 60.45 deg (WGS84)
  EXPECT_NEAR(north.x(), 0.0, 1e-6);
  EXPECT_EQ(parse_geodetic("60.45, 22.27, 25", "o"), (Geodetic{60.45, 22.27, 25.0}));
  EXPECT_EQ(parse_geodetic(" -33.9 151.2 0 ", "o"), (Geodetic{-33.9, 151.2, 0.0}));
  for (const char* bad : {"", "60 22", "60 22 1 4", "91 0 0", "0 181 0", "0 0 nan", "a b c"})
    EXPECT_THROW(parse_geodetic(bad, "--geodetic-origin"), InvalidArgument) << bad;
  EXPECT_THROW(LocalEnu(Geodetic{0, 200, 0}), InvalidArgument);
}

// A trajectory streamed pose by pose is on disk after each pose, and once whole it is the file
// write_tum writes; a folder that cannot be written is an error before the first pose.
TEST(Trajectory, StreamedTumIsReadableAfterEveryPose) {
  const ndtkit::test::TempDir d("tum_stream");
  Trajectory t;
  t.frame = "map";
  for (int i = 0; i < 3; ++i) {
    t.stamps.push_back(0.1 * i);
    t.poses.push_back(lie::pose_from_xyzrpy(i, 0.5, 0, 0, 0, 0.2 * i));
  }
  {
    TumStream s(d / "s.tum", "map", "lidar");
    for (std::size_t i = 0; i < t.size(); ++i) {
      s.append(t.stamps[i], t.poses[i]);
      EXPECT_EQ(read_tum(d / "s.tum").size(), i + 1);
    }
  }
  write_tum(d / "w.tum", t);
  std::ifstream a(d / "s.tum"), b(d / "w.tum");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(b), {}));
  EXPECT_THROW(TumStream(d / "no" / "s.tum", "map", "lidar"), IoError);
}

// A directory output replaces the old one whole; a writer that fails leaves the old one as it
// was; what dead writers left beside their targets is removed, a live writer's is not.
TEST(AtomicFile, DirectoriesAreReplacedWholeAndDeadWritersTidied) {
  const ndtkit::test::TempDir d("atomic_dir");
  const auto out = d / "out";
  const auto fill = [](const std::string& text) {
    return [text](const std::filesystem::path& staging) {
      write_file_atomic(staging / "a.txt", std::string_view(text));
    };
  };
  replace_directory(out, fill("one"));
  replace_directory(out, fill("two"));
  const auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(read(out / "a.txt"), "two");
  EXPECT_THROW(replace_directory(out,
                                 [](const std::filesystem::path& staging) {
                                   std::ofstream(staging / "half.txt") << "x";
                                   throw IoError("disk full");
                                 }),
               IoError);
  EXPECT_EQ(read(out / "a.txt"), "two");
  EXPECT_FALSE(std::filesystem::exists(out / "half.txt"));
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(d.path())) ++entries;
  EXPECT_EQ(entries, 1u);  // nothing but out/

  // A child that has exited: its pid names a dead writer (this host's).
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const std::string dead_tmp = temporary_path(d / "map.ndtmap").string();
  const std::string mine = dead_tmp;
  const auto as_pid = [](std::string name, pid_t who) {  // another writer's temporary name
    const std::string ours = fmt::format(".ndtkit-tmp.{}.", ::getpid());
    return name.replace(name.rfind(ours), ours.size(), fmt::format(".ndtkit-tmp.{}.", who));
  };
  std::ofstream(as_pid(dead_tmp, child)) << "half a map";
  std::ofstream(as_pid(dead_tmp, ::getppid())) << "a live writer's";
  std::ofstream(mine) << "this process's";
  std::ofstream(d / "map.ndtmap.ndtkit-tmp.12x.host") << "not a temporary name";
  std::filesystem::create_directories(as_pid(temporary_path(d / "t"), child) + "/sub");
  EXPECT_EQ(remove_dead_temporaries(d.path()), 2u);
  EXPECT_FALSE(std::filesystem::exists(as_pid(dead_tmp, child)));
  EXPECT_TRUE(std::filesystem::exists(as_pid(dead_tmp, ::getppid())));
  EXPECT_TRUE(std::filesystem::exists(mine));
  EXPECT_TRUE(std::filesystem::exists(d / "map.ndtmap.ndtkit-tmp.12x.host"));
}

TEST(Trajectory, RealTumAndKittiFiles) {
  NDTKIT_REQUIRE_DATA(tum, "trajectories/fr2_desk_groundtruth.txt");
  NDTKIT_REQUIRE_DATA(kitti, "trajectories/KITTI_00_gt.txt");
  NDTKIT_REQUIRE_DATA(times, "trajectories/KITTI_00_gt_times.txt");
  EXPECT_GT(read_tum(tum).size(), 1000u);
  const Trajectory k = read_kitti_trajectory(kitti, times);
  EXPECT_EQ(k.size(), 4541u);
  EXPECT_EQ(k.stamps.size(), 4541u);
}

TEST(SideFiles, GnssRowsAreCheckedAndNamed) {
  const ndtkit::test::TempDir d("side");
  EXPECT_TRUE(read_gnss(d / "missing.txt").empty());  // a sequence without GNSS
  std::ofstream(d / "ok.txt") << "# t x y z sigma\n0 1 2 3 0.02\n0.1 1.5 2 3 0.02\n";
  const auto fixes = read_gnss(d / "ok.txt");
  ASSERT_EQ(fixes.size(), 2u);
  EXPECT_EQ(fixes[1].position.x(), 1.5);
  EXPECT_EQ(fixes[1].sigma_m, 0.02);
  // A zero sigma would weigh the fix infinitely in the pose graph.
  std::ofstream(d / "zero.txt") << "0 1 2 3 0.02\n0.1 1 2 3 0\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "zero.txt"); }).find("zero.txt:2"), std::string::npos);
  std::ofstream(d / "neg.txt") << "0 1 2 3 -1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "neg.txt"); }).find("sigma -1 m"), std::string::npos);
  // Stamps increase strictly: a repeated one pairs two fixes with one scan.
  std::ofstream(d / "back.txt") << "1 1 2 3 0.1\n0.5 1 2 3 0.1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "back.txt"); }).find("back.txt:2: time 0.5 does not"),
            std::string::npos);
  std::ofstream(d / "same.txt") << "1 1 2 3 0.1\n1 1 2 3 0.1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "same.txt"); }).find("does not increase"),
            std::string::npos);
  std::ofstream(d / "nan.txt") << "0 nan 2 3 0.1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "nan.txt"); }).find("nan.txt:1"), std::string::npos);
  // One absurd finite sample, an extra column, numbers glued together: refused, never read as
  // other values.
  std::ofstream(d / "far.txt") << "0 1 2 3 0.1\n0.1 1e300 2 3 0.1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "far.txt"); }).find("far.txt:2: position"),
            std::string::npos);
  std::ofstream(d / "extra.txt") << "0 1 2 3 0.1 7\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "extra.txt"); }).find("extra.txt:1: expected the 5"),
            std::string::npos);
  std::ofstream(d / "glued.txt") << "0 1 2-3 0.1\n";
  EXPECT_NE(error_of([&] { read_gnss(d / "glued.txt"); }).find("glued.txt:1"), std::string::npos);
}

// IMU rows: exactly seven finite numbers, rates and forces a vehicle's IMU can measure.
// A single gyro spike is replaced by its neighbours' median; a clean stream, a step of the rate
// and a smooth turn pass bit for bit.
TEST(SideFiles, GyroSpikesAreReplacedAndNothingElse) {
  std::vector<ImuSample> imu(200);
  for (std::size_t i = 0; i < imu.size(); ++i) {
    imu[i].t = 0.01 * i;
    imu[i].gyro = Eigen::Vector3d(0.002 * std::sin(0.3 * i), -0.001, 0.5 * std::sin(0.02 * i));
    if (i >= 120) imu[i].gyro.z() += 0.8;  // a step: the rate changes and stays
  }
  const std::vector<ImuSample> clean = imu;
  EXPECT_EQ(despike_gyro(imu, 1.0), 0u);
  for (std::size_t i = 0; i < imu.size(); ++i) EXPECT_EQ(imu[i].gyro, clean[i].gyro) << i;
  imu[50].gyro.z() = 20.0;
  imu[90].gyro.x() = -7.0;
  EXPECT_EQ(despike_gyro(imu, 1.0), 2u);
  EXPECT_NEAR(imu[50].gyro.z(), clean[50].gyro.z(), 0.02);
  EXPECT_NEAR(imu[90].gyro.x(), clean[90].gyro.x(), 0.01);
  EXPECT_EQ(imu[51].gyro, clean[51].gyro);
}

TEST(SideFiles, ImuRowsAreCheckedAndNamed) {
  const ndtkit::test::TempDir d("side_imu");
  std::ofstream(d / "ok.txt") << "0 0 0 9.81 0 0 0.1\n0.01 0.1 0 9.8 0 0 0.12\n";
  const auto imu = read_imu(d / "ok.txt");
  ASSERT_EQ(imu.size(), 2u);
  EXPECT_EQ(imu[1].gyro.z(), 0.12);
  EXPECT_EQ(imu[1].accel.x(), 0.1);
  std::ofstream(d / "gyro.txt") << "0 0 0 9.81 0 0 0.1\n0.01 0 0 9.81 1e300 0 0\n";
  EXPECT_NE(error_of([&] { read_imu(d / "gyro.txt"); }).find("gyro.txt:2: angular rate"),
            std::string::npos);
  std::ofstream(d / "acc.txt") << "0 0 0 50000 0 0 0\n";
  EXPECT_NE(error_of([&] { read_imu(d / "acc.txt"); }).find("acc.txt:1: acceleration"),
            std::string::npos);
  std::ofstream(d / "short.txt") << "0 0 0 9.81 0 0\n";
  EXPECT_NE(error_of([&] { read_imu(d / "short.txt"); }).find("short.txt:1: expected the 7"),
            std::string::npos);
  std::ofstream(d / "inf.txt") << "0 0 0 9.81 0 inf 0\n";
  EXPECT_NE(error_of([&] { read_imu(d / "inf.txt"); }).find("inf.txt:1: non-finite"),
            std::string::npos);
}
