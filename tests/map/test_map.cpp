// SPDX-License-Identifier: BSD-3-Clause
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <Eigen/Eigenvalues>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "map/map_file_damage.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/map/tiles.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::map;

namespace {

std::vector<Eigen::Vector3d> random_points(int n, unsigned seed, double extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) {  // float-representable, as a PointCloud stores them
    const Eigen::Vector3f f(u(rng), u(rng), 0.1 * u(rng));
    x = f.cast<double>();
  }
  return p;
}

PointCloud cloud_of(const std::vector<Eigen::Vector3d>& pts) {
  PointCloud c;
  for (const auto& p : pts) {
    c.xyz.push_back(p.cast<float>());
    c.intensity.push_back(1.0f);
  }
  return c;
}

using test::io_bytes;
using test::write_bytes;

/// A square patch of (n x n) points at height z over x in [10.05, 10.95], y in [0.05, 0.95]:
/// inside one 1 m cell, 10 m ahead of a sensor at the origin.
PointCloud patch(int n, double z) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double u = n > 1 ? double(i) / (n - 1) : 0.5, v = n > 1 ? double(j) / (n - 1) : 0.5;
      pts.emplace_back(10.05 + 0.9 * u, 0.05 + 0.9 * v, z);
    }
  return cloud_of(pts);
}

/// A sequence of scans all taken from the origin (identity poses), written into dir, with
/// labels when the scans have them.
io::KittiSequence write_sequence(const std::filesystem::path& dir,
                                 const std::vector<PointCloud>& scans) {
  std::filesystem::create_directories(dir / "velodyne");
  for (std::size_t i = 0; i < scans.size(); ++i) {
    io::write_kitti_bin(dir / "velodyne" / fmt::format("{:06d}.bin", i), scans[i]);
    if (!scans[i].has_labels()) continue;
    std::filesystem::create_directories(dir / "labels");
    io::write_labels(dir / "labels" / fmt::format("{:06d}.label", i), scans[i].label);
  }
  io::write_kitti_poses(dir / "poses.txt", std::vector<Eigen::Isometry3d>(
                                               scans.size(), Eigen::Isometry3d::Identity()));
  io::write_file_atomic(dir / "calib.txt", std::string_view("Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n"));
  return io::KittiSequence(dir);
}

}  // namespace

TEST(CellStats, MergeIsExact) {  // Saarinen et al. (IROS 2013) Eq. 1-2
  const auto pts = random_points(200, 1, 0.5);
  CellStats all, a, b;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    all.add(pts[i], 1.0);
    (i < 73 ? a : b).add(pts[i], 1.0);
  }
  a.merge(b);
  EXPECT_EQ(a.count, all.count);
  EXPECT_NEAR((a.mean - all.mean).norm(), 0.0, 1e-14);
  EXPECT_NEAR((a.covariance() - all.covariance()).norm(), 0.0, 1e-14);
  // Against the textbook two-pass covariance.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= pts.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  cov /= (pts.size() - 1);
  EXPECT_NEAR((all.covariance() - cov).norm(), 0.0, 1e-14);
}

TEST(CellStats, RegularisationFloorsSmallEigenvalues) {
  Eigen::Matrix3d cov = Eigen::Vector3d(1.0, 0.5, 1e-9).asDiagonal();
  const Eigen::Matrix3d r = regularize_covariance(cov, 0.01);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(r);
  EXPECT_NEAR(es.eigenvalues()[0], 0.01, 1e-12);
  EXPECT_NEAR(es.eigenvalues()[2], 1.0, 1e-12);
  EXPECT_GT(regularize_covariance(Eigen::Matrix3d::Zero(), 0.01).determinant(), 0.0);
}

TEST(NdtMap, IncrementalEqualsBatchAndMergeEqualsInsert) {
  const auto pts = random_points(5000, 2, 10.0);
  NdtMapConfig cfg;
  const NdtMap batch = build_ndt_map(cloud_of(pts), cfg);
  NdtMap left(cfg), right(cfg);
  for (std::size_t i = 0; i < pts.size(); ++i) (i % 3 ? left : right).insert_point(pts[i], 1.0);
  left.merge(right);
  ASSERT_EQ(left.size(), batch.size());
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const std::int64_t j = left.find(batch.cells()[i].mean);
    ASSERT_GE(j, 0);
    const CellStats& a = batch.cells()[i];
    const CellStats& b = left.cells()[j];
    EXPECT_EQ(a.count, b.count);
    EXPECT_NEAR((a.mean - b.mean).norm(), 0.0, 1e-12);
    EXPECT_NEAR((a.covariance() - b.covariance()).norm(), 0.0, 1e-12);
  }
  NdtMapConfig other = cfg;
  other.cell_size_m = 2.0;
  EXPECT_THROW(left.merge(NdtMap(other)), InvalidArgument);
}

// 21-bit keys: 0.1 m cells reach 2^20 * 0.1 m = 104 858 m; the error says so.
TEST(NdtMap, PointOutsideTheKeySpaceNamesTheReach) {
  NdtMapConfig cfg;
  cfg.cell_size_m = 0.1;
  NdtMap small(cfg);
  small.insert_point({104857.0, 0.0, 0.0}, 0.0);
  try {
    small.insert_point({104858.0, 0.0, 0.0}, 0.0);
    FAIL() << "a point outside the key space was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("cells of 0.1 m reach +-104858 m"), std::string::npos)
        << e.what();
  }
}

TEST(NdtMap, SubtractUndoesMergeAndErasesEmptiedVoxels) {
  const auto pts = random_points(6000, 3, 10.0);
  NdtMapConfig cfg;
  NdtMap kept(cfg), part(cfg);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    (i % 4 ? kept : part).insert_point(pts[i], 1.0);
  }
  // Voxels only the part touches must disappear again.
  for (int i = 0; i < 50; ++i) part.insert_point(Eigen::Vector3d(40.5 + i, 0.5, 0.5), 2.0);
  NdtMap merged = kept;
  merged.merge(part);
  merged.subtract(part);
  ASSERT_EQ(merged.size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const std::int64_t j = merged.find(kept.cells()[i].mean);
    ASSERT_GE(j, 0);
    const CellStats& a = kept.cells()[i];
    const CellStats& b = merged.cells()[j];
    EXPECT_EQ(a.count, b.count);
    EXPECT_NEAR((a.mean - b.mean).norm(), 0.0, 1e-9);
    EXPECT_NEAR((a.covariance() - b.covariance()).norm(), 0.0, 1e-9);
    EXPECT_NEAR(a.intensity_mean, b.intensity_mean, 1e-9);
  }
  merged.subtract(kept);
  EXPECT_EQ(merged.size(), 0u);
  EXPECT_THROW(merged.subtract(part), InvalidArgument);  // voxels it no longer holds
  CellStats c;
  c.add(Eigen::Vector3d::Zero(), 1.0);
  CellStats two = c;
  two.merge(c);
  EXPECT_THROW(c.subtract(two), InvalidArgument);
}

TEST(NdtMap, PointsAfterASubtractGoToTheirMovedVoxel) {
  // subtract() moves the last cell into an erased one's slot; the voxel of the last insert,
  // remembered for the next, must follow it.
  NdtMap m{NdtMapConfig{}};
  NdtMap first{NdtMapConfig{}};
  const Eigen::Vector3d a(0.5, 0.5, 0.5), b(5.5, 0.5, 0.5);
  m.insert_point(a, 1.0);
  first.insert_point(a, 1.0);
  for (int i = 0; i < 3; ++i) m.insert_point(b + Eigen::Vector3d(0.01 * i, 0.0, 0.0), 2.0);
  m.subtract(first);  // empties a's voxel: b's cell moves from slot 1 to slot 0
  ASSERT_EQ(m.size(), 1u);
  m.insert_point(b, 2.0);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m.find(b), 0);
  EXPECT_EQ(m.cells()[0].count, 4u);
  m.insert_point(a, 1.0);  // a new voxel again, after b's
  EXPECT_EQ(m.size(), 2u);
  EXPECT_EQ(m.cells()[m.find(a)].count, 1u);
}

// A 1 m map coarsened 4x is the 4 m map of the same points: every 4 m voxel, negative
// coordinates included, with the same count and (up to rounding) the same statistics.
TEST(NdtMap, CoarsenedIsTheMapOfTheSamePointsAtTheLargerSize) {
  auto pts = random_points(5000, 9, 9.0);
  for (auto& p : pts) p.z() *= 40.0;  // -3.6..3.6 m: voxels below and above z = 0
  NdtMapConfig fine_cfg, coarse_cfg;
  coarse_cfg.cell_size_m = 4.0;
  NdtMap fine(fine_cfg), direct(coarse_cfg);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    fine.insert_point(pts[i], double(i % 7));
    direct.insert_point(pts[i], double(i % 7));
  }
  const NdtMap coarse = fine.coarsened(4);
  EXPECT_EQ(coarse.cell_size(), 4.0);
  ASSERT_EQ(coarse.size(), direct.size());
  ASSERT_GT(direct.size(), 40u);
  for (std::size_t i = 0; i < direct.size(); ++i) {
    const CellStats& d = direct.cells()[i];
    const std::int64_t j = coarse.find(d.mean);
    ASSERT_GE(j, 0);
    const CellStats& c = coarse.cells()[j];
    EXPECT_EQ(c.count, d.count);
    EXPECT_LT((c.mean - d.mean).norm(), 1e-12);
    EXPECT_LT((c.covariance() - d.covariance()).norm(), 1e-10 * (1.0 + d.covariance().norm()));
    EXPECT_NEAR(c.intensity_mean, d.intensity_mean, 1e-12);
  }
  EXPECT_THROW(fine.coarsened(0), InvalidArgument);
}

TEST(NdtMap, MergeTransformedMovesGaussiansRigidly) {
  const auto pts = random_points(3000, 4, 0.45);  // one cell around the origin
  NdtMapConfig cfg;
  NdtMap local(cfg), moved(cfg);
  for (const auto& p : pts) local.insert_point(p, 1.0);
  Isometry3d T = Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(20.5, -7.5, 3.5);
  moved.merge_transformed(local, T);
  NdtMap direct(cfg);  // the moved points, inserted one by one
  for (const auto& p : pts) direct.insert_point(T * p, 1.0);
  // The points spread over several voxels once moved; their union's moments must match.
  CellStats a, b;
  for (const auto& c : moved.cells()) a.merge(c);
  for (const auto& c : direct.cells()) b.merge(c);
  EXPECT_EQ(a.count, b.count);
  EXPECT_NEAR((a.mean - b.mean).norm(), 0.0, 1e-9);
  EXPECT_NEAR((a.covariance() - b.covariance()).norm(), 0.0, 1e-9);
}

TEST(NdtMap, ConfigValidationNamesField) {
  const auto expect_names = [](const NdtMapConfig& c, const std::string& field) {
    try {
      c.validate();
      ADD_FAILURE() << field << ": no ConfigError";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  NdtMapConfig c;
  c.cell_size_m = -1;
  expect_names(c, "cell_size_m");
  NdtMapConfig d;
  d.sample_voxel_m = -0.1;
  expect_names(d, "sample_voxel_m");
}

class MapFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    NdtMapConfig cfg;
    map = std::make_unique<NdtMap>(build_ndt_map(cloud_of(random_points(20000, 3, 20.0)), cfg));
    path = dir / "m.ndtmap";
    MapEncoding raw;  // version 2, 44 raw bytes per cell (test_map_file_compact.cpp: version 3)
    raw.kind = MapEncodingKind::raw;
    save_ndt_map(path, *map, raw);
  }
  const ndtkit::test::TempDir dir{"mapfile"};
  std::filesystem::path path;
  std::unique_ptr<NdtMap> map;
};

TEST_F(MapFileTest, RoundTripIs44BytesPerCell) {
  const MapFileContent c = read_map_file(path);
  EXPECT_EQ(c.info.type, MapType::ndt);
  EXPECT_EQ(c.info.cell_bytes, 44u);
  EXPECT_EQ(c.info.cells, map->usable_size());
  EXPECT_EQ(c.info.file_bytes, kMapHeaderBytes + c.info.frame.size() + 44 * c.info.cells);
  EXPECT_EQ(std::filesystem::file_size(path), c.info.file_bytes);
  const NdtMap back = load_ndt_map(path);
  ASSERT_EQ(back.size(), map->usable_size());
  for (const CellStats& a : back.cells()) {
    const std::int64_t j = map->find(a.mean);
    ASSERT_GE(j, 0);
    const CellStats& b = map->cells()[j];
    EXPECT_EQ(a.count, b.count);
    EXPECT_NEAR((a.mean - b.mean).norm(), 0.0, 1e-5);  // float32 storage
    EXPECT_NEAR((a.covariance() - b.covariance()).norm(), 0.0, 1e-6);
  }
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename(), "m.ndtmap") << "temporary file left behind";
  }
}

TEST_F(MapFileTest, CorruptionTruncationAndGarbageAreRefused) {
  auto bytes = io_bytes(path);
  const auto write = [&](const std::vector<char>& b) { write_bytes(path, b); };
  const auto expect_error = [&](const char* what) {
    try {
      read_map_file(path);
      FAIL() << "accepted a file with " << what;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  };
  auto flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  write(flipped);
  expect_error("a flipped payload bit");
  write(std::vector<char>(bytes.begin(), bytes.end() - 10));
  expect_error("a truncated payload");
  write(std::vector<char>(bytes.begin(), bytes.begin() + 40));
  expect_error("a truncated header");
  auto magic = bytes;
  magic[0] = 'X';
  write(magic);
  expect_error("a bad magic");
  auto header = bytes;
  header[24] ^= 0x01;  // cell size
  write(header);
  expect_error("a changed header");
  EXPECT_THROW(read_map_file(dir / "missing.ndtmap"), IoError);
}

// A file whose checksums are right but whose content is no map (written so by a faulty
// writer): a non-finite origin, mean or covariance, a negative variance, is refused naming it.
TEST_F(MapFileTest, RightChecksumsWrongContentIsRefused) {
  const MapFileContent good = read_map_file(path);
  const auto refused = [&](const MapFileContent& c) {
    write_map_file(dir / "bad.ndtmap", c);
    try {
      read_map_file(dir / "bad.ndtmap");
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  MapFileContent c = good;
  c.info.origin.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refused(c).find("non-finite origin"), std::string::npos);
  c = good;
  c.cells[3].mean.y() = std::numeric_limits<double>::infinity();
  EXPECT_NE(refused(c).find("cell 3:"), std::string::npos);
  c = good;
  c.cells[5].cov[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(refused(c).find("cell 5:"), std::string::npos);
  c = good;
  c.cells[7].cov[3] = -0.5f;
  EXPECT_NE(refused(c).find("cell 7:"), std::string::npos);
  EXPECT_EQ(refused(good), "");
}

TEST_F(MapFileTest, EveryHeaderByteFlippedAndEveryTruncationIsRefused) {
  // A property of the format: any change to the header or frame and a sample of payload bytes,
  // and any shorter file, is refused with a FormatError naming the file (never a crash, never
  // a map read from damaged bytes).
  const std::size_t size = std::filesystem::file_size(path);
  const std::size_t head = kMapHeaderBytes + read_map_file(path).info.frame.size();
  ASSERT_GT(size, head);
  std::vector<std::size_t> positions;
  for (std::size_t i = 0; i < head; ++i) positions.push_back(i);
  for (std::size_t i = head; i < size; i += 331) positions.push_back(i);
  test::expect_every_damage_refused(path, positions, {0x01, 0x80, 0xFF});
}

TEST_F(MapFileTest, StoresTheLabelSpaceAndReadsVersionOneFiles) {
  // EA-NDT content in the geometric labeller's label space survives a round trip.
  MapFileContent c = read_map_file(path);
  EXPECT_EQ(c.info.version, 2u);
  EXPECT_EQ(c.info.label_space, LabelSpace::unstated);  // an NDT map
  c.info.type = MapType::ea_ndt;
  c.info.label_space = LabelSpace::geometric;
  for (StoredCell& s : c.cells) s.label = 40;
  const auto ea = dir / "ea.ndtmap";
  write_map_file(ea, c);
  const MapFileContent back = read_map_file(ea);
  EXPECT_EQ(back.info.label_space, LabelSpace::geometric);
  EXPECT_EQ(back.info.file_bytes,
            kMapHeaderBytes + back.info.frame.size() + 48 * back.cells.size());
  EXPECT_EQ(parse_label_space(to_string(LabelSpace::semantic)), LabelSpace::semantic);
  EXPECT_THROW(parse_label_space("kitti"), InvalidArgument);

  const auto header_crc = [](std::vector<char>& b, std::size_t header_bytes) {
    const auto* u = reinterpret_cast<const Bytef*>(b.data());
    const std::uint32_t frame_len = *reinterpret_cast<const std::uint32_t*>(b.data() + 20);
    uLong h = crc32(0L, Z_NULL, 0);
    h = crc32(h, u, 76);
    h = crc32(h, u + 80, static_cast<uInt>(header_bytes - 80 + frame_len));
    const auto v = static_cast<std::uint32_t>(h);
    std::memcpy(b.data() + 76, &v, 4);
  };
  // A version-1 file (the same header without bytes 80..87) still reads, label space unstated.
  std::vector<char> v1 = io_bytes(ea);
  v1.erase(v1.begin() + 80, v1.begin() + 88);
  v1[8] = 1;
  header_crc(v1, kMapHeaderBytesV1);
  const auto old = dir / "v1.ndtmap";
  write_bytes(old, v1);
  const MapFileContent one = read_map_file(old);
  EXPECT_EQ(one.info.version, 1u);
  EXPECT_EQ(one.info.label_space, LabelSpace::unstated);
  ASSERT_EQ(one.cells.size(), back.cells.size());
  EXPECT_EQ(one.cells.front().label, 40u);
  EXPECT_EQ(one.cells.back().mean, back.cells.back().mean);

  // An unknown label space or non-zero reserved bytes, with a valid checksum, are refused.
  const auto expect_error = [&](std::vector<char> b, std::size_t at, const char* what) {
    b[at] = 7;
    header_crc(b, kMapHeaderBytes);
    write_bytes(ea, b);
    try {
      read_map_file(ea);
      FAIL() << "accepted " << what;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(ea.string()), std::string::npos) << e.what();
    }
  };
  const std::vector<char> v2 = io_bytes(ea);
  expect_error(v2, 80, "an unknown label space");
  expect_error(v2, 84, "non-zero reserved bytes");
  std::vector<char> v4 = v2;
  v4[8] = 4;
  write_bytes(ea, v4);
  EXPECT_THROW(read_map_file(ea), FormatError);  // a future version
}

TEST_F(MapFileTest, TilesHoldEveryCellOnceAndLoadTheWindow) {
  MapFileContent whole = read_map_file(path);  // 40 x 40 m of cells
  whole.info.type = MapType::ea_ndt;           // tiles keep what the labels mean
  whole.info.label_space = LabelSpace::geometric;
  const auto tdir = dir / "tiles";
  const MapTilesInfo t = write_map_tiles(tdir, whole, 10.0);
  EXPECT_EQ(t.cells, whole.cells.size());
  EXPECT_EQ(t.tiles.size(), 16u);
  ASSERT_TRUE(is_tile_directory(tdir));
  EXPECT_FALSE(is_tile_directory(path));
  MapTiles tiles(tdir);
  EXPECT_EQ(tiles.info().cells, whole.cells.size());
  EXPECT_EQ(tiles.info().label_space, LabelSpace::geometric);
  EXPECT_EQ(tiles.load_around({0, 0}, 1000.0).cells.size(), whole.cells.size());
  // A window: exactly the cells of the tiles the disc touches (brute force over the cells).
  const Eigen::Vector2d c(-12.0, 3.0);
  const double r = 6.0;
  std::size_t expect = 0;
  for (const StoredCell& s : whole.cells) {
    const Eigen::Vector2d lo = (s.mean.head<2>() / 10.0).array().floor().matrix() * 10.0;
    const Eigen::Vector2d nearest = c.cwiseMax(lo).cwiseMin(lo + Eigen::Vector2d::Constant(10.0));
    expect += (nearest - c).norm() <= r;
  }
  const MapFileContent w = tiles.load_around(c, r);
  const std::size_t reads = tiles.tiles_read();
  EXPECT_EQ(tiles.load_around(c + Eigen::Vector2d(0.5, 0), r).cells.size(), expect);  // same tiles
  EXPECT_EQ(tiles.tiles_read(), reads);  // kept from the last window, not read again
  EXPECT_EQ(w.cells.size(), expect);
  EXPECT_GT(expect, 0u);
  EXPECT_LT(expect, whole.cells.size() / 2);
  for (const StoredCell& s : w.cells)
    EXPECT_LE((s.mean.head<2>() - c).norm(), r + 10.0 * std::sqrt(2.0));
  EXPECT_EQ(w.info.label_space, LabelSpace::geometric);
  const MapFileContent none = tiles.load_around({500, 500}, 10);
  EXPECT_TRUE(none.cells.empty());
  EXPECT_EQ(none.info.label_space, LabelSpace::geometric);
  EXPECT_THROW(write_map_tiles(dir / "t0", whole, 0.0), InvalidArgument);

  // A missing tile or a corrupt index is refused, naming the file.
  std::filesystem::remove(tdir / t.tiles.back().file);
  try {
    MapTiles bad(tdir);
    FAIL() << "accepted an index naming a missing tile";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(t.tiles.back().file), std::string::npos) << e.what();
  }
  std::ofstream(tdir / "tiles.yaml", std::ios::trunc) << "format: something-else\n";
  EXPECT_THROW(MapTiles{tdir}, FormatError);
}

namespace {

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expect_refused(const std::filesystem::path& tdir, const std::string& what,
                    const std::string& names) {
  try {
    MapTiles tiles(tdir);
    tiles.load_around({0, 0}, 1000.0);
    ADD_FAILURE() << "accepted " << what;
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(names), std::string::npos) << what << ": " << e.what();
  }
}

}  // namespace

TEST_F(MapFileTest, TileIndexIsChecksummedAndEachTileCheckedAgainstIt) {
  const MapFileContent whole = read_map_file(path);
  const auto tdir = dir / "tiles";
  const MapTilesInfo t = write_map_tiles(tdir, whole, 10.0);
  const std::string index = read_text(tdir / "tiles.yaml");
  ASSERT_NE(index.find("# crc32: "), std::string::npos);
  const auto restore = [&] { io::write_file_atomic(tdir / "tiles.yaml", index); };
  // One byte of the index changed, its last line cut, a line added: refused.
  std::string altered = index;
  altered[altered.find("tile_size_m: 10") + 13] = '2';
  io::write_file_atomic(tdir / "tiles.yaml", altered);
  expect_refused(tdir, "an altered tile size", "checksum mismatch");
  io::write_file_atomic(tdir / "tiles.yaml", index.substr(0, index.rfind("# crc32")));
  expect_refused(tdir, "an index without its checksum", "no checksum line");
  restore();
  // Another tile's file in a tile's place: both are whole map files, the checksum tells.
  std::filesystem::copy_file(tdir / t.tiles[0].file, tdir / t.tiles[1].file,
                             std::filesystem::copy_options::overwrite_existing);
  expect_refused(tdir, "a swapped tile file", "another tile's file");
  write_map_tiles(tdir, whole, 10.0);  // the same tiling again: the same bytes
  EXPECT_EQ(read_text(tdir / "tiles.yaml"), index);
  // A version-1 index (no checksums) is still read, and still checked: a tile listed twice, or a
  // tile size that does not fit the cells, is refused.
  std::string v1;
  std::istringstream lines(index.substr(0, index.rfind("# crc32")));
  for (std::string line; std::getline(lines, line);) {
    if (const auto at = line.find(", crc32:"); at != std::string::npos)
      line = line.substr(0, at) + "}";
    if (line == "version: 2") line = "version: 1";
    v1 += line + "\n";
  }
  io::write_file_atomic(tdir / "tiles.yaml", v1);
  EXPECT_EQ(MapTiles(tdir).load_around({0, 0}, 1000.0).cells.size(), whole.cells.size());
  std::string v1_twice = v1;
  const std::size_t first = v1.find("  - {");
  const std::string row = v1.substr(first, v1.find('\n', first) + 1 - first);
  v1_twice.insert(first, row);
  io::write_file_atomic(tdir / "tiles.yaml", v1_twice);
  EXPECT_THROW(MapTiles{tdir}, FormatError);
  std::string v1_size = v1;
  v1_size.replace(v1.find("tile_size_m: 10"), 15, "tile_size_m: 20");
  io::write_file_atomic(tdir / "tiles.yaml", v1_size);
  expect_refused(tdir, "a changed tile size", "lies outside tile");
}

TEST_F(MapFileTest, ATilingIsReplacedWholeOrNotAtAll) {
  const MapFileContent whole = read_map_file(path);
  const auto tdir = dir / "tiles";
  write_map_tiles(tdir, whole, 10.0);
  const MapTilesInfo coarse = write_map_tiles(tdir, whole, 20.0);  // over the old one
  const MapTiles tiles(tdir);
  EXPECT_EQ(tiles.info().tile_size_m, 20.0);
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(tdir)) files += e.is_regular_file();
  EXPECT_EQ(files, coarse.tiles.size() + 1);  // no tile of the old tiling left among the new
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find("ndtkit-"), std::string::npos) << e.path();
  // A folder that is not a tiling is not replaced.
  const auto other = dir / "other";
  std::filesystem::create_directories(other);
  std::ofstream(other / "notes.txt") << "mine\n";
  EXPECT_THROW(write_map_tiles(other, whole, 10.0), IoError);
  EXPECT_TRUE(std::filesystem::exists(other / "notes.txt"));
}

TEST(NdtMap, SampledBuildWeighsScansByAreaNotByPointCount) {
  // Two copies of one square metre of surface 0.3 m apart (poses that disagree with the scans):
  // a dense scan (100 x 100 points) and a sparse one (10 x 10, one point per 10 cm voxel). Then
  // the dense scan again.
  const ndtkit::test::TempDir dir("sampled_build");
  const io::KittiSequence seq =
      write_sequence(dir, {patch(100, 0.02), patch(10, 0.32), patch(100, 0.02)});
  NdtMapConfig every, sampled;
  every.sample_voxel_m = 0.0;
  sampled.sample_voxel_m = 0.1;
  const NdtMap a = build_ndt_map(seq, {0, 1, 2}, every, {.min_range_m = 0.5}, 2);
  const NdtMap b = build_ndt_map(seq, {0, 1, 2}, sampled, {.min_range_m = 0.5}, 2);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  // Every point: the dense copy outweighs the sparse one 200 : 1.
  EXPECT_EQ(a.cells()[0].count, 20100u);
  EXPECT_NEAR(a.cells()[0].mean.z(), 0.02 + 0.3 * 100.0 / 20100.0, 1e-6);
  // Sampled: each copy is 100 samples of 10 cm, and seeing a surface again adds nothing.
  EXPECT_EQ(b.cells()[0].count, 200u);
  EXPECT_NEAR(b.cells()[0].mean.z(), 0.17, 1e-6);
  EXPECT_NEAR(b.cells()[0].mean.x(), 10.5, 1e-6);
  // The same map for any thread count.
  const NdtMap b1 = build_ndt_map(seq, {0, 1, 2}, sampled, {.min_range_m = 0.5}, 1);
  EXPECT_EQ(b1.cells()[0].count, b.cells()[0].count);
  EXPECT_EQ(b1.cells()[0].mean, b.cells()[0].mean);
}

TEST(NdtMap, SequenceBuildDropsTransientClassesUnlessAskedToKeepThem) {
  // One labelled scan: a road patch (40) and, 2 m further, a car patch (10).
  PointCloud scan = patch(10, 0.02);
  scan.label.assign(scan.size(), 40);
  PointCloud car = patch(10, 0.02);
  car.label.assign(car.size(), 10);
  for (std::size_t i = 0; i < car.size(); ++i) {
    scan.push_back_from(car, i);
    scan.xyz.back().x() += 2.0f;
  }
  const ndtkit::test::TempDir dir("transient_build");
  const io::KittiSequence seq = write_sequence(dir, {scan});
  ASSERT_TRUE(seq.has_labels());
  const NdtMap dropped = build_ndt_map(seq, {0}, NdtMapConfig{}, {.min_range_m = 0.5}, 1);
  const NdtMap kept =
      build_ndt_map(seq, {0}, NdtMapConfig{}, {.min_range_m = 0.5, .drop_transient = false}, 1);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_NEAR(dropped.cells()[0].mean.x(), 10.5, 1e-6);
  EXPECT_EQ(kept.size(), 2u);
}

TEST(NdtMap, WeatherFilterKeepsSnowOfUnlabelledScansOutOfTheMap) {
  // One unlabelled scan: a dense square metre of surface at 10 m, and 300 "flakes" scattered
  // through the 4-8 m shell in front of it, on average 0.4 m apart (isolated returns).
  PointCloud scan = patch(30, 0.02);
  const std::size_t surface = scan.size();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> r(4.0, 8.0), a(-0.5, 0.5);
  for (int i = 0; i < 300; ++i) {
    const double d = r(rng), az = a(rng), el = 0.3 * a(rng);
    scan.xyz.emplace_back(static_cast<float>(d * std::cos(az) * std::cos(el)),
                          static_cast<float>(d * std::sin(az) * std::cos(el)),
                          static_cast<float>(d * std::sin(el)));
    scan.intensity.push_back(0.0f);
  }
  const ndtkit::test::TempDir dir("weather_build");
  const io::KittiSequence seq = write_sequence(dir, {scan});
  const ScanFilter plain{.min_range_m = 0.5};
  ScanFilter dror = plain;
  dror.weather_filter = true;
  EXPECT_EQ(load_map_scan(seq, 0, plain).size(), surface + 300);
  const PointCloud kept = load_map_scan(seq, 0, dror);
  // Every surface point stays (each has its neighbours 3 cm away); nearly every flake goes.
  EXPECT_GE(kept.size(), surface);
  EXPECT_LE(kept.size(), surface + 15);
  std::size_t on_surface = 0;
  for (const auto& p : kept.xyz) on_surface += p.x() > 10.0f;
  EXPECT_EQ(on_surface, surface);
  // The map builder uses the same loader: the removed flakes' voxels do not become cells.
  const std::size_t with_flakes = build_ndt_map(seq, {0}, NdtMapConfig{}, plain, 1).size();
  const std::size_t filtered = build_ndt_map(seq, {0}, NdtMapConfig{}, dror, 1).size();
  EXPECT_GT(with_flakes, 30u);  // the flakes fill dozens of 1 m voxels
  EXPECT_LE(filtered, 1 + kept.size() - surface);
}
