// SPDX-License-Identifier: BSD-3-Clause
// Map exports and imports, each opened by an independent reader: PCL's for PCD, yaml-cpp for
// Autoware's metadata, and the LAS reader (written to the specification) on PDAL's sample files.
#include <gtest/gtest.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstring>
#include <map>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/interop/autoware.hpp"
#include "ndtkit/interop/las.hpp"
#include "ndtkit/interop/map_export.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::interop;
using ndtkit::test::error_of;

namespace {

/// A small EA-NDT map: cells of known Gaussians and labels.
map::MapFileContent two_cell_map() {
  map::MapFileContent m;
  m.info.type = map::MapType::ea_ndt;
  m.info.frame = "world";
  map::StoredCell a;
  a.mean = Eigen::Vector3d(10.25, -3.5, 0.125);
  a.cov = map::pack_cov(Eigen::Vector3d(0.09, 0.04, 0.0004).asDiagonal());
  a.count = 40, a.intensity = 12.5f;
  a.label = map::pack_label_vector({semantic_kitti::road, 0, 1.0f, 0.0f});
  map::StoredCell b = a;
  b.mean = Eigen::Vector3d(-7.0, 22.0, 3.0);
  Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  b.cov = map::pack_cov(R * Eigen::Vector3d(0.2, 0.01, 0.003).asDiagonal() * R.transpose());
  b.label =
      map::pack_label_vector({semantic_kitti::building, semantic_kitti::vegetation, 0.7f, 0.3f});
  m.cells = {a, b};
  return m;
}

PointCloud random_cloud(std::size_t n, bool labels) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-60.0f, 60.0f);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), 0.05f * u(rng));
    c.intensity.push_back(float(i % 300));
    if (labels) c.label.push_back(std::uint32_t(i % 3 == 0 ? 40 : i % 3 == 1 ? 50 : 80));
    if (labels) c.time.push_back(1e-4f * float(i % 1000));
  }
  return c;
}

}  // namespace

TEST(CellsPcd, PclReadsEveryCellWithItsCovariance) {
  const ndtkit::test::TempDir d("cells_pcd");
  const map::MapFileContent m = two_cell_map();
  write_cells_pcd(d / "cells.pcd", m);
  pcl::PCLPointCloud2 c;
  ASSERT_EQ(pcl::io::loadPCDFile((d / "cells.pcd").string(), c), 0);
  ASSERT_EQ(c.width * c.height, 2u);
  std::vector<std::string> names;
  for (const auto& f : c.fields) names.push_back(f.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"x", "y", "z", "intensity", "cov_xx", "cov_xy", "cov_xz",
                                      "cov_yy", "cov_yz", "cov_zz", "count", "label", "class"}));
  for (std::size_t i = 0; i < 2; ++i) {
    float f[10];
    std::uint32_t u[3];
    std::memcpy(f, c.data.data() + i * c.point_step, 40);
    std::memcpy(u, c.data.data() + i * c.point_step + 40, 12);
    EXPECT_FLOAT_EQ(f[0], float(m.cells[i].mean.x()));
    EXPECT_FLOAT_EQ(f[2], float(m.cells[i].mean.z()));
    for (int k = 0; k < 6; ++k) EXPECT_EQ(f[4 + k], m.cells[i].cov[k]);
    EXPECT_EQ(u[0], 40u);
    EXPECT_EQ(u[1], m.cells[i].label);
    EXPECT_EQ(u[2], i == 0 ? 40u : 50u);  // the top class
  }
}

// Points drawn from a cell have its mean and covariance (20 000 draws: within 5 %).
TEST(SampledCells, FollowEachCellsGaussian) {
  const map::MapFileContent m = two_cell_map();
  const PointCloud p = sample_cells(m, 20000);
  ASSERT_EQ(p.size(), 40000u);
  EXPECT_EQ(p.label[0], 40u);
  EXPECT_EQ(p.label[20000], 50u);
  for (std::size_t c = 0; c < 2; ++c) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t i = c * 20000; i < (c + 1) * 20000; ++i) mean += p.xyz[i].cast<double>();
    mean /= 20000;
    for (std::size_t i = c * 20000; i < (c + 1) * 20000; ++i) {
      const Eigen::Vector3d e = p.xyz[i].cast<double>() - mean;
      cov += e * e.transpose() / 20000;
    }
    const Eigen::Matrix3d P = map::unpack_cov(m.cells[c].cov);
    EXPECT_LT((mean - m.cells[c].mean).norm(), 0.01);
    EXPECT_LT((cov - P).norm() / P.norm(), 0.05);
  }
  EXPECT_EQ(sample_cells(m, 5).xyz, sample_cells(m, 5).xyz);  // seeded
  EXPECT_THROW(sample_cells(m, 0), InvalidArgument);
}

TEST(Las, RoundTripsAPointCloudAsLas14Format6) {
  const ndtkit::test::TempDir d("las");
  PointCloud c = random_cloud(5000, true);
  c.xyz[0] = Vec3f(1234.5f, -987.25f, 12.0f);  // far from the others
  write_las(d / "c.las", c);
  const LasPoints r = read_las(d / "c.las");
  EXPECT_EQ(r.version_minor, 4);
  EXPECT_EQ(r.point_format, 6);
  EXPECT_EQ(r.record_bytes, 30);
  EXPECT_EQ(r.generating_software, "ndtkit");
  ASSERT_EQ(r.xyz.size(), c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_LT((r.xyz[i] - c.xyz[i].cast<double>()).cwiseAbs().maxCoeff(), 0.0005 + 1e-4) << i;
    ASSERT_EQ(r.intensity[i], std::uint16_t(c.intensity[i]));
    ASSERT_EQ(r.classification[i], las_class_of(std::uint16_t(c.label[i])));
    ASSERT_EQ(r.user_data[i], c.label[i]);
    ASSERT_FLOAT_EQ(float(r.gps_time[i]), c.time[i]);
  }
  EXPECT_EQ(las_class_of(40), 11);  // road surface
  EXPECT_EQ(las_class_of(72), 2);   // ground
  EXPECT_EQ(las_class_of(50), 6);   // building
  EXPECT_EQ(las_class_of(70), 5);   // high vegetation
  EXPECT_EQ(las_class_of(0), 1);    // unclassified
  // Every cut of the file and a wrong version are refused naming it.
  const std::vector<std::uint8_t> bytes = io::read_file_bytes(d / "c.las");
  for (const std::size_t cut : {0ul, 4ul, 100ul, 226ul, 374ul, 376ul, bytes.size() - 1}) {
    io::write_file_atomic(d / "cut.las", std::span(bytes).first(cut));
    EXPECT_NE(error_of([&] { read_las(d / "cut.las"); }).find("cut.las"), std::string::npos) << cut;
  }
  std::vector<std::uint8_t> v = bytes;
  v[25] = 7;
  io::write_file_atomic(d / "v.las", v);
  EXPECT_NE(error_of([&] { read_las(d / "v.las"); }).find("version 1.7"), std::string::npos);
}

// PDAL's sample files (written by TerraScan, Global Mapper, libLAS and PDAL), against what
// their SOURCE.txt states.
TEST(Las, ReadsOtherWritersSampleFiles) {
  NDTKIT_REQUIRE_DATA(dir, "formats/las");
  const auto classes = [](const LasPoints& p) {
    std::map<int, std::size_t> n;
    for (const std::uint8_t c : p.classification) ++n[c];
    return n;
  };
  const LasPoints color = read_las(dir / "1.2-with-color.las");
  EXPECT_EQ(color.version_minor, 2);
  EXPECT_EQ(color.point_format, 3);
  ASSERT_EQ(color.xyz.size(), 1065u);
  EXPECT_EQ(classes(color), (std::map<int, std::size_t>{{1, 789}, {2, 276}}));
  const auto [lo, hi] = std::minmax_element(color.gps_time.begin(), color.gps_time.end());
  EXPECT_NEAR(*lo, 245370.4, 0.1);
  EXPECT_NEAR(*hi, 249783.2, 0.1);
  const LasPoints extra = read_las(dir / "extrabytes.las");  // LAS 1.4, 27 extra bytes a point
  EXPECT_EQ(extra.version_minor, 4);
  EXPECT_EQ(extra.record_bytes, 61);
  ASSERT_EQ(extra.xyz.size(), 1065u);
  for (std::size_t i = 0; i < 1065; ++i) ASSERT_LT((extra.xyz[i] - color.xyz[i]).norm(), 1e-6);
  const LasPoints v14 = read_las(dir / "test1_4.las");
  EXPECT_EQ(v14.point_format, 6);
  EXPECT_EQ(v14.xyz.size(), 1000u);
  EXPECT_EQ(classes(v14), (std::map<int, std::size_t>{{2, 1000}}));
  EXPECT_NEAR(v14.gps_time[0], 83177420.5, 0.2);
  EXPECT_EQ(classes(read_las(dir / "sample_c.las"))[6], 12525u);
  EXPECT_EQ(read_las(dir / "sample_c.las").xyz.size(), 14408u);
  EXPECT_EQ(read_las(dir / "permutations_1.0_1.las").xyz.size(), 1u);
  EXPECT_EQ(read_las(dir / "permutations_1.1_1.las").version_minor, 1);
  EXPECT_NE(error_of([&] { read_las(dir / "laz_simple.laz"); }).find("LAZ"), std::string::npos);
}

// The divided map Autoware's loader reads: yaml-cpp finds the resolutions and every tile's
// corner, PCL reads every tile, each point lies in its square, and the tiles read back are the
// cloud. A cut metadata file or a missing tile is refused naming it.
TEST(AutowareTiles, AreWhatAutowaresLoaderReadsAndReadBack) {
  const ndtkit::test::TempDir d("autoware");
  const PointCloud c = random_cloud(4000, false);
  const AutowareTiles t = write_autoware_tiles(d / "pointcloud_map", c, 20.0);
  EXPECT_EQ(t.tiles, 36u);  // 120 m by 120 m in 20 m squares
  const YAML::Node y = YAML::LoadFile((d / "pointcloud_map" / kAutowareMetadata).string());
  EXPECT_EQ(y["x_resolution"].as<double>(), 20.0);
  EXPECT_EQ(y["y_resolution"].as<double>(), 20.0);
  std::size_t tiles = 0, points = 0;
  for (const auto& kv : y) {
    const std::string name = kv.first.as<std::string>();
    if (name.find("resolution") != std::string::npos) continue;
    ++tiles;
    const double x0 = kv.second[0].as<double>(), y0 = kv.second[1].as<double>();
    pcl::PointCloud<pcl::PointXYZI> tile;
    ASSERT_EQ(pcl::io::loadPCDFile((d / "pointcloud_map" / name).string(), tile), 0) << name;
    for (const auto& p : tile) {
      ASSERT_GE(p.x, x0);
      ASSERT_LT(p.x, x0 + 20.0);
      ASSERT_GE(p.y, y0);
      ASSERT_LT(p.y, y0 + 20.0);
    }
    points += tile.size();
  }
  EXPECT_EQ(tiles, t.tiles);
  EXPECT_EQ(points, c.size());
  const PointCloud back = read_autoware_tiles(d / "pointcloud_map");
  ASSERT_EQ(back.size(), c.size());
  const auto key = [](const Vec3f& p) { return std::tuple(p.x(), p.y(), p.z()); };
  std::vector<std::tuple<float, float, float>> a, b;
  for (const auto& p : c.xyz) a.push_back(key(p));
  for (const auto& p : back.xyz) b.push_back(key(p));
  std::sort(a.begin(), a.end()), std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  std::filesystem::copy(d / "pointcloud_map", d / "cut", std::filesystem::copy_options::recursive);
  std::filesystem::resize_file(d / "cut" / kAutowareMetadata, 30);
  EXPECT_NE(error_of([&] { read_autoware_tiles(d / "cut"); }).find(kAutowareMetadata),
            std::string::npos);
  std::filesystem::remove(d / "pointcloud_map" / "0_0.pcd");
  EXPECT_NE(error_of([&] { read_autoware_tiles(d / "pointcloud_map"); }).find("0_0.pcd"),
            std::string::npos);
  EXPECT_THROW(write_autoware_tiles(d / "x", c, 0.0), InvalidArgument);
}
