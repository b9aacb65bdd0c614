// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/filters/weather.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"

using namespace ndtkit;

TEST(Dror, RemovesSnowAndKeepsSurfacesInASimulatedSweep) {
  sim::World w;
  const auto road = w.add_surface({sim::cls::road, 1, 0.2f});
  w.add_quad({-60, -60, 0}, {60, -60, 0}, {60, 60, 0}, {-60, 60, 0}, road);
  w.add_box({12, 0, 3}, {1, 8, 3}, 0.0, w.add_surface({sim::cls::building, 2, 0.6f}));
  const sim::Raycaster rc(w);
  sim::LidarModel lidar = sim::LidarModel::vls128();
  lidar.columns = 1800;
  sim::Weather snow;
  snow.snow = 1.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().z() = 1.9;
  std::mt19937_64 rng(4);
  const PointCloud scan = sim::simulate_sweep(
      rc, w, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, snow, rng);
  filters::DrorConfig cfg;
  cfg.azimuth_resolution_deg = 360.0 / lidar.columns;
  filters::DrorReport rep;
  const auto keep = filters::dror_keep(scan, cfg, &rep);
  std::size_t flakes = 0, flakes_removed = 0, surface = 0, surface_kept = 0;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (Label::semantic(scan.label[i]) == sim::cls::outlier) {
      ++flakes;
      flakes_removed += !keep[i];
    } else {
      ++surface;
      surface_kept += keep[i];
    }
  }
  ASSERT_GT(flakes, 500u);
  EXPECT_GT(static_cast<double>(flakes_removed) / flakes, 0.97);
  EXPECT_GT(static_cast<double>(surface_kept) / surface, 0.97);
  EXPECT_EQ(rep.removed, scan.size() - dror_filter(scan, cfg).size());
}

TEST(Dror, EveryIsolatedPointGoesAndBadSettingsAreNamed) {
  PointCloud c;
  for (int i = 0; i < 5; ++i) {  // five points 1 m apart at 5 m: all isolated
    c.xyz.emplace_back(5.0f, static_cast<float>(i), 0.0f);
    c.intensity.push_back(0.0f);
  }
  for (int i = 0; i < 100; ++i) {  // a dense patch
    c.xyz.emplace_back(8.0f, 0.01f * (i % 10), 0.01f * (i / 10));
    c.intensity.push_back(0.0f);
  }
  const auto keep = filters::dror_keep(c, {});
  for (int i = 0; i < 5; ++i) EXPECT_EQ(keep[i], 0) << i;
  for (int i = 5; i < 105; ++i) EXPECT_EQ(keep[i], 1) << i;
  filters::DrorConfig bad;
  bad.min_neighbours = 0;
  EXPECT_THROW(filters::dror_keep(c, bad), ConfigError);
}

TEST(Dror, TheGridAndTheThreadsDecideAsTheDefinitionDoes) {
  // DROR by its definition (Charron et al. 2018), brute force: a point within max_range_m is kept
  // when at least min_neighbours other points lie within beta * range * alpha (floored) of it.
  // Clustered points, isolated ones and points near cell boundaries, in shuffled storage order so
  // that the neighbour shortcut rarely settles a point.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(-25.0f, 25.0f), j(-0.15f, 0.15f);
  PointCloud c;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3f centre(u(rng), u(rng), 0.2f * u(rng));
    const int n = 1 + static_cast<int>(rng() % 6);  // 1..6 points: either side of the threshold
    for (int i = 0; i < n; ++i) {
      c.xyz.push_back(centre + Eigen::Vector3f(j(rng), j(rng), j(rng)));
      c.intensity.push_back(0.0f);
    }
  }
  std::shuffle(c.xyz.begin(), c.xyz.end(), rng);
  filters::DrorConfig cfg;
  cfg.radius_multiplier = 20.0;  // radii of 0.07-0.5 m: comparable to the clusters' spread
  const double alpha = cfg.azimuth_resolution_deg * M_PI / 180.0;
  std::vector<std::uint8_t> expect(c.size(), 1);
  std::size_t removed = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const float range = c.xyz[i].norm();
    if (range >= cfg.max_range_m) continue;
    const auto radius =
        static_cast<float>(std::max(cfg.min_radius_m, cfg.radius_multiplier * range * alpha));
    int n = 0;
    for (std::size_t k = 0; k < c.size(); ++k) {
      n += k != i && (c.xyz[k] - c.xyz[i]).squaredNorm() < radius * radius;
    }
    if (n < cfg.min_neighbours) {
      expect[i] = 0;
      ++removed;
    }
  }
  ASSERT_GT(removed, 100u);
  ASSERT_LT(removed, c.size() - 100);
  for (const int threads : {1, 2}) {
    filters::DrorReport rep;
    EXPECT_EQ(filters::dror_keep(c, cfg, &rep, threads), expect) << threads << " threads";
    EXPECT_EQ(rep.removed, removed);
  }
}
