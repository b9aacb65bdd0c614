// SPDX-License-Identifier: BSD-3-Clause
// Map update on a synthetic scene cast analytically: ground, a far wall, a wall that is demolished
// between the drives, a wall that is built, and a car that drives past during the new drive.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/update/map_update.hpp"
#include "test_data.hpp"

using namespace ndtkit;
namespace fs = std::filesystem;

namespace {

/// An axis-aligned box; a ray hits its first face.
struct Box {
  Eigen::Vector3d lo, hi;
  std::optional<double> hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double t0 = 0.0, t1 = 1e9;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        if (o[a] < lo[a] || o[a] > hi[a]) return std::nullopt;
        continue;
      }
      double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 > t1 || t0 <= 0.0) return std::nullopt;
    return t0;
  }
};

const Box kGround{{-100, -100, -2.0}, {100, 100, -1.8}};
const Box kFarWall{{29.8, -30, -1.8}, {30.0, 30, 4.0}};
const Box kDemolished{{14.8, -4, -1.8}, {15.0, 4, 2.0}};  // only in the old scene
const Box kBuilt{{0.0, 7.8, -1.8}, {12.0, 8.0, 2.0}};     // only in the new scene

/// A 32-beam (-22..+12 deg), 720-column scan from `origin` of the boxes.
PointCloud cast(const Eigen::Vector3d& origin, const std::vector<Box>& boxes) {
  PointCloud c;
  for (int b = 0; b < 32; ++b) {
    const double el = (-22.0 + 34.0 * b / 31.0) * M_PI / 180.0;  // -22..+12 deg
    for (int j = 0; j < 720; ++j) {
      const double az = 2.0 * M_PI * j / 720.0;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      double best = 60.0;
      for (const Box& box : boxes) {
        if (const auto t = box.hit(origin, d); t && *t < best) best = *t;
      }
      if (best >= 60.0) continue;
      c.xyz.push_back((d * best).cast<float>());  // lidar frame: axes of the world
      c.intensity.push_back(0.3f);
    }
  }
  return c;
}

/// Writes a sequence of `n` scans along x (0.2 m apart, 10 Hz) in SemanticKITTI layout; with
/// `labels`, every point is labelled `building` (50).
void write_sequence(const fs::path& dir, int n, bool new_scene, bool labels = false) {
  fs::create_directories(dir / "velodyne");
  if (labels) fs::create_directories(dir / "labels");
  std::vector<Eigen::Isometry3d> poses;
  std::string times;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d origin(0.2 * i, 0.0, 0.0);
    std::vector<Box> boxes{kGround, kFarWall, new_scene ? kBuilt : kDemolished};
    if (new_scene) {  // a car crossing in front at 4.5 m/s, short of the new wall
      const double y = -12.0 + 0.45 * i;
      boxes.push_back(Box{{8.0, y, -1.8}, {12.5, y + 1.8, -0.3}});
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = origin;
    poses.push_back(T);
    const PointCloud scan = cast(origin, boxes);
    io::write_kitti_bin(dir / "velodyne" / fmt::format("{:06d}.bin", i), scan);
    if (labels) {
      io::write_labels(dir / "labels" / fmt::format("{:06d}.label", i),
                       std::vector<std::uint32_t>(scan.size(), 50));
    }
    times += fmt::format("{:.6f}\n", 0.1 * i);
  }
  io::write_kitti_poses(dir / "poses.txt", poses);
  io::write_file_atomic(dir / "times.txt", times);
  io::write_file_atomic(dir / "calib.txt", std::string_view("Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n"));
}

/// Inside the box (grown by margin) and clear of the ground's voxels.
bool inside(const Eigen::Vector3d& p, const Box& b, double margin) {
  return p.z() > -1.0 && (p.array() >= b.lo.array() - margin).all() &&
         (p.array() <= b.hi.array() + margin).all();
}

}  // namespace

TEST(MapUpdate, RemovesDemolishedAddsBuiltAndIgnoresTheMovingCar) {
  const test::TempDir root("update");
  write_sequence(root / "old", 40, false);
  write_sequence(root / "new", 40, true);
  const io::KittiSequence old_seq(root / "old"), new_seq(root / "new");
  std::vector<std::size_t> frames(40);
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = i;
  map::NdtMapConfig mc;
  map::NdtMap old_map(mc);
  for (const std::size_t i : frames) old_map.insert(old_seq.scan(i), old_seq.T_lidar0_lidar(i));
  const map::MapFileContent old = map::to_map_file_content(old_map);

  update::MapUpdateConfig cfg;
  cfg.num_threads = 1;
  update::MapUpdateReport rep;
  map::ScanFilter filter;
  const map::MapFileContent updated = update::update_map(old, new_seq, frames, cfg, filter, &rep);

  std::size_t demolished_before = 0, demolished_after = 0, built_after = 0, car = 0, far_after = 0;
  for (const auto& c : old.cells)
    demolished_before += inside(c.mean.cast<double>(), kDemolished, 0.3);
  for (const auto& c : updated.cells) {
    const Eigen::Vector3d m = c.mean.cast<double>();
    demolished_after += inside(m, kDemolished, 0.3);
    built_after += inside(m, kBuilt, 0.3);
    far_after += inside(m, kFarWall, 0.3);
    car += m.x() > 7.5 && m.x() < 13.0 && m.z() > -1.5 && m.z() < 0.0 && std::abs(m.y()) < 7.0 &&
           !inside(m, kBuilt, 0.3);
  }
  std::printf(
      "demolished %zu -> %zu, built %zu, far wall %zu, removed %zu added %zu transient %zu\n",
      demolished_before, demolished_after, built_after, far_after, rep.removed, rep.added,
      rep.rejected_transient);
  ASSERT_GT(demolished_before, 20u);
  EXPECT_LT(demolished_after, demolished_before / 10) << "the demolished wall must disappear";
  EXPECT_GT(built_after, 20u) << "the new wall must be added";
  EXPECT_EQ(car, 0u) << "the moving car must leave no cells";
  EXPECT_GT(far_after, 50u);
  EXPECT_EQ(rep.cells_after, updated.cells.size());
  EXPECT_EQ(rep.removed + rep.kept, rep.cells_before);
  EXPECT_GE(rep.added, built_after / 2);
  EXPECT_GT(rep.rejected_transient, 0u);
}

TEST(MapUpdate, NewCellsTakeTheScansClassesOnlyInTheMapsLabelSpace) {
  // An EA-NDT map updated with labelled scans: the new wall's cells carry the scans' class in a
  // semantic map, and no class in a map of the geometric labeller's classes (whose 50 means
  // "planar", not "building"). The old cells keep their labels either way.
  const test::TempDir root("update_labels");
  write_sequence(root / "old", 40, false);
  write_sequence(root / "new", 40, true, true);
  const io::KittiSequence old_seq(root / "old"), new_seq(root / "new");
  std::vector<std::size_t> frames(40);
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = i;
  map::NdtMap old_map{map::NdtMapConfig{}};
  for (const std::size_t i : frames) old_map.insert(old_seq.scan(i), old_seq.T_lidar0_lidar(i));
  map::MapFileContent old = map::to_map_file_content(old_map);
  old.info.type = map::MapType::ea_ndt;
  for (auto& c : old.cells) c.label = 40;
  update::MapUpdateConfig cfg;
  cfg.num_threads = 1;
  map::ScanFilter filter;
  filter.keep_labels = true;
  const auto new_wall_labels = [&](map::LabelSpace space) {
    old.info.label_space = space;
    update::MapUpdateReport rep;
    const map::MapFileContent out = update::update_map(old, new_seq, frames, cfg, filter, &rep);
    EXPECT_EQ(out.info.label_space, space);
    std::map<std::uint32_t, std::size_t> labels;
    for (std::size_t i = out.cells.size() - rep.added; i < out.cells.size(); ++i) {
      if (inside(out.cells[i].mean, kBuilt, 0.3))
        ++labels[map::unpack_label_vector(out.cells[i].label).top()];
    }
    for (std::size_t i = 0; i + rep.added < out.cells.size(); ++i)
      EXPECT_EQ(out.cells[i].label, 40u);
    return labels;
  };
  const auto semantic = new_wall_labels(map::LabelSpace::semantic);
  const auto geometric = new_wall_labels(map::LabelSpace::geometric);
  ASSERT_EQ(semantic.size(), 1u);
  EXPECT_EQ(semantic.begin()->first, 50u);
  EXPECT_GT(semantic.begin()->second, 20u);
  ASSERT_EQ(geometric.size(), 1u);
  EXPECT_EQ(geometric.begin()->first, 0u);
  EXPECT_EQ(geometric.begin()->second, semantic.begin()->second);
}
