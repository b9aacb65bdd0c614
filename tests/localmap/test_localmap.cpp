// SPDX-License-Identifier: BSD-3-Clause
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/localmap/keyframe_submaps.hpp"
#include "ndtkit/localmap/local_odometry.hpp"
#include "ndtkit/localmap/sliding_window.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/gnss.hpp"
#include "ndtkit/sim/scenario.hpp"

using namespace ndtkit;
using namespace ndtkit::localmap;

namespace {

PointCloud random_scan(unsigned seed, int n = 3000) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-15.f, 15.f);
  PointCloud c;
  for (int i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), 0.1f * u(rng));
    c.intensity.push_back(0.5f);
  }
  return c;
}

Isometry3d pose_at(double x, double yaw) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, 0.3 * x, 0.0);
  return T;
}

/// A scenario's first drive for `duration_s` with a light lidar, clear weather.
sim::Scenario drive_of(const char* scenario, double duration_s, int columns) {
  sim::Scenario sc =
      sim::load_scenario(fmt::format("{}/config/scenarios/{}.yaml", NDTKIT_SOURCE_DIR, scenario));
  sc.lidar = sim::LidarModel::hdl64();
  sc.lidar.columns = columns;
  sc.drives.resize(1);
  sc.drives[0].duration_s = duration_s;
  sc.drives[0].weather = {};
  return sc;
}

void expect_same_map(const map::NdtMap& a, const map::NdtMap& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::int64_t j = b.find(a.cells()[i].mean);
    ASSERT_GE(j, 0);
    EXPECT_EQ(a.cells()[i].count, b.cells()[j].count);
    EXPECT_NEAR((a.cells()[i].mean - b.cells()[j].mean).norm(), 0.0, 1e-7);
    EXPECT_NEAR((a.cells()[i].covariance() - b.cells()[j].covariance()).norm(), 0.0, 1e-7);
  }
}

}  // namespace

TEST(SlidingWindow, EqualsTheNdtOfTheLastScans) {
  SlidingWindowConfig cfg;
  cfg.window_scans = 4;
  SlidingWindowMap window(cfg);
  std::vector<PointCloud> scans;
  std::vector<Isometry3d> poses;
  for (int k = 0; k < 11; ++k) {
    scans.push_back(random_scan(10 + k));
    poses.push_back(pose_at(2.0 * k, 0.05 * k));
    window.add_scan(scans.back(), poses.back());
    map::NdtMap expected(cfg.map);
    for (int i = std::max(0, k - 3); i <= k; ++i) expected.insert(scans[i], poses[i]);
    expect_same_map(window.map(), expected);
    EXPECT_EQ(window.num_scans(), std::min<std::size_t>(k + 1, 4));
  }
  SlidingWindowConfig bad;
  bad.map.cell_size_m = 0.0;
  EXPECT_THROW(SlidingWindowMap{bad}, ConfigError);
}

TEST(KeyframeSubmaps, KeyframesByDistanceAndPoseUpdatesMoveCells) {
  KeyframeConfig cfg;
  cfg.keyframe_distance_m = 5.0;
  cfg.active_radius_m = 1000.0;
  KeyframeSubmaps submaps(cfg);
  std::size_t keyframes = 0;
  for (int k = 0; k < 10; ++k)
    keyframes += submaps.add_scan(random_scan(k), pose_at(2.0 * k, 0.0)).new_keyframe;
  // Travel 2.09 m per scan: keyframes at scans 0, 3, 6, 9.
  EXPECT_EQ(keyframes, 4u);
  ASSERT_EQ(submaps.submaps().size(), 4u);
  // The composed map holds every point, incremental or rebuilt.
  const auto total = [](const map::NdtMap& m) {
    std::size_t n = 0;
    for (const auto& c : m.cells()) n += c.count;
    return n;
  };
  EXPECT_EQ(total(submaps.local_map()), 10u * 3000u);
  submaps.add_scan(random_scan(99), pose_at(18.5, 0.0));
  EXPECT_EQ(total(submaps.local_map()), 11u * 3000u);
  // A loop-closure correction of the first keyframe moves exactly its points.
  const std::uint64_t first = submaps.submaps().front().id;
  Isometry3d moved = submaps.submaps().front().T_map_keyframe;
  moved.translation() += Eigen::Vector3d(0, 0, 100);
  ASSERT_TRUE(submaps.set_keyframe_pose(first, moved));
  std::size_t high = 0;
  for (const auto& c : submaps.local_map().cells()) high += c.mean.z() > 50 ? c.count : 0;
  EXPECT_EQ(high, submaps.submaps().front().num_scans * 3000u);
  EXPECT_FALSE(submaps.set_keyframe_pose(12345, moved));
  KeyframeConfig bad;
  bad.max_submaps = 0;
  EXPECT_THROW(KeyframeSubmaps{bad}, ConfigError);
}

// The memory bound on a long simulated drive: 2.4 laps of the 1 km highway loop. A growing map
// grows with the road it has seen (over the whole first lap); both local maps stay within twice
// the size they reached in the first 320 m however far the car drives.
TEST(LocalMaps, MemoryStaysBoundedOnALongDrive) {
  const sim::Scenario sc = drive_of("highway", 120.0, 360);
  const sim::DriveSimulator drive(sc, 0);
  SlidingWindowConfig wcfg;
  wcfg.window_scans = 10;
  SlidingWindowMap window(wcfg);
  SlidingWindowConfig gcfg;
  gcfg.window_scans = 0;
  SlidingWindowMap growing(gcfg);
  KeyframeConfig kcfg;  // 10 m keyframes, 60 m radius, at most 12
  KeyframeSubmaps keyframes(kcfg);
  const std::size_t stride = 4, settle = 40;  // settle: scans before the windows are full
  std::size_t window_early = 0, window_peak = 0, kf_early = 0, kf_peak = 0, growing_early = 0;
  for (std::size_t k = 0, i = 0; k < drive.size(); k += stride, ++i) {
    const sim::SimScan s = drive.scan(k);
    window.add_scan(s.cloud, s.T_world_lidar);
    growing.add_scan(s.cloud, s.T_world_lidar);
    keyframes.add_scan(s.cloud, s.T_world_lidar);
    keyframes.local_map();  // as the odometry does: the composed map counts too
    auto& early_w = i < settle ? window_early : window_peak;
    auto& early_k = i < settle ? kf_early : kf_peak;
    early_w = std::max(early_w, window.memory_bytes());
    early_k = std::max(early_k, keyframes.memory_bytes());
    if (i < settle) growing_early = growing.memory_bytes();
    ASSERT_LE(keyframes.submaps().size(), kcfg.max_submaps);
    for (const auto& sm : keyframes.submaps()) {
      if (&sm == &keyframes.submaps().back()) continue;
      ASSERT_LE((sm.T_map_keyframe.translation() - s.T_world_lidar.translation()).norm(),
                kcfg.active_radius_m + 1e-9);
    }
  }
  std::printf("memory: window %zu -> %zu B, keyframes %zu -> %zu B, growing %zu -> %zu B\n",
              window_early, window_peak, kf_early, kf_peak, growing_early, growing.memory_bytes());
  EXPECT_LE(window_peak, 2 * window_early);
  EXPECT_LE(kf_peak, 2 * kf_early);
  EXPECT_GE(growing.memory_bytes(), 3 * growing_early);
}

// D2D odometry on both local maps follows the suburban block's first straight and corner, with
// its moving cars and people, gyro-aided as on a car: drift under 1 % of the distance travelled.
// (The 12 m corners driven at 10 m/s turn 5 degrees per scan from one scan to the next; with
// constant velocity alone every odometry here stalls there, KISS-ICP too: docs/localmap.md.)
TEST(LocalNdtOdometry, FollowsASimulatedDrive) {
  const sim::Scenario sc = drive_of("suburban", 20.0, 720);
  const sim::DriveSimulator drive(sc, 0);
  const auto imu = sim::simulate_imu(
      sc.imu, 20.0, [&](double t) { return drive.pose(t); }, 5);
  const double period = sc.lidar.period_s();
  for (const LocalMapKind kind : {LocalMapKind::sliding_window, LocalMapKind::keyframes}) {
    LocalOdometryConfig cfg;
    cfg.kind = kind;
    cfg.period_s = period;
    LocalNdtOdometry odo(cfg);
    const Isometry3d T_world_0 = drive.pose(0.0);
    double distance = 0.0, worst = 0.0;
    Eigen::Vector3d last = T_world_0.translation();
    for (std::size_t k = 0; k < drive.size(); ++k) {
      const sim::SimScan s = drive.scan(k);
      // The car is already at speed: its first motion comes from outside (a GNSS velocity);
      // afterwards the gyro gives the rotation of the prediction.
      Isometry3d prior = T_world_0.inverse() * drive.pose(period);
      std::optional<Isometry3d> sweep;
      if (k >= 2) {
        prior = odo.prediction();
        prior.linear() = io::integrate_gyro(imu, s.t0 - period, s.t0);
        sweep = prior;
        sweep->linear() = io::integrate_gyro(imu, s.t0, s.t0 + period);
      }
      const LocalOdometryStep step = odo.step(s.cloud, prior, sweep);
      distance += (s.T_world_lidar.translation() - last).norm();
      last = s.T_world_lidar.translation();
      const Eigen::Vector3d est = (T_world_0 * step.T_map_lidar).translation();
      worst = std::max(worst, (est - s.T_world_lidar.translation()).norm());
    }
    SCOPED_TRACE(to_string(kind));
    EXPECT_GT(distance, 190.0);
    EXPECT_LT(worst, 0.01 * distance);
  }
  EXPECT_EQ(local_map_kind_from_string("keyframes"), LocalMapKind::keyframes);
  EXPECT_THROW(local_map_kind_from_string("window"), ConfigError);
}

// The sweep's own motion, when given, deskews the scan (not the motion since the previous scan):
// the first scan's map equals the map of the same scan deskewed beforehand.
TEST(LocalNdtOdometry, TheSweepMotionDeskewsTheScan) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PointCloud scan;
  for (int i = 0; i < 20000; ++i) {
    const double a = 2 * M_PI * u(rng), r = 8.0 + 4.0 * u(rng);  // a ring of walls 8-12 m away
    scan.xyz.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                          static_cast<float>(-1.5 + 3.0 * u(rng)));
    scan.intensity.push_back(1.0f);
    scan.time.push_back(static_cast<float>(0.1 * a / (2 * M_PI)));
  }
  Isometry3d turn = Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(0.08, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  turn.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  LocalOdometryConfig cfg;
  cfg.period_s = 0.1;
  LocalNdtOdometry with_sweep(cfg), pre_deskewed(cfg), motion_only(cfg);
  with_sweep.step(scan, Isometry3d::Identity(), turn);
  PointCloud done = deskewed(scan, turn, 0.1);
  done.time.clear();
  pre_deskewed.step(done, Isometry3d::Identity());
  motion_only.step(scan, Isometry3d::Identity());
  const auto& a = with_sweep.local_map().cells();
  const auto& b = pre_deskewed.local_map().cells();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LT((a[i].mean - b[i].mean).norm(), 1e-4) << i;
  // Without it, the (identity) motion since the previous scan leaves the scan skewed.
  const auto centroid = [](const map::NdtMap& m) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& cell : m.cells()) c += cell.mean;
    return Eigen::Vector3d(c / static_cast<double>(m.size()));
  };
  EXPECT_GT((centroid(motion_only.local_map()) - centroid(with_sweep.local_map())).norm(), 0.2);
}
