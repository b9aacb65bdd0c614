// SPDX-License-Identifier: BSD-3-Clause
// The compact cell encoding of map files (version 3): tolerances, byte-identical re-encoding,
// damage refused, tiles; and the geodetic origin of version 4.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "map/map_file_damage.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/tiles.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::map;

namespace {

/// Cells as maps hold them: flat ground, walls, poles and blobs at random places and
/// orientations, counts over four decades, intensities of a 0..255 sensor, two-class labels.
MapFileContent random_map(MapType type, unsigned seed, std::size_t n = 3000) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MapFileContent m;
  m.info.type = type;
  m.info.cell_size_m = 1.0;
  m.info.origin = Eigen::Vector3d(412.0, -37.0, 3.0);
  m.info.label_space = type == MapType::ea_ndt ? LabelSpace::semantic : LabelSpace::unstated;
  for (std::size_t i = 0; i < n; ++i) {
    StoredCell c;
    c.mean = m.info.origin + Eigen::Vector3d(60 * u(rng), 60 * u(rng), 4 * u(rng));
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    const int shape = static_cast<int>(i % 4);  // ground on the axes, the others at random
    const Eigen::Matrix3d R = shape == 0 ? Eigen::Matrix3d::Identity() : q.toRotationMatrix();
    const Eigen::Vector3d lambda = shape == 0   ? Eigen::Vector3d(0.08, 0.08, 1e-4)
                                   : shape == 1 ? Eigen::Vector3d(0.1, 0.03, 2e-4)
                                   : shape == 2 ? Eigen::Vector3d(0.2, 3e-3, 2e-3)
                                                : Eigen::Vector3d(0.05, 0.04, 0.03);
    c.cov = pack_cov(
        R *
        lambda.cwiseProduct(Eigen::Vector3d(1 + 0.3 * u(rng), 1 + 0.3 * u(rng), 1 + 0.3 * u(rng)))
            .asDiagonal() *
        R.transpose());
    c.count = 5 + static_cast<std::uint32_t>(std::exp(9.0 * (0.5 + 0.5 * u(rng))));
    c.intensity = static_cast<float>(127.5 + 127.5 * u(rng));
    if (type == MapType::ea_ndt) {
      c.label = pack_label_vector({static_cast<std::uint8_t>(40 + i % 3),
                                   i % 5 == 0 ? std::uint8_t{50} : std::uint8_t{0},
                                   i % 5 == 0 ? 0.7f : 1.0f, i % 5 == 0 ? 0.3f : 0.0f});
    }
    m.cells.push_back(c);
  }
  return m;
}

using test::io_bytes;

/// The cell of `cells` nearest to `mean` (cells are written sorted, not in their given order).
const StoredCell& nearest(const std::vector<StoredCell>& cells, const Eigen::Vector3d& mean) {
  return *std::min_element(cells.begin(), cells.end(), [&](const auto& a, const auto& b) {
    return (a.mean - mean).squaredNorm() < (b.mean - mean).squaredNorm();
  });
}

}  // namespace

TEST(CompactMapFile, EveryFieldIsWithinItsStatedTolerance) {
  const ndtkit::test::TempDir dir{"compact"};
  const MapFileContent m = random_map(MapType::ea_ndt, 1);
  write_map_file(dir.path() / "m.ndtmap", m);
  const MapFileContent back = read_map_file(dir.path() / "m.ndtmap");
  const MapEncoding& e = back.info.encoding;
  ASSERT_EQ(back.info.version, 3u);
  ASSERT_EQ(e.kind, MapEncodingKind::compact);
  ASSERT_EQ(back.cells.size(), m.cells.size());
  const double mean_tol = e.mean_tolerance_m(1.0) + 1e-9;
  // A quaternion component off by t turns the frame by at most about 8 t (cell_codec.hpp).
  const double angle_tol = 8.0 * e.rotation_tolerance();
  for (const StoredCell& a : m.cells) {
    const StoredCell& b = nearest(back.cells, a.mean);
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(a.mean[k] - b.mean[k]), mean_tol);
    EXPECT_EQ(a.count, b.count);
    EXPECT_EQ(a.label, b.label);
    EXPECT_LE(std::abs(a.intensity - b.intensity), 255.0 / 255.0 + 1e-6);  // step 1 for 0..255
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ea(unpack_cov(a.cov)),
        eb(unpack_cov(b.cov));
    for (int k = 0; k < 3; ++k) {
      const double la = ea.eigenvalues()[k], lb = eb.eigenvalues()[k];
      EXPECT_LE(std::abs(lb / la - 1.0), e.eigen_tolerance() + 1e-4) << "eigenvalue " << k;
    }
    // The normal (smallest eigenvector) where it stands apart from the other two.
    if (ea.eigenvalues()[1] > 3.0 * ea.eigenvalues()[0]) {
      const double c = std::abs(ea.eigenvectors().col(0).dot(eb.eigenvectors().col(0)));
      EXPECT_LE(std::acos(std::min(1.0, c)), angle_tol);
    }
  }
}

TEST(CompactMapFile, AMapReEncodedIsByteIdentical) {
  const ndtkit::test::TempDir dir{"compact"};
  for (const MapType type : {MapType::ndt, MapType::ea_ndt}) {
    MapFileContent m = random_map(type, 2 + static_cast<unsigned>(type));
    m.cells[7].intensity = -3.5f;            // a negative intensity: bfloat16 codes
    m.info.encoding.cells_per_block = 1000;  // several blocks
    write_map_file(dir.path() / "a.ndtmap", m);
    const MapFileContent once = read_map_file(dir.path() / "a.ndtmap");
    EXPECT_EQ(once.info.encoding.cells_per_block, 1000u);
    write_map_file(dir.path() / "b.ndtmap", once);
    EXPECT_EQ(io_bytes(dir.path() / "a.ndtmap"), io_bytes(dir.path() / "b.ndtmap"));
    const MapFileContent twice = read_map_file(dir.path() / "b.ndtmap");
    ASSERT_EQ(twice.cells.size(), once.cells.size());
    for (std::size_t i = 0; i < once.cells.size(); ++i) {
      EXPECT_EQ(twice.cells[i].mean, once.cells[i].mean);
      EXPECT_EQ(twice.cells[i].cov, once.cells[i].cov);
      EXPECT_EQ(twice.cells[i].intensity, once.cells[i].intensity);
    }
    EXPECT_EQ(nearest(once.cells, m.cells[7].mean).intensity, -3.5f);
  }
}

TEST(CompactMapFile, IsSmallerThanRawAndRawStillWritesVersionTwo) {
  const ndtkit::test::TempDir dir{"compact"};
  MapFileContent m = random_map(MapType::ndt, 3);
  write_map_file(dir.path() / "c.ndtmap", m);
  m.info.encoding.kind = MapEncodingKind::raw;
  write_map_file(dir.path() / "r.ndtmap", m);
  const MapFileInfo c = read_map_file(dir.path() / "c.ndtmap").info;
  const MapFileInfo r = read_map_file(dir.path() / "r.ndtmap").info;
  EXPECT_EQ(r.version, 2u);
  EXPECT_EQ(r.encoding.kind, MapEncodingKind::raw);
  EXPECT_EQ(c.cell_bytes, 44u);  // the Eq. 8 figure, whatever the encoding
  EXPECT_EQ(r.file_bytes, kMapHeaderBytes + r.frame.size() + 44 * m.cells.size());
  EXPECT_LT(c.file_bytes, r.file_bytes / 2);
}

TEST(CompactMapFile, ACutOrFlippedFileIsRefusedNamingIt) {
  const ndtkit::test::TempDir dir{"compact"};
  const auto path = dir.path() / "m.ndtmap";
  write_map_file(path, random_map(MapType::ea_ndt, 4, 400));
  std::vector<std::size_t> positions;  // the header byte by byte, then every 7th
  const std::size_t size = std::filesystem::file_size(path);
  for (std::size_t i = 0; i < size; i += (i < kMapHeaderBytesV3 + 8 ? 1 : 7))
    positions.push_back(i);
  test::expect_every_damage_refused(path, positions, {0x01, 0x80});
}

TEST(CompactMapFile, BadEncodingSettingsAndUnencodableCellsAreRefused) {
  const ndtkit::test::TempDir dir{"compact"};
  MapFileContent m = random_map(MapType::ndt, 5, 50);
  m.info.encoding.mean_levels = 1;
  EXPECT_THROW(write_map_file(dir.path() / "m.ndtmap", m), InvalidArgument);  // names the file
  m.info.encoding = {};
  m.cells[3].mean.x() += 3e6;  // 3000 km from the origin: more than 2^20 voxels of 1 m
  EXPECT_THROW(write_map_file(dir.path() / "m.ndtmap", m), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "m.ndtmap"));
  EXPECT_EQ(map_encoding_kind_from_string("raw"), MapEncodingKind::raw);
  EXPECT_THROW(map_encoding_kind_from_string("zip"), ConfigError);
}

TEST(CompactMapFile, TilesOfACompactMapHoldItsCellsInTheirTiles) {
  const ndtkit::test::TempDir dir{"compact"};
  const MapFileContent m = random_map(MapType::ea_ndt, 6);
  write_map_tiles(dir.path() / "tiles", m, 20.0);  // borders every 20 voxels
  MapTiles tiles(dir.path() / "tiles");
  const MapFileContent all = tiles.load_around(m.info.origin.head<2>(), 1000.0);
  const std::vector<StoredCell> expected = quantised_cells(m.cells, m.info);
  ASSERT_EQ(all.cells.size(), expected.size());
  for (const StoredCell& c : expected) {
    EXPECT_EQ(nearest(all.cells, c.mean).mean, c.mean);
  }
}

// A map placed on Earth is written in version 4 with its origin, raw or compact, and its tiles
// keep it; a map without one is the same bytes as before (version 3 or 2). Every damaged byte
// of the longer header is refused, and so is a tile whose origin is not its index's.
TEST(MapFileVersion4, KeepsTheGeodeticOriginInFilesAndTiles) {
  const ndtkit::test::TempDir dir{"geodetic"};
  MapFileContent m = random_map(MapType::ndt, 7, 300);
  write_map_file(dir.path() / "plain.ndtmap", m);
  const io::Geodetic origin{60.4518, 22.2666, 25.5};
  m.info.geodetic_origin = origin;
  for (const MapEncodingKind kind : {MapEncodingKind::compact, MapEncodingKind::raw}) {
    m.info.encoding.kind = kind;
    const auto path = dir.path() / fmt::format("geo_{}.ndtmap", to_string(kind));
    write_map_file(path, m);
    const MapFileContent r = read_map_file(path);
    EXPECT_EQ(r.info.version, 4u);
    EXPECT_EQ(r.info.encoding.kind, kind);
    EXPECT_EQ(r.info.geodetic_origin, origin);
    EXPECT_EQ(r.cells.size(), m.cells.size());
    std::vector<std::size_t> header;
    for (std::size_t i = 0; i < kMapHeaderBytesV4 + 4; ++i) header.push_back(i);
    test::expect_every_damage_refused(path, header, {0x01, 0x80});
  }
  const MapFileContent plain = read_map_file(dir.path() / "plain.ndtmap");
  EXPECT_EQ(plain.info.version, 3u);
  EXPECT_FALSE(plain.info.geodetic_origin);
  m.info.geodetic_origin = io::Geodetic{95.0, 0.0, 0.0};
  EXPECT_THROW(write_map_file(dir.path() / "bad.ndtmap", m), InvalidArgument);

  m.info.geodetic_origin = origin;
  m.info.encoding.kind = MapEncodingKind::compact;
  const MapTilesInfo t = write_map_tiles(dir.path() / "tiles", m, 20.0);
  EXPECT_EQ(t.geodetic_origin, origin);
  MapTiles tiles(dir.path() / "tiles");
  EXPECT_EQ(tiles.info().geodetic_origin, origin);
  EXPECT_EQ(tiles.load_around(m.info.origin.head<2>(), 1000.0).info.geodetic_origin, origin);
  // A tile of another map's placement, put under this index, is refused.
  MapFileContent other = read_map_file(dir.path() / "tiles" / t.tiles[0].file);
  other.info.geodetic_origin = io::Geodetic{60.0, 22.0, 0.0};
  write_map_file(dir.path() / "tiles" / t.tiles[0].file, other);
  MapTiles again(dir.path() / "tiles");
  EXPECT_THROW(again.load_around(m.info.origin.head<2>(), 1000.0), FormatError);
}
