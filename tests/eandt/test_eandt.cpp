// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <tuple>

#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/eandt/cluster.hpp"
#include "ndtkit/eandt/geometric_labeller.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::eandt;
namespace cls = ndtkit::sim::cls;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct TrueWall {
  Eigen::Vector3d normal, point;
};
struct TruePole {
  Eigen::Vector2d axis;
  double radius;
  std::uint16_t semantic;
};

/// A small scene of known geometry: ground, two walls and a fence at known orientations, poles
/// and a trunk of known radii, and a parked car (a dropped class).
struct Scene {
  sim::World world;
  std::vector<TrueWall> walls;  // building and fence
  std::vector<TruePole> poles;
};

Scene make_scene() {
  Scene s;
  auto& w = s.world;
  const auto road = w.add_surface({cls::road, 1, 0.2f});
  w.add_quad({-30, -30, 0}, {30, -30, 0}, {30, 30, 0}, {-30, 30, 0}, road);
  const auto wall = [&](double yaw_deg, Eigen::Vector3d p, double half_len, double height,
                        std::uint16_t semantic, std::uint16_t inst) {
    const Eigen::Vector3d n(std::cos(yaw_deg * kDeg), std::sin(yaw_deg * kDeg), 0.0);
    const Eigen::Vector3d t(-n.y(), n.x(), 0.0);
    const auto sf = w.add_surface({semantic, inst, 0.6f});
    const Eigen::Vector3d a = p - half_len * t, b = p + half_len * t, up(0, 0, height);
    w.add_quad(a, b, b + up, a + up, sf);
    s.walls.push_back({n, p});
  };
  wall(200.0, {14, 3, 0}, 9.0, 6.0, cls::building, 2);
  wall(-80.0, {-2, 15, 0}, 8.0, 5.0, cls::building, 3);
  wall(65.0, {-6, -12, 0}, 6.0, 1.5, cls::fence, 4);
  const auto pole = [&](double x, double y, double r, double h, std::uint16_t semantic,
                        std::uint16_t inst) {
    w.add_cylinder({Eigen::Vector2d(x, y), r, 0.0, h, w.add_surface({semantic, inst, 0.5f})});
    s.poles.push_back({Eigen::Vector2d(x, y), r, semantic});
  };
  pole(6, 6, 0.08, 5.0, cls::pole, 5);
  pole(-8, -3, 0.15, 6.0, cls::pole, 6);
  pole(4, -8, 0.25, 4.0, cls::pole, 7);
  pole(-9, 7, 0.30, 3.0, cls::trunk, 8);
  w.add_box({2, 4, 0.75}, {2.0, 0.9, 0.75}, 0.3, w.add_surface({cls::car, 9, 0.7f}));
  return s;
}

/// Labelled sweeps from a few static poses, in the world frame.
SemanticVoxels scan_scene(const Scene& s, double voxel_m,
                          std::vector<PointCloud>* clouds = nullptr) {
  const sim::Raycaster rc(s.world);
  sim::LidarModel lidar = sim::LidarModel::hdl64();
  lidar.columns = 1200;
  SemanticVoxels v(voxel_m);
  std::mt19937_64 rng(7);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 1.8), Eigen::Vector3d(3, -2, 1.8),
                                   Eigen::Vector3d(-3, 3, 1.8), Eigen::Vector3d(0, -5, 1.8)}) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = p;
    const PointCloud c = sim::simulate_sweep(
        rc, s.world, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, sim::Weather{}, rng);
    PointCloud world = transformed(c, T, "world");
    v.insert(world);
    if (clouds) clouds->push_back(std::move(world));
  }
  return v;
}

double distance_to_wall(const TrueWall& w, const Eigen::Vector3d& p) {
  return std::abs(w.normal.dot(p - w.point));
}

}  // namespace

TEST(LabelVector, PackUnpackAndSimilarity) {
  const map::LabelVector v{50, 70, 0.75f, 0.25f};
  const map::LabelVector u = map::unpack_label_vector(map::pack_label_vector(v));
  EXPECT_EQ(u.class_a, 50);
  EXPECT_EQ(u.class_b, 70);
  EXPECT_NEAR(u.share_a, 0.75f, 0.5f / 255);
  EXPECT_NEAR(u.share_b, 0.25f, 0.5f / 255);
  const map::LabelVector one_hot{50, 0, 1.0f, 0.0f}, other{80, 0, 1.0f, 0.0f};
  EXPECT_FLOAT_EQ(one_hot.similarity(one_hot), 1.0f);
  EXPECT_FLOAT_EQ(one_hot.similarity(other), 0.0f);
  EXPECT_NEAR(one_hot.similarity(v), 0.75f / std::sqrt(0.75f * 0.75f + 0.25f * 0.25f), 1e-6);
  EXPECT_FLOAT_EQ(map::LabelVector{}.similarity(other), 1.0f);  // unlabelled matches all
  std::array<std::uint32_t, 256> hist{};
  hist[50] = 6;
  hist[70] = 3;
  hist[40] = 1;
  const map::LabelVector h = map::label_vector_from_histogram(hist);
  EXPECT_EQ(h.class_a, 50);
  EXPECT_EQ(h.class_b, 70);
  EXPECT_FLOAT_EQ(h.share_a, 0.6f);
}

TEST(Cluster, EuclideanClustersEqualBruteForceComponents) {
  // A flat slab at positive coordinates, and a full 3-D cloud around the origin (negative
  // coordinates, neighbours in every row of the sweep).
  for (const auto& [lo, hi, z_scale, n] :
       {std::tuple{0.0, 6.0, 0.3, 600}, std::tuple{-2.5, 2.5, 1.0, 900}}) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(lo, hi);
    std::vector<Eigen::Vector3d> p(static_cast<std::size_t>(n));
    for (auto& x : p) x = {u(rng), u(rng), z_scale * u(rng)};
    const double d = 0.35;
    const Clusters c = euclidean_clusters(p, {}, d, 1);
    // Brute force: same cluster iff connected by a chain of pairs within d.
    std::vector<int> comp(p.size(), -1);
    int count = 0;
    for (std::size_t s = 0; s < p.size(); ++s) {
      if (comp[s] >= 0) continue;
      std::vector<std::size_t> stack{s};
      comp[s] = count;
      while (!stack.empty()) {
        const std::size_t i = stack.back();
        stack.pop_back();
        for (std::size_t j = 0; j < p.size(); ++j) {
          if (comp[j] < 0 && (p[i] - p[j]).norm() <= d) {
            comp[j] = count;
            stack.push_back(j);
          }
        }
      }
      ++count;
    }
    EXPECT_EQ(c.count, count);
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = i + 1; j < p.size(); ++j)
        ASSERT_EQ(c.id[i] == c.id[j], comp[i] == comp[j]) << lo << ": " << i << " " << j;
    // Minimum weight drops small clusters and numbers the rest densely.
    const Clusters big = euclidean_clusters(p, {}, d, 20);
    for (const int id : big.id) EXPECT_LT(id, big.count);
  }
}

TEST(Cluster, KMeansAssignsEveryElementToItsNearestCentre) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::vector<Eigen::Vector3d> p(3000);
  std::vector<double> w(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] = {u(rng), u(rng), 0.0};
    w[i] = 1.0 + (i % 3);
  }
  std::mt19937_64 r(1);
  const KMeans km = kmeans_pp(p, w, 40, 50, 1.0, r);
  ASSERT_EQ(km.centres.size(), 40u);
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    double best = 1e300;
    for (const auto& c : km.centres) best = std::min(best, (p[i] - c).squaredNorm());
    wrong += (p[i] - km.centres[km.assignment[i]]).squaredNorm() > best + 1e-12;
  }
  EXPECT_LT(wrong, p.size() / 1000 + 1);  // the 1-in-1000 convergence rule
  std::mt19937_64 r2(1);
  EXPECT_EQ(kmeans_pp(p, w, 40, 50, 1.0, r2).assignment, km.assignment);  // deterministic
}

TEST(Primitives, CylinderFitOnCoarseVoxelsRecoversTheRadius) {
  // Half-visible poles sampled densely with 1 cm noise, averaged into 10 cm voxels: the moment fit
  // has no inward bias however few voxels a thin pole covers.
  for (const double r : {0.05, 0.1, 0.3}) {
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::uniform_real_distribution<double> ang(-1.4, 1.4), h(0.0, 4.0);
    SemanticVoxels v(0.1);
    PointCloud c;
    for (int i = 0; i < 20000; ++i) {
      const double a = ang(rng), rr = r + noise(rng);
      c.xyz.emplace_back(static_cast<float>(2 + rr * std::cos(a)),
                         static_cast<float>(1 + rr * std::sin(a)), static_cast<float>(h(rng)));
      c.intensity.push_back(0.f);
    }
    v.insert(c);
    CylinderModel cyl;
    ASSERT_TRUE(fit_cylinder(v.classes().at(0).stats, cyl)) << r;
    EXPECT_NEAR(cyl.radius, r, 0.005) << r;
    EXPECT_NEAR(cyl.point.x() + cyl.axis.x() * 0, 2.0, 0.01);
    EXPECT_GT(std::abs(cyl.axis.z()), std::cos(0.5 * kDeg));
  }
}

TEST(Primitives, BothAlphaReadingsAcceptTheIdealPlane) {
  Plane pl;  // z = 0
  PlaneParams p;
  p.distance_m = 0.15;
  for (const AlphaReading reading : {AlphaReading::max_angle, AlphaReading::pcl_weight}) {
    p.reading = reading;
    p.update_derived();
    EXPECT_TRUE(is_plane_inlier(pl, {1, 2, 0.05}, {0, 0, 1}, p));
    EXPECT_FALSE(is_plane_inlier(pl, {1, 2, 0.2}, {0, 0, 1}, p));  // too far
    EXPECT_FALSE(is_plane_inlier(pl, {1, 2, 0.0}, {1, 0, 0}, p));  // normal at 90 deg
  }
  // They differ in between: a 30 deg normal at 5 cm passes the 45 deg gate but not PCL's weight
  // (0.785 * 0.52 + 0.215 * 0.05 = 0.42 > 0.15).
  const Eigen::Vector3d n30(std::sin(30 * kDeg), 0, std::cos(30 * kDeg));
  p.reading = AlphaReading::max_angle;
  EXPECT_TRUE(is_plane_inlier(pl, {0, 0, 0.05}, n30, p));
  // ...and PCL's test, evaluated directly, agrees with the shortcut at every angle and distance.
  p.reading = AlphaReading::pcl_weight;
  for (double a = 0.0; a < 0.4; a += 0.003) {
    for (double dz = 0.0; dz < 0.15; dz += 0.01) {
      const Eigen::Vector3d n(std::sin(a), 0, std::cos(a));
      const bool direct = std::abs(p.alpha * a + (1 - p.alpha) * dz) < p.distance_m;
      EXPECT_EQ(is_plane_inlier(pl, {0, 0, dz}, n, p), direct) << a << " " << dz;
    }
  }
  p.reading = AlphaReading::pcl_weight;
  EXPECT_FALSE(is_plane_inlier(pl, {0, 0, 0.05}, n30, p));
}

class SimulatedScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene(make_scene());
    voxels_ = new SemanticVoxels(scan_scene(*scene_, 0.1));
  }
  static void TearDownTestSuite() {
    delete voxels_;
    delete scene_;
  }
  static Scene* scene_;
  static SemanticVoxels* voxels_;
};
Scene* SimulatedScene::scene_ = nullptr;
SemanticVoxels* SimulatedScene::voxels_ = nullptr;

TEST_F(SimulatedScene, PlanesAndPolesMatchTheTrueGeometry) {
  for (const AlphaReading reading : {AlphaReading::max_angle, AlphaReading::pcl_weight}) {
    EaNdtConfig cfg;
    cfg.alpha_reading = reading;
    EaNdtReport rep;
    const EaNdtMap m = build_ea_ndt(*voxels_, cfg, 2, &rep);
    SCOPED_TRACE(reading == AlphaReading::max_angle ? "max_angle" : "pcl_weight");
    std::size_t wall_planes = 0, cylinders = 0;
    std::vector<int> wall_seen(scene_->walls.size(), 0), pole_seen(scene_->poles.size(), 0);
    for (const PrimitiveInfo& p : m.primitives) {
      if (p.type == PrimitiveType::plane &&
          (p.semantic == cls::building || p.semantic == cls::fence) && p.points > 2000) {
        // Its true wall: the one of the nearest orientation (the walls differ by >= 45 deg).
        double best = 1e9;
        std::size_t k = 0;
        for (std::size_t i = 0; i < scene_->walls.size(); ++i) {
          const double a =
              std::acos(std::min(1.0, std::abs(p.plane.normal.dot(scene_->walls[i].normal))));
          if (a < best) {
            best = a;
            k = i;
          }
        }
        EXPECT_LT(best, 1.0 * kDeg) << "plane normal " << p.plane.normal.transpose();
        ++wall_seen[k];
        ++wall_planes;
      }
      if (p.type == PrimitiveType::plane && p.semantic == cls::road && p.points > 2000) {
        EXPECT_GT(std::abs(p.plane.normal.z()), std::cos(1.0 * kDeg));
      }
      if (p.type == PrimitiveType::cylinder) {
        std::size_t k = 0;
        double best = 1e9;
        for (std::size_t i = 0; i < scene_->poles.size(); ++i) {
          const double d = (p.cylinder.point.head<2>() - scene_->poles[i].axis).norm();
          if (d < best) {
            best = d;
            k = i;
          }
        }
        EXPECT_LT(best, 0.05);
        EXPECT_EQ(p.semantic, scene_->poles[k].semantic);
        EXPECT_NEAR(p.cylinder.radius, scene_->poles[k].radius, 0.02)
            << "pole " << k << " of radius " << scene_->poles[k].radius;
        ++pole_seen[k];
        ++cylinders;
      }
    }
    for (std::size_t i = 0; i < wall_seen.size(); ++i) EXPECT_GE(wall_seen[i], 1) << "wall " << i;
    for (std::size_t i = 0; i < pole_seen.size(); ++i) EXPECT_EQ(pole_seen[i], 1) << "pole " << i;
    EXPECT_GT(rep.points_dropped_class, 1000u);  // the car
  }
}

TEST_F(SimulatedScene, EveryCellHasTheLabelOfTheSurfaceItLiesOn) {
  const EaNdtMap m = build_ea_ndt(*voxels_, EaNdtConfig{}, 1);
  ASSERT_GT(m.cells.size(), 100u);
  for (const EaCell& c : m.cells) {
    const map::LabelVector lv = map::unpack_label_vector(c.label);
    const Eigen::Vector3d& p = c.stats.mean;
    ASSERT_NE(lv.class_a, cls::car) << "a cell of a dropped class";
    EXPECT_FLOAT_EQ(lv.share_a, 1.0f);
    // The distance from the cell mean to the nearest surface of its own class is small.
    double d = 1e9;
    if (lv.class_a == cls::road) d = std::abs(p.z());
    for (std::size_t i = 0; i < scene_->walls.size(); ++i) {
      const std::uint16_t wc = i < 2 ? cls::building : cls::fence;
      if (wc == lv.class_a) d = std::min(d, distance_to_wall(scene_->walls[i], p));
    }
    for (const auto& pole : scene_->poles) {
      if (pole.semantic == lv.class_a) {
        d = std::min(d, std::abs((p.head<2>() - pole.axis).norm() - pole.radius));
      }
    }
    EXPECT_LT(d, 0.1) << "cell of class " << int(lv.class_a) << " at " << p.transpose();
  }
}

TEST_F(SimulatedScene, SameMapForAnyThreadCountAndAFileRoundTrip) {
  const EaNdtMap a = build_ea_ndt(*voxels_, EaNdtConfig{}, 1);
  const EaNdtMap b = build_ea_ndt(*voxels_, EaNdtConfig{}, 2);
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    ASSERT_EQ(a.cells[i].stats.mean, b.cells[i].stats.mean);
    ASSERT_EQ(a.cells[i].label, b.cells[i].label);
  }
  const test::TempDir dir("eandt_roundtrip");
  map::MapEncoding raw;  // the cells as built, in order (compact files: test_map_file_compact)
  raw.kind = map::MapEncodingKind::raw;
  save_ea_ndt_map(dir / "m.ndtmap", a, raw);
  const map::MapFileContent back = map::read_map_file(dir / "m.ndtmap");
  EXPECT_EQ(back.info.type, map::MapType::ea_ndt);
  EXPECT_EQ(back.info.cell_bytes, 48u);
  EXPECT_EQ(back.info.label_space, map::LabelSpace::semantic);  // the simulator's true labels
  EXPECT_EQ(back.info.file_bytes,
            map::kMapHeaderBytes + back.info.frame.size() + 48 * back.cells.size());
  ASSERT_EQ(back.cells.size(), a.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    EXPECT_LT((back.cells[i].mean - a.cells[i].stats.mean).norm(), 1e-5);
    EXPECT_EQ(back.cells[i].label, a.cells[i].label);
  }
}

TEST_F(SimulatedScene, GroundCellsOfTheirOwnSizeLeaveTheOtherCellsAlone) {
  EaNdtConfig seed, coarse;  // the seed's 1 m ground cells, and 2 m ones
  seed.ground_cell_size_m = 0.0;
  coarse.ground_cell_size_m = 2.0;
  const EaNdtMap a = build_ea_ndt(*voxels_, seed, 2);
  const EaNdtMap b = build_ea_ndt(*voxels_, coarse, 2);
  const auto split = [&](const EaNdtMap& m) {
    std::vector<Eigen::Vector3d> other;
    std::size_t ground = 0;
    for (const EaCell& c : m.cells) {
      const auto cls_a = map::unpack_label_vector(c.label).class_a;
      if (EaNdtConfig{}.groups.group_of(cls_a) == Group::ground) {
        ++ground;
      } else {
        other.push_back(c.stats.mean);
      }
    }
    return std::make_pair(ground, other);
  };
  const auto [ground_a, other_a] = split(a);
  const auto [ground_b, other_b] = split(b);
  // k = observed area / cell area (ROADVIEW D5.7 §3.2.4): a quarter of the ground cells, within
  // rounding per primitive.
  ASSERT_GT(ground_a, 100u);
  EXPECT_NEAR(static_cast<double>(ground_b) / ground_a, 0.25, 0.05) << ground_a << " " << ground_b;
  EXPECT_EQ(other_a, other_b);  // walls, fences and poles: the same cells
  // Every ground cell still lies on the road plane.
  for (const EaCell& c : b.cells) {
    if (map::unpack_label_vector(c.label).class_a == cls::road) {
      EXPECT_LT(std::abs(c.stats.mean.z()), 0.1);
    }
  }
  coarse.ground_cell_size_m = -1.0;
  EXPECT_THROW(coarse.validate(), ConfigError);
}

TEST_F(SimulatedScene, GeometricLabellerFindsGroundPolesAndWalls) {
  // Relabel everything (car included) geometrically and compare with the truth per voxel.
  std::vector<map::CellStats> stats;
  std::vector<std::uint16_t> truth;
  for (const auto& [c, cv] : voxels_->classes()) {
    stats.insert(stats.end(), cv.stats.begin(), cv.stats.end());
    truth.insert(truth.end(), cv.stats.size(), c);
  }
  const auto geo = label_geometric(stats);
  std::size_t ground_ok = 0, ground = 0, pole_ok = 0, pole = 0, wall_ok = 0, wall = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const std::size_t w = stats[i].count;
    if (truth[i] == cls::road) {
      ground += w;
      ground_ok += geo[i] == kGeoGround ? w : 0;
    } else if (truth[i] == cls::pole || truth[i] == cls::trunk) {
      // The 1 m base of a pole lies within the ground band; count the rest.
      if (stats[i].mean.z() < 0.3) continue;
      pole += w;
      pole_ok += geo[i] == kGeoPole ? w : 0;
    } else if (truth[i] == cls::building) {
      if (stats[i].mean.z() < 0.3) continue;
      wall += w;
      wall_ok += geo[i] == kGeoPlanar ? w : 0;
    }
  }
  EXPECT_GT(static_cast<double>(ground_ok) / ground, 0.98);
  EXPECT_GT(static_cast<double>(pole_ok) / pole, 0.9);
  EXPECT_GT(static_cast<double>(wall_ok) / wall, 0.9);
}

TEST(GeometricLabeller, FindsATrunkUnderItsCanopy) {
  // A tree as the simulator grows them: a 0.2 m trunk 3.5 m up into a 2.5 m canopy. Trunk and
  // canopy are one Euclidean cluster, 5 m wide: as a whole it is no pole.
  Scene s;
  auto& w = s.world;
  const auto road = w.add_surface({cls::road, 1, 0.2f});
  w.add_quad({-30, -30, 0}, {30, -30, 0}, {30, 30, 0}, {-30, 30, 0}, road);
  const double h = 3.0, r = 2.5;
  w.add_cylinder({Eigen::Vector2d(7, 2), 0.2, 0.0, h + 0.5, w.add_surface({cls::trunk, 2, 0.35f})});
  w.add_blob({7, 2, h + 0.8 * r}, {r, r, 0.8 * r}, 0.15, 11,
             w.add_surface({cls::vegetation, 3, 0.45f}));
  // VLS-128 sweeps (up to 15 deg up: the HDL-64's 2 deg do not reach the canopy) from 3 poses.
  const sim::Raycaster rc(w);
  sim::LidarModel lidar = sim::LidarModel::vls128();
  lidar.columns = 1200;
  SemanticVoxels v(0.1);
  std::mt19937_64 rng(7);
  for (const double x : {0.0, 4.0, 8.0}) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(x, -4.0, 1.8);
    const PointCloud c = sim::simulate_sweep(
        rc, w, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, sim::Weather{}, rng);
    v.insert(transformed(c, T, "world"));
  }
  std::vector<map::CellStats> stats;
  std::vector<std::uint16_t> truth;
  for (const auto& [c, cv] : v.classes()) {
    stats.insert(stats.end(), cv.stats.begin(), cv.stats.end());
    truth.insert(truth.end(), cv.stats.size(), c);
  }
  const auto pole_share = [&](const std::vector<std::uint16_t>& geo, std::uint16_t c) {
    double all = 0.0, pole = 0.0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      if (truth[i] != c || stats[i].mean.z() < 0.3) continue;  // the trunk's base is ground
      all += stats[i].count;
      pole += geo[i] == kGeoPole ? stats[i].count : 0.0;
    }
    return all > 0.0 ? pole / all : -1.0;
  };
  const auto geo = label_geometric(stats);
  EXPECT_GT(pole_share(geo, cls::trunk), 0.9);
  EXPECT_LT(pole_share(geo, cls::vegetation), 0.05);
  // Whole clusters only (no slices): the trunk goes with its canopy.
  GeometricLabellerConfig whole;
  whole.pole_slice_m = 0.0;
  EXPECT_LT(pole_share(label_geometric(stats, whole), cls::trunk), 0.1);
}

TEST_F(SimulatedScene, ACloudInTheMapFrameAggregatesLikeItsScans) {
  // The scene's sweeps (their parked car included) as one map-frame cloud, what ndtkit georef
  // writes.
  std::vector<PointCloud> sweeps;
  const SemanticVoxels from_scans = scan_scene(*scene_, 0.1, &sweeps);
  PointCloud cloud;
  cloud.frame = "map";
  for (const PointCloud& c : sweeps) {
    cloud.xyz.insert(cloud.xyz.end(), c.xyz.begin(), c.xyz.end());
    cloud.intensity.insert(cloud.intensity.end(), c.intensity.begin(), c.intensity.end());
    cloud.label.insert(cloud.label.end(), c.label.begin(), c.label.end());
  }
  const std::size_t n = cloud.size();
  const std::size_t n_car =
      std::count_if(cloud.label.begin(), cloud.label.end(),
                    [](std::uint32_t l) { return Label::semantic(l) == sim::cls::car; });
  ASSERT_GT(n_car, 100u);
  const SemanticVoxels truth = aggregate_cloud(cloud, EaNdtConfig{}, Labeller::truth);
  EXPECT_FALSE(truth.classes().contains(sim::cls::car));  // dropped per point, as from scans
  EXPECT_EQ(truth.points(), n - n_car);
  ASSERT_EQ(truth.classes().size() + 1, from_scans.classes().size());
  for (const auto& [c, cv] : truth.classes())
    EXPECT_EQ(cv.keys.size(), from_scans.classes().at(c).keys.size()) << c;
  EXPECT_EQ(truth.label_space(), map::LabelSpace::semantic);

  // The geometric labeller ignores the labels (the car's points stay in the map's input).
  const SemanticVoxels geo = aggregate_cloud(cloud, EaNdtConfig{}, Labeller::geometric);
  EXPECT_EQ(geo.label_space(), map::LabelSpace::geometric);
  EXPECT_EQ(geo.points(), n);
  cloud.label.clear();
  EXPECT_THROW(aggregate_cloud(cloud, EaNdtConfig{}, Labeller::truth), InvalidArgument);

  // The map keeps the cloud's frame in its file.
  EaNdtMap m = build_ea_ndt(truth, EaNdtConfig{}, 2);
  m.frame = "map";
  const test::TempDir dir("eandt_cloud");
  save_ea_ndt_map(dir / "m.ndtmap", m);
  EXPECT_EQ(map::read_map_file(dir / "m.ndtmap").info.frame, "map");
}

TEST_F(SimulatedScene, RelabellingOneClassEqualsRelabellingSeveral) {
  // The scene's voxels as one unlabelled class (moved straight into their new classes) and the
  // same voxels, in the same order, split into two classes with disjoint keys (merged through
  // the index) get the same classes with the same voxels and statistics.
  SemanticVoxels one(voxels_->voxel_size());
  for (const auto& [c, cv] : voxels_->classes()) {
    for (std::size_t i = 0; i < cv.keys.size(); ++i) one.add(0, cv.keys[i], cv.stats[i]);
  }
  const ClassVoxels& all = one.classes().at(0);
  SemanticVoxels two(voxels_->voxel_size());
  for (std::size_t i = 0; i < all.keys.size(); ++i)
    two.add(i < all.keys.size() / 2 ? 1 : 2, all.keys[i], all.stats[i]);
  EXPECT_EQ(one.label_space(), map::LabelSpace::semantic);
  const SemanticVoxels a = relabel_geometric(std::move(two), {});
  const SemanticVoxels b = relabel_geometric(std::move(one), {});
  // What the classes mean goes with them into the map and its file.
  EXPECT_EQ(a.label_space(), map::LabelSpace::geometric);
  EXPECT_EQ(b.label_space(), map::LabelSpace::geometric);
  EXPECT_EQ(to_map_file_content(build_ea_ndt(b, EaNdtConfig{}, 2)).info.label_space,
            map::LabelSpace::geometric);
  ASSERT_EQ(a.classes().size(), b.classes().size());
  ASSERT_GE(a.classes().size(), 3u);
  for (const auto& [c, ca] : a.classes()) {
    ASSERT_TRUE(b.classes().contains(c)) << c;
    const ClassVoxels& cb = b.classes().at(c);
    ASSERT_EQ(ca.keys, cb.keys) << c;
    for (std::size_t i = 0; i < ca.keys.size(); ++i) {
      EXPECT_EQ(ca.stats[i].count, cb.stats[i].count);
      EXPECT_EQ(ca.stats[i].mean, cb.stats[i].mean);
    }
  }
}

TEST(EaNdtConfig, BadValuesNameTheField) {
  EaNdtConfig c;
  c.cell_size_m = 0.0;
  try {
    c.validate();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cell_size_m"), std::string::npos);
  }
  c = {};
  c.groups.planar.push_back(300);
  EXPECT_THROW(c.validate(), ConfigError);
  c = {};
  c.alpha_reading = AlphaReading::pcl_weight;
  c.normal_distance_weight = 1.2;
  EXPECT_THROW(c.validate(), ConfigError);
}

TEST(EaNdtRealData, KittiMapIsSmallLabelledAndPositionsAScan) {
  NDTKIT_REQUIRE_DATA(dir, "kitti00_first16");
  const io::KittiSequence seq(dir);
  std::vector<std::size_t> frames(seq.size());
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = i;
  const EaNdtConfig cfg;
  const SemanticVoxels v = aggregate_scans(seq, frames, cfg, {}, Labeller::truth, 2);
  EaNdtReport rep;
  const EaNdtMap m = build_ea_ndt(v, cfg, 2, &rep);
  const map::MapFileContent ea = to_map_file_content(m);
  const map::MapFileContent ndt = map::to_map_file_content(
      map::build_ndt_map(seq, frames, map::NdtMapConfig{}, {.min_range_m = 0.5}, 2));
  const double share = static_cast<double>(ea.cells.size() * 48) / (ndt.cells.size() * 44);
  // Measured 34.6 % (2275 of 7181 cells; 40.8 % before planes needed one cell's area); the
  // bound leaves room for RANSAC seeds, not for a regression to the smaller planes.
  EXPECT_LT(share, 0.37);
  EXPECT_GT(share, 0.2);
  EXPECT_GT(rep.planes, 100u);
  EXPECT_GT(rep.cylinders, 3u);
  for (const auto& c : ea.cells) {
    const auto lv = map::unpack_label_vector(c.label);
    ASSERT_NE(cfg.groups.group_of(lv.class_a), Group::dropped) << int(lv.class_a);
  }
  // Class-matched D2D of scan 15 (2 m source cells per class) from a 0.5 m / 2 deg error.
  const registration::NdtTarget target = registration::make_target(ea);
  const PointCloud scan = map::without_transient(seq.scan(15));
  registration::SourceConfig sc;
  sc.split_by_class = true;
  const auto source = registration::prepare_d2d_source(scan, sc, map::NdtMapConfig{});
  const Eigen::Isometry3d gt = seq.T_lidar0_lidar(15);
  Eigen::Isometry3d init = gt;
  init.translation() += Eigen::Vector3d(0.4, -0.3, 0.0);
  init.linear() =
      init.linear() * Eigen::AngleAxisd(2.0 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto r = registration::align_d2d(target, source, init, {});
  // The KITTI ground truth does not fit these scans exactly and both maps carry that blur: from
  // the same start D2D ends 0.22 m / 0.60 deg from it on this EA-NDT map and 0.08 m / 0.37 deg on
  // the NDT map (measured; from the exact ground-truth pose it stays at the same offsets, so they
  // are the maps' optima, not a failure to converge). The exact check is on simulated data below.
  EXPECT_LT((r.T_target_source.translation() - gt.translation()).norm(), 0.3);
  EXPECT_LT(Eigen::AngleAxisd(gt.linear().transpose() * r.T_target_source.linear()).angle(),
            0.8 * kDeg);
}

TEST_F(SimulatedScene, ClassMatchedD2dPositionsANewSweepOnTheMap) {
  const EaNdtMap m = build_ea_ndt(*voxels_, EaNdtConfig{}, 2);
  const registration::NdtTarget target = registration::make_target(to_map_file_content(m));
  // A sweep from a pose the map was not built from, its dynamic class dropped.
  const sim::Raycaster rc(scene_->world);
  sim::LidarModel lidar = sim::LidarModel::hdl64();
  lidar.columns = 1200;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(1.5, 1.0, 1.8);
  T.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::mt19937_64 rng(99);
  const PointCloud scan = map::without_transient(sim::simulate_sweep(
      rc, scene_->world, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, sim::Weather{},
      rng));
  registration::SourceConfig sc;
  sc.split_by_class = true;
  for (const double cell : {1.0, 2.0, 4.0}) {
    sc.cell_size_m = cell;
    const auto source = registration::prepare_d2d_source(scan, sc, map::NdtMapConfig{});
    Eigen::Isometry3d init = T;
    init.translation() += Eigen::Vector3d(0.4, -0.3, 0.1);
    init.linear() =
        init.linear() * Eigen::AngleAxisd(2.0 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const auto r = registration::align_d2d(target, source, init, {});
    EXPECT_LT((r.T_target_source.translation() - T.translation()).norm(), 0.05) << cell;
    EXPECT_LT(Eigen::AngleAxisd(T.linear().transpose() * r.T_target_source.linear()).angle(),
              0.2 * kDeg)
        << cell;
  }
}
