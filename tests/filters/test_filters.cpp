// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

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
  const PointCloud scan = sim::simulate_sweep(rc, w, nullptr, nullptr, [&](double) { return T; },
                                              0.0, lidar, snow, rng);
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
