// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/odometry/kiss_icp.hpp"
#include "ndtkit/odometry/voxel_hash_map.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using odometry::KissIcpConfig;
using odometry::VoxelHashMap;

namespace {

/// A static scene with structure in every direction: a ground plane, two walls, posts, boxes.
std::vector<Eigen::Vector3d> scene(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(40 * u(rng), 40 * u(rng), -1.8);    // ground
  for (int i = 0; i < 6000; ++i) pts.emplace_back(40 * u(rng), 12.0, 2 + 2 * u(rng));  // wall
  for (int i = 0; i < 6000; ++i) pts.emplace_back(30.0, 12 * u(rng), 2 + 2 * u(rng));  // end wall
  for (int p = 0; p < 12; ++p) {                                                       // posts
    const Eigen::Vector2d c(35 * u(rng), 10 * u(rng));
    for (int i = 0; i < 300; ++i) {
      const double a = 3.14159 * u(rng);
      pts.emplace_back(c.x() + 0.15 * std::cos(a), c.y() + 0.15 * std::sin(a), 1.5 + 3 * u(rng));
    }
  }
  return pts;
}

PointCloud as_scan(const std::vector<Eigen::Vector3d>& world,
                   const Eigen::Isometry3d& T_world_lidar) {
  PointCloud c;
  const Eigen::Isometry3d T = T_world_lidar.inverse();
  for (const auto& p : world) {
    const Eigen::Vector3d q = T * p;
    if (q.norm() < 60.0) {
      c.xyz.push_back(q.cast<float>());
      c.intensity.push_back(1.0f);
    }
  }
  return c;
}

}  // namespace

TEST(VoxelHashMap, NearestIsTheBruteForceNearestWithin27Voxels) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  VoxelHashMap map(1.0, 255);
  map.add(pts);
  const auto stored = map.points();
  for (int q = 0; q < 500; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    double best = 1e9;
    for (const auto& p : stored) best = std::min(best, (p - x).squaredNorm());
    Eigen::Vector3d found;
    double d2 = 0.0;
    ASSERT_TRUE(map.nearest(x, found, d2));
    // Every stored point within one voxel of x lies in the 27 voxels searched.
    if (best < 1.0) {
      EXPECT_NEAR(d2, best, 1e-6);
    }
  }
}

TEST(VoxelHashMap, CapacitySpacingAndRemoval) {
  VoxelHashMap map(1.0, 4);  // spacing 1 / sqrt(4) = 0.5 m
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 10; ++i) pts.emplace_back(0.05 + 0.09 * i, 0.5, 0.5);  // 0.09 m apart
  map.add(pts, 0);
  EXPECT_EQ(map.num_voxels(), 1u);
  EXPECT_EQ(map.num_points(), 2u);  // 0.05 and 0.59: the others are closer than 0.5 m
  map.add(std::vector<Eigen::Vector3d>{{50.5, 0.5, 0.5}}, 5);
  EXPECT_EQ(map.num_voxels(), 2u);
  map.remove_far(Eigen::Vector3d::Zero(), 10.0);  // the far voxel goes
  EXPECT_EQ(map.num_voxels(), 1u);
  map.add(std::vector<Eigen::Vector3d>{{3.5, 0.5, 0.5}}, 9);
  map.remove_far(Eigen::Vector3d::Zero(), 100.0, 6);  // the voxel last seen at 0 is too old
  EXPECT_EQ(map.num_voxels(), 1u);
  Eigen::Vector3d q;
  double d2 = 0.0;
  ASSERT_TRUE(map.nearest({3.4, 0.5, 0.5}, q, d2));
  EXPECT_NEAR(q.x(), 3.5, 1e-6);
  EXPECT_THROW((VoxelHashMap{0.0, 4}), InvalidArgument);
  EXPECT_THROW((VoxelHashMap{1.0, 256}), InvalidArgument);
}

TEST(Preprocess, RangeGateTransientClassesAndThinning) {
  PointCloud c;
  c.xyz = {Vec3f(1, 0, 0),  Vec3f(10, 0, 0),  Vec3f(10.1, 0, 0),
           Vec3f(20, 0, 0), Vec3f(200, 0, 0), Vec3f(NAN, 0, 0)};
  c.intensity.assign(6, 1.0f);
  c.label = {40, 40, 40, 10, 40, 40};  // the point at 20 m is a car
  KissIcpConfig cfg;                   // 5..100 m
  const auto pts = odometry::preprocess(c, cfg, {}, 0.5);
  ASSERT_EQ(pts.size(), 1u);  // 10 and 10.1 share a 0.5 m voxel: the first is kept
  EXPECT_NEAR(pts[0].x(), 10.0, 1e-6);
  cfg.drop_transient = false;
  EXPECT_EQ(odometry::preprocess(c, cfg, {}, 0.0).size(), 3u);  // 10, 10.1 and the car
}

TEST(Deskew, ProfileOfConstantRateEqualsTheExponential) {
  const Eigen::Isometry3d motion = lie::pose_from_xyzrpy(1.0, 0.1, 0.0, 0.0, 0.01, 0.08);
  odometry::Deskew plain{motion, {}, 0.0};
  odometry::Deskew profiled{motion, {}, 0.0};
  const lie::Vec3 phi = lie::so3_log(motion.linear());
  for (int i = 0; i <= 16; ++i) profiled.rotations.push_back(lie::so3_exp(phi * (i / 16.0)));
  for (const double u : {0.0, 0.13, 0.5, 0.77, 1.0}) {
    const Eigen::Isometry3d a = plain.at(u), b = profiled.at(u);
    EXPECT_LT(lie::rotation_angle(a.linear().transpose() * b.linear()), 1e-9) << u;
    EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << u;
  }
  EXPECT_TRUE(plain.at(1.0).isApprox(motion, 1e-12));
  // Mid-sweep reference: the mid point maps to itself, the start is half a sweep back.
  odometry::Deskew mid{motion, {}, 0.5};
  EXPECT_LT((mid.at(0.5).matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  EXPECT_TRUE(mid.at(0.0).isApprox(plain.at(0.5).inverse(), 1e-12));
}

TEST(AlignPoints, JacobianMatchesFiniteDifferences) {
  // The ICP residual r(dx) = Exp(dx) T p - q has J = [I, -hat(T p)] at dx = 0.
  const Eigen::Isometry3d T = lie::pose_from_xyzrpy(1, 2, 0.5, 0.1, -0.2, 0.3);
  const Eigen::Vector3d p(4, -3, 2);
  const Eigen::Vector3d Tp = T * p;
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>().setIdentity();
  J.rightCols<3>() = -lie::hat(Tp);
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    lie::Vec6 d = lie::Vec6::Zero();
    d[k] = h;
    const Eigen::Vector3d fd = ((lie::se3_exp(d) * T * p) - (lie::se3_exp(-d) * T * p)) / (2 * h);
    EXPECT_LT((fd - J.col(k)).norm(), 1e-6) << k;
  }
}

TEST(AlignPoints, RecoversAKnownTransform) {
  const auto world = scene(1);
  VoxelHashMap map(1.0, 20);
  map.add(odometry::voxel_first_point(world, 0.05));
  const Eigen::Isometry3d T_true =
      lie::pose_from_xyzrpy(0.6, -0.3, 0.05, 0.01, -0.01, lie::rad(2.0));
  std::vector<Eigen::Vector3d> source;
  for (const auto& p : odometry::voxel_first_point(world, 0.7))
    source.push_back(T_true.inverse() * p);
  KissIcpConfig cfg;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const double sigma : {1.0, 0.3, 0.1})
    T = odometry::align_points(source, map, T, sigma, cfg).T;
  const Eigen::Isometry3d E = T_true.inverse() * T;
  EXPECT_LT(E.translation().norm(), 0.01);
  EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 0.05);
}

TEST(KissIcp, TracksASyntheticDriveAndIsThreadCountInvariant) {
  const auto world = scene(2);
  std::vector<Eigen::Isometry3d> truth;
  for (int k = 0; k < 15; ++k)
    truth.push_back(lie::pose_from_xyzrpy(0.8 * k, 0.02 * k * k, 0, 0, 0, 0.01 * k));
  std::vector<std::vector<Eigen::Isometry3d>> runs;
  for (const int threads : {1, 2}) {
    KissIcpConfig cfg;
    cfg.min_range_m = 1.0;
    cfg.num_threads = threads;
    odometry::KissIcp odo(cfg);
    std::vector<Eigen::Isometry3d> est;
    for (const auto& T : truth)
      est.push_back(odo.register_frame(as_scan(world, truth.front().inverse() * T)).T_odom_lidar);
    runs.push_back(est);
  }
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const Eigen::Isometry3d E = (truth.front().inverse() * truth[k]).inverse() * runs[0][k];
    EXPECT_LT(E.translation().norm(), 0.03) << k;
    EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 0.1) << k;
    EXPECT_TRUE(runs[0][k].isApprox(runs[1][k], 1e-12)) << "thread count changed scan " << k;
  }
}

// A prior's motion runs from sweep start to sweep start while the odometry registers mid-sweep
// frames. Where a turn begins exactly at a sweep start, the two differ by half a sweep's
// rotation (2 degrees here); the poses must follow the prior exactly. The scans' points lie
// inside the range gate, so no registration moves the poses off the prior.
TEST(KissIcp, APriorIsTakenSweepStartToSweepStartWhenATurnBegins) {
  constexpr double period = 0.1;
  // Straight at 10 m/s, then a 40 deg/s left turn from t = 0.3 s (the start of scan 3).
  const auto pose_at = [](double t) {
    const double rate = lie::rad(40.0), t0 = 0.3;
    if (t <= t0) return lie::pose_from_xyzrpy(10.0 * t, 0, 0, 0, 0, 0);
    const double a = rate * (t - t0), r = 10.0 / rate;
    return lie::pose_from_xyzrpy(10.0 * t0 + r * std::sin(a), r * (1 - std::cos(a)), 0, 0, 0, a);
  };
  PointCloud scan;
  for (int i = 0; i < 100; ++i) {
    scan.xyz.emplace_back(1.0f, 0.0f, 0.0f);  // inside the 5 m range gate
    scan.intensity.push_back(1.0f);
    scan.time.push_back(static_cast<float>(period * i / 100.0));
  }
  odometry::KissIcp odo{KissIcpConfig{}};
  for (int k = 0; k < 7; ++k) {
    const double t = k * period;
    odometry::MotionPrior prior;
    prior.T_prev_curr =
        k == 0 ? Eigen::Isometry3d::Identity() : pose_at(t - period).inverse() * pose_at(t);
    prior.T_start_end = pose_at(t).inverse() * pose_at(t + period);
    for (int i = 0; i <= 32; ++i) {
      prior.sweep_rotations.push_back(
          (pose_at(t).inverse() * pose_at(t + period * i / 32.0)).linear());
    }
    const Eigen::Isometry3d est = odo.register_frame(scan, prior).T_odom_lidar;
    const Eigen::Isometry3d E = pose_at(t).inverse() * est;
    EXPECT_LT(E.translation().norm(), 1e-6) << "scan " << k;
    EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 1e-6) << "scan " << k;
  }
}

TEST(KissIcp, ConfigValidation) {
  KissIcpConfig c;
  c.min_range_m = 200.0;
  EXPECT_THROW(c.validate(), ConfigError);
  c = {};
  c.max_points_per_voxel = 0;
  EXPECT_THROW(c.validate(), ConfigError);
  c = {};
  c.max_map_age_scans = -1;
  EXPECT_THROW(c.validate(), ConfigError);
  EXPECT_DOUBLE_EQ(KissIcpConfig{}.voxel(), 1.0);  // max_range / 100
}

// KITTI 00 scans 0-15: the last pose against a direct dense ICP registration of scan 15 to
// scan 0 (the end-to-end check). Measured 4.2 cm / 0.12 deg (docs/georef.md); the direct
// references themselves (PCL GICP, dense ICP, NDT) spread by 3-5 cm.
TEST(KissIcpRealData, KittiEndToEndAgainstDirectRegistration) {
  NDTKIT_REQUIRE_DATA(dir, "kitti00_first16");
  const io::KittiSequence seq(dir);
  KissIcpConfig cfg;
  cfg.num_threads = 2;
  odometry::KissIcp odo(cfg);
  Eigen::Isometry3d last;
  for (std::size_t k = 0; k < seq.size(); ++k) last = odo.register_frame(seq.scan(k)).T_odom_lidar;
  EXPECT_NEAR(last.translation().norm(), 11.71, 0.05);  // registrations find ~11.71 m (SOURCE.txt)
  KissIcpConfig dc;
  dc.max_iterations = 200;
  VoxelHashMap dense(0.3, 50);
  dense.add(odometry::preprocess(seq.scan(0), dc, {}, 0.05));
  const auto src = odometry::preprocess(seq.scan(seq.size() - 1), dc, {}, 0.2);
  Eigen::Isometry3d direct = last;
  for (const double sigma : {0.5, 0.2, 0.1})
    direct = odometry::align_points(src, dense, direct, sigma, dc).T;
  const Eigen::Isometry3d E = direct.inverse() * last;
  EXPECT_LT(E.translation().norm(), 0.06);
  EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 0.2);
}

// Two real captures of sensors already moving when the recording starts (no prior): each step
// as long as the others, no half-sweep jump when the deskew begins. HDL-32E: the car's $GPRMC
// says 14.8-15.2 m/s, 1.26-1.30 m per 85.3 ms sweep; Ouster OS-1-128: ouster-sdk's own SLAM puts
// the three frames 0.245 m and 0.498 m along (its poses_kitti.txt; a peer's estimate).
TEST(KissIcpRealData, ACaptureThatStartsMovingIsDeskewedFromItsSecondScan) {
  NDTKIT_REQUIRE_DATA(hdl, "formats/velodyne_pcap/hdl32_example.pcap");
  NDTKIT_REQUIRE_DATA(os, "formats/ouster_pcap/OS-1-128_v2.3.0_1024x10_lb_n3.pcap");
  const auto track = [](const std::filesystem::path& path) {
    const auto d = io::open_scan_source(path, io::DriveOptions{});
    KissIcpConfig cfg;
    cfg.sweep_period_s = d->sweep_period_s();
    odometry::KissIcp odo(cfg);
    std::vector<double> along;
    for (std::size_t k = 0; k < d->size(); ++k)
      along.push_back(odo.register_frame(d->scan(k)).T_odom_lidar.translation().norm());
    return along;
  };
  const std::vector<double> h = track(hdl);
  ASSERT_EQ(h.size(), 5u);
  for (std::size_t k = 1; k < h.size(); ++k) {
    EXPECT_GT(h[k] - h[k - 1], 1.2) << k;  // without the restart: 1.20, then 0.95
    EXPECT_LT(h[k] - h[k - 1], 1.4) << k;
  }
  const std::vector<double> o = track(os);
  ASSERT_EQ(o.size(), 3u);
  EXPECT_NEAR(o[1], 0.245, 0.03);
  EXPECT_NEAR(o[2], 0.498, 0.01);  // without the restart: 0.368
}
