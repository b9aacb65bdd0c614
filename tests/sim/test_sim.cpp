// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <random>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/sim/analytic_scene.hpp"

using namespace ndtkit;
using namespace ndtkit::sim;

TEST(AnalyticScene, RaysHitPlaneAndCylinderAtExactRange) {
  Scene s;
  s.planes.push_back({Eigen::Vector3d::UnitZ(), 0.0,
                      Eigen::AlignedBox3d(Eigen::Vector3d(-50, -50, -1), Eigen::Vector3d(50, 50, 1)),
                      40, 1});
  s.cylinders.push_back({Eigen::Vector2d(10, 0), 0.5, 0.0, 5.0, 80, 2});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d o(0, 0, 2);
    const Eigen::Vector3d d = Eigen::Vector3d(u(rng), u(rng), -0.2 - std::abs(u(rng))).normalized();
    const auto hit = cast_ray(s, o, d, 200.0);
    ASSERT_TRUE(hit.has_value());
    const Eigen::Vector3d x = o + hit->range * d;
    if (Label::semantic(hit->label) == 40) {
      EXPECT_NEAR(x.z(), 0.0, 1e-12);
      EXPECT_EQ(Label::instance(hit->label), 1);
    } else {
      EXPECT_NEAR((x.head<2>() - Eigen::Vector2d(10, 0)).norm(), 0.5, 1e-9);
      EXPECT_EQ(Label::instance(hit->label), 2);
    }
  }
  const auto front = cast_ray(s, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::UnitX(), 100.0);
  ASSERT_TRUE(front.has_value());
  EXPECT_NEAR(front->range, 9.5, 1e-12);
  EXPECT_EQ(Label::semantic(front->label), 80);
  EXPECT_FALSE(cast_ray(s, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::UnitX(), 9.0).has_value());
}

TEST(AnalyticScene, ScanPointsLieOnTheSurfaceTheirLabelNames) {
  const Scene s = make_street_scene(3);
  LidarModel lidar;
  const Eigen::Isometry3d T = lie::pose_from_xyzrpy(2, 0.5, 1.8, 0, 0, 0.3);
  const PointCloud c = simulate_scan(s, T, lidar);
  ASSERT_GT(c.size(), 10000u);
  ASSERT_EQ(c.label.size(), c.size());
  int ground = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d w = T * c.xyz[i].cast<double>();
    if (Label::semantic(c.label[i]) == 40) {
      ++ground;
      EXPECT_NEAR(w.z(), 0.0, 1e-4);
    }
  }
  EXPECT_GT(ground, 1000);
  // Deterministic for a seed.
  EXPECT_EQ(simulate_scan(s, T, lidar).xyz, c.xyz);
}
