// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "ndtkit/core/error.hpp"
#include "ndtkit/ndtom/consistency.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"
#include "ndtkit/ndtom/sensor_model.hpp"
#include "ndtkit/ndtom/traversal.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/scenario.hpp"

using namespace ndtkit;
using namespace ndtkit::ndtom;

namespace {

std::tuple<int, int, int> key(const VoxelCoord& c) { return {c.x(), c.y(), c.z()}; }

/// A wall (plane x = 10) of points, 4 m wide and 3 m high, seen from the origin.
std::vector<Eigen::Vector3d> wall(double x, std::mt19937& rng, int n = 4000) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.01);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(x + noise(rng), -2 + 4 * u(rng), 0.2 + 3 * u(rng));
  return p;
}

sim::Scenario tiny_scenario() {
  sim::Scenario sc = sim::load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/suburban.yaml");
  sc.lidar = sim::LidarModel::hdl64();
  sc.lidar.columns = 720;
  for (auto& d : sc.drives) d.duration_s = 1.0;
  return sc;
}

}  // namespace

TEST(Traversal, VisitsExactlyTheVoxelsTheSegmentCrosses) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-6, 6);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    const double inv = 1.0 / (0.2 + 0.05 * (trial % 7));
    std::vector<VoxelCoord> visited;
    std::vector<int> axes;
    traverse_segment(a, b, inv, [&](const VoxelCoord& c, int axis) {
      visited.push_back(c);
      axes.push_back(axis);
    });
    const VoxelCoord ca = voxel_coord(a, inv), cb = voxel_coord(b, inv);
    ASSERT_EQ(static_cast<int>(visited.size()), (cb - ca).cwiseAbs().sum());
    if (visited.empty()) continue;
    EXPECT_EQ(visited.front(), ca);
    // Face-connected steps, ending next to the end voxel.
    EXPECT_EQ(axes.front(), -1);
    for (std::size_t i = 1; i < visited.size(); ++i) {
      ASSERT_EQ((visited[i] - visited[i - 1]).cwiseAbs().sum(), 1);
      ASSERT_EQ(std::abs(visited[i][axes[i]] - visited[i - 1][axes[i]]), 1);
    }
    EXPECT_EQ((cb - visited.back()).cwiseAbs().sum(), 1);
    // Every voxel a dense sampling of the open segment passes through is visited (or is the end).
    std::set<std::tuple<int, int, int>> set;
    for (const auto& c : visited) set.insert(key(c));
    for (int s = 0; s < 4000; ++s) {
      const VoxelCoord c = voxel_coord(a + (b - a) * ((s + 0.5) / 4000.0), inv);
      if (c != cb) {
        ASSERT_TRUE(set.count(key(c))) << "trial " << trial;
      }
    }
  }
}

TEST(SensorModel, MaximumAlongTheRayIsTheStationaryPoint) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::Matrix3d A;
    for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = u(rng);
    const Eigen::Matrix3d P = A * A.transpose() + 0.05 * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d mu(5 + u(rng), u(rng), u(rng)), o(0, 0, 0);
    const Eigen::Vector3d dir = Eigen::Vector3d(1, 0.2 * u(rng), 0.2 * u(rng)).normalized();
    const Eigen::Vector3d z = o + 8.0 * dir;
    const RayLikelihood r = ray_likelihood(o, dir, z, mu, P.inverse(), 0.1);
    const auto p = [&](double t) {
      const Eigen::Vector3d d = o + t * dir - mu;
      return std::exp(-0.5 * d.dot(P.inverse() * d));
    };
    // Eq. 6 by brute force over t, and dp/dt = 0 by a central difference.
    double best = 0;
    for (double t = -5; t < 15; t += 1e-3) best = std::max(best, p(t));
    EXPECT_NEAR(r.L, best, 1e-6);
    EXPECT_NEAR((p(r.t_hat + 1e-5) - p(r.t_hat - 1e-5)) / 2e-5, 0.0, 1e-6);
    const Eigen::Vector3d x = o + r.t_hat * dir;
    EXPECT_NEAR(r.L_e, std::exp(-0.5 * (x - z).squaredNorm() / 0.01), 1e-12);
    const double ev = occupied_cell_evidence(r, 0.3);
    EXPECT_GE(ev, 0.2);
    EXPECT_LE(ev, 0.5);
  }
  EXPECT_NEAR(l2_similarity(Eigen::Vector3d(1, 2, 3), Eigen::Matrix3d::Identity(),
                            Eigen::Vector3d(1, 2, 3), Eigen::Matrix3d::Identity()),
              1.0, 1e-15);
}

TEST(NdtOm, RecursiveUpdateIsExactAndTheCapWeightsNewPoints) {
  std::mt19937 rng(5);
  NdtOmConfig cfg;
  cfg.resolution_m = 1.0;
  cfg.max_points = 1e9;
  NdtOmMap m(cfg);
  std::normal_distribution<double> n(0, 0.1);
  std::vector<Eigen::Vector3d> all;
  for (int i = 0; i < 400; ++i) all.emplace_back(10.5 + n(rng), 0.5 + n(rng), 0.5 + 0.5 * n(rng));
  for (auto& p : all)
    p = p.cwiseMax(Eigen::Vector3d(10.01, 0.01, 0.01)).cwiseMin(Eigen::Vector3d(10.99, 0.99, 0.99));
  m.insert_points(std::span(all).first(150), Eigen::Vector3d::Zero());
  m.insert_points(std::span(all).subspan(150), Eigen::Vector3d::Zero());
  map::CellStats batch;
  for (const auto& p : all) batch.add(p, 0);
  CellView c;
  ASSERT_TRUE(m.cell(VoxelCoord(10, 0, 0), c));
  EXPECT_EQ(c.count, 400);
  EXPECT_LT((c.mean - batch.mean).norm(), 1e-5);
  EXPECT_LT((c.cov - batch.covariance()).norm(), 1e-5);
  // Eq. 3: with M = 100 the count stays at 100 and a new batch gets weight n / (M + n).
  cfg.max_points = 100;
  NdtOmMap capped(cfg);
  capped.insert_points(all, Eigen::Vector3d::Zero());
  ASSERT_TRUE(capped.cell(VoxelCoord(10, 0, 0), c));
  EXPECT_EQ(c.count, 100);
  std::vector<Eigen::Vector3d> moved(100, Eigen::Vector3d(10.9, 0.5, 0.5));
  capped.insert_points(moved, Eigen::Vector3d::Zero());
  ASSERT_TRUE(capped.cell(VoxelCoord(10, 0, 0), c));
  EXPECT_NEAR(c.mean.x(), 0.5 * batch.mean.x() + 0.5 * 10.9, 1e-5);
  EXPECT_EQ(c.count, 100);
}

TEST(NdtOm, RaysThroughAGaussianClearItAndRaysPastItDoNot) {
  std::mt19937 rng(6);
  NdtOmConfig cfg;
  cfg.resolution_m = 0.5;
  cfg.clamp_logodds = 50;
  NdtOmMap m(cfg);
  const auto near_wall = wall(5.0, rng);
  for (int k = 0; k < 3; ++k) m.insert_points(near_wall, Eigen::Vector3d::Zero());
  const VoxelCoord wc = voxel_coord(Eigen::Vector3d(5.0, 0.1, 1.1), 2.0);
  CellView c;
  ASSERT_TRUE(m.cell(wc, c));
  ASSERT_TRUE(c.occupied());
  const float before = c.logodds;
  // A ray passing beside the wall's thin Gaussian (parallel to it, 15 cm away) is consistent:
  // the cell's occupancy barely moves. A plain occupancy grid would clear it with beta.
  std::vector<Eigen::Vector3d> beside(50, Eigen::Vector3d(5.22, 30, 1.1));
  const Eigen::Vector3d side_origin(5.22, -30, 1.1);
  m.insert_points(beside, side_origin);
  ASSERT_TRUE(m.cell(wc, c));
  EXPECT_GT(c.logodds, before - 0.1 * 50 * std::abs(logit(cfg.beta)));
  // The wall is removed: rays now pass through it to a wall behind. The cells clear and their
  // Gaussians are dropped.
  const auto far_wall = wall(12.0, rng);
  for (int k = 0; k < 40 && m.cell(wc, c) && c.has_gaussian; ++k) {
    m.insert_points(far_wall, Eigen::Vector3d::Zero());
  }
  ASSERT_TRUE(m.cell(wc, c));
  EXPECT_FALSE(c.has_gaussian);
  EXPECT_LT(c.logodds, 0.0f);
}

TEST(NdtOm, ClampingAndValidation) {
  NdtOmConfig cfg;
  cfg.resolution_m = 1.0;
  cfg.clamp_logodds = 10;
  NdtOmMap m(cfg);
  std::vector<Eigen::Vector3d> pts(100, Eigen::Vector3d(5.5, 0.5, 0.5));
  for (int k = 0; k < 5; ++k) m.insert_points(pts, Eigen::Vector3d(0.5, 0.5, 0.5));
  EXPECT_FLOAT_EQ(m.logodds(Eigen::Vector3d(5.5, 0.5, 0.5)), 10.0f);
  EXPECT_FLOAT_EQ(m.logodds(Eigen::Vector3d(2.5, 0.5, 0.5)), -10.0f);
  EXPECT_FLOAT_EQ(m.logodds(Eigen::Vector3d(50, 50, 50)), 0.0f);
  NdtOmConfig bad;
  bad.eta = 0.7;
  EXPECT_THROW(NdtOmMap{bad}, ConfigError);
  bad = {};
  bad.resolution_m = 0;
  EXPECT_THROW(NdtOmMap{bad}, ConfigError);
}

TEST(NdtOm, ClusterMeansAgreeWithPerRayUpdatesAndStaySmall) {
  const sim::Scenario sc = tiny_scenario();
  const sim::DriveSimulator drive(sc, 0);
  NdtOmConfig cfg;
  cfg.resolution_m = 0.4;
  NdtOmMap clusters(cfg);
  cfg.cluster_means = false;
  NdtOmMap rays(cfg);
  std::size_t cluster_rays = 0, point_rays = 0;
  for (std::size_t k = 0; k < drive.size(); k += 2) {
    const sim::SimScan s = drive.scan(k);
    cluster_rays += clusters.insert_scan(s.cloud, s.T_world_lidar).rays;
    point_rays += rays.insert_scan(s.cloud, s.T_world_lidar).rays;
  }
  EXPECT_LT(cluster_rays * 3, point_rays);
  // The Gaussians are identical (same RCU input); occupancy agrees almost everywhere.
  const ConsistencyScore s = consistency_score(rays, clusters);
  EXPECT_GT(s.score, 0.9) << s.both_occupied << " " << s.both_free << " " << s.disagree;
  EXPECT_GT(s.mean_l2, 0.999);
  const double bytes_per_cell = static_cast<double>(clusters.memory_bytes()) / clusters.num_cells();
  EXPECT_LT(bytes_per_cell, 48.0);
  EXPECT_EQ(consistency_score(clusters, clusters).score, 1.0);
  EXPECT_EQ(consistency_score(clusters, NdtOmMap(cfg)).score, -1.0);
  // Eq. 11 before and after inserting the scan: a map explains a scan it has seen.
  const sim::SimScan next = drive.scan(1);
  EXPECT_GT(scan_consistency(clusters, next.cloud, next.T_world_lidar), 0.5);
  // Bounded memory: cutting the map to a radius keeps only nearby blocks.
  const std::size_t before = clusters.num_cells();
  EXPECT_GT(clusters.remove_outside(next.T_world_lidar.translation(), 20.0), 0u);
  EXPECT_LT(clusters.num_cells(), before);
  clusters.for_each_cell([&](const CellView& c) {
    const Eigen::Vector2d p = (c.coord.head<2>().cast<double>().array() + 0.5).matrix() * 0.4;
    EXPECT_LT((p - next.T_world_lidar.translation().head<2>()).norm(), 20.0 + 2.0);
  });
}

// The dense block index (moved from scan to scan, slots carried over) must address exactly the
// blocks the hash index does: a map whose index is reset before every scan, and scans whose box
// is too large for it (a far return), give bit-identical cells.
TEST(NdtOm, TheMovingBlockIndexAddressesTheSameBlocksAsTheHashIndex) {
  const sim::Scenario sc = tiny_scenario();
  const sim::DriveSimulator drive(sc, 0);
  NdtOmConfig cfg;
  cfg.resolution_m = 1.0;
  NdtOmMap carried(cfg), fresh(cfg);
  for (std::size_t k = 0; k < drive.size(); ++k) {
    const sim::SimScan s = drive.scan(k);
    std::vector<Eigen::Vector3d> pts;
    for (std::size_t i = 0; i < s.cloud.size(); ++i)
      pts.push_back(s.T_world_lidar * s.cloud.xyz[i].cast<double>());
    // Every fourth scan holds a return 5 km up: its box exceeds the dense index, which falls back.
    if (k % 4 == 3) pts.emplace_back(s.T_world_lidar.translation() + Eigen::Vector3d(0, 0, 5000));
    carried.insert_points(pts, s.T_world_lidar.translation());
    fresh.remove_outside(s.T_world_lidar.translation(), 1e9);  // removes nothing, resets the index
    fresh.insert_points(pts, s.T_world_lidar.translation());
  }
  ASSERT_EQ(carried.num_cells(), fresh.num_cells());
  ASSERT_GT(carried.num_cells(), 1000u);
  std::size_t compared = 0;
  carried.for_each_cell([&](const CellView& a) {
    CellView b;
    ASSERT_TRUE(fresh.cell(a.coord, b));
    EXPECT_EQ(a.logodds, b.logodds);
    EXPECT_EQ(a.has_gaussian, b.has_gaussian);
    EXPECT_EQ(a.mean, b.mean);
    ++compared;
  });
  EXPECT_EQ(compared, carried.num_cells());
}
