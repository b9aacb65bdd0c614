// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/gnss.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::sim;

namespace {

World plane_and_pole() {
  World w;
  const auto g = w.add_surface({cls::road, 1, 0.2f});
  w.add_quad({-100, -100, 0}, {100, -100, 0}, {100, 100, 0}, {-100, 100, 0}, g);
  w.add_cylinder({Eigen::Vector2d(10, 0), 0.5, 0.0, 5.0, w.add_surface({cls::pole, 2, 0.5f})});
  return w;
}

Scenario small_scenario() {
  Scenario sc = load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/highway.yaml");
  sc.lidar = LidarModel::hdl64();
  sc.lidar.columns = 360;
  for (auto& d : sc.drives) d.duration_s = 0.3;
  return sc;
}

std::vector<char> bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST(Raycaster, HitsPlaneAndCylinderAtTheExactRange) {
  const World w = plane_and_pole();
  const Raycaster rc(w);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d o(0, 0, 2);
  int poles = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d d =
        Eigen::Vector3d(u(rng), 0.2 * u(rng), -0.05 - 0.5 * std::abs(u(rng))).normalized();
    const auto hit = rc.cast(o, d, 300.0);
    ASSERT_TRUE(hit.has_value());
    const Eigen::Vector3d x = o + hit->range * d;
    if (w.surfaces[hit->surface].semantic == cls::road) {
      EXPECT_NEAR(x.z(), 0.0, 1e-9);
      EXPECT_NEAR(hit->range, -2.0 / d.z(), 1e-9);
    } else {
      ++poles;
      EXPECT_NEAR((x.head<2>() - Eigen::Vector2d(10, 0)).norm(), 0.5, 1e-9);
    }
  }
  EXPECT_GT(poles, 5);
  const auto front = rc.cast(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::UnitX(), 100.0);
  ASSERT_TRUE(front.has_value());
  EXPECT_NEAR(front->range, 9.5, 1e-9);
  EXPECT_NEAR(front->normal.x(), -1.0, 1e-6);
  EXPECT_FALSE(rc.cast(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::UnitX(), 9.0).has_value());
}

TEST(Route, LoopsCloseAndPosesAreContinuous) {
  const Route r = make_stadium_route(250, 80);
  EXPECT_TRUE(r.closed());
  EXPECT_NEAR(r.length(), 500 + 2 * std::numbers::pi * 80, 1e-9);
  EXPECT_NEAR((r.point(r.length() + 3.0) - r.point(3.0)).norm(), 0.0, 1e-9);
  EXPECT_TRUE(make_block_route(150, 100, 12).closed());
  DriveProfile d;
  for (double t = 0; t < 60; t += 0.37) {
    const Eigen::Isometry3d a = vehicle_pose(r, d, t), b = vehicle_pose(r, d, t + 1e-4);
    EXPECT_NEAR((b.translation() - a.translation()).norm(), d.speed_mps * 1e-4, 1e-4);
  }
}

TEST(Sweep, PointsLieOnTheSurfaceTheirLabelNames) {
  const Scenario sc = small_scenario();
  const World w = generate_static_world(sc, 0);
  const Raycaster rc(w);
  LidarModel lidar = LidarModel::hdl64();
  lidar.range_noise_m = 0.0;
  const Route route = sc.route();
  const Eigen::Isometry3d T = vehicle_pose(route, sc.drives[0].profile, 30.0);
  std::mt19937_64 rng(1);
  const PointCloud c = simulate_sweep(
      rc, w, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, Weather{}, rng);
  ASSERT_GT(c.size(), 50000u);
  // Every point, re-cast from the sensor towards itself, hits the surface its label names.
  std::size_t checked = 0;
  for (std::size_t i = 0; i < c.size(); i += 97) {
    const Eigen::Vector3d p = T * c.xyz[i].cast<double>();
    const Eigen::Vector3d d = (p - T.translation()).normalized();
    const auto hit = rc.cast(T.translation(), d, 200.0, lidar.min_range_m);
    ASSERT_TRUE(hit.has_value());
    EXPECT_EQ(w.surfaces[hit->surface].packed_label(), c.label[i]);
    EXPECT_NEAR(hit->range, (p - T.translation()).norm(), 1e-4);
    if (cls::is_ground(Label::semantic(c.label[i]))) {
      EXPECT_NEAR(p.z(), 0.0, 1e-4);
    }
    ++checked;
  }
  EXPECT_GT(checked, 500u);
}

TEST(Sweep, DistortionEqualsTheMotionOverTheSweep) {
  const World w = plane_and_pole();
  const Raycaster rc(w);
  LidarModel lidar = LidarModel::hdl64();
  lidar.range_noise_m = 0.0;
  const Eigen::Vector3d v(15.0, 1.0, 0.0);
  for (const double yaw_rate : {0.0, 0.5}) {
    const auto pose = [&](double t) {
      Eigen::Isometry3d T = lie::pose_from_xyzrpy(0, 0, 1.8, 0, 0, yaw_rate * t);
      T.translation() += v * t;
      return T;
    };
    std::mt19937_64 rng(2);
    const PointCloud c = simulate_sweep(rc, w, nullptr, nullptr, pose, 0.0, lidar, Weather{}, rng);
    ASSERT_EQ(c.time.size(), c.size());
    double max_tau = 0.0, max_road_skew = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double tau = c.time[i];
      max_tau = std::max(max_tau, tau);
      ASSERT_GE(tau, 0.0);
      ASSERT_LT(tau, lidar.period_s());
      const Eigen::Vector3d pl = c.xyz[i].cast<double>();
      const Eigen::Vector3d p = pose(tau) * pl;  // deskewed with the true pose at firing time
      const Eigen::Vector3d q = pose(0.0) * pl;  // taken as if fired at the sweep start
      if (Label::semantic(c.label[i]) != cls::road) continue;
      EXPECT_NEAR(p.z(), 0.0, 1e-4);  // deskewed points lie on the road exactly
      max_road_skew = std::max(max_road_skew, std::abs(q.z()));
      if (yaw_rate == 0.0) {
        EXPECT_NEAR((p - q - v * tau).norm(), 0.0, 1e-9);  // distortion = motion over tau
      } else {
        const double ang = yaw_rate * tau;  // analytic: rotation about z by w tau plus v tau
        const Eigen::Vector3d rotated(std::cos(ang) * pl.x() - std::sin(ang) * pl.y(),
                                      std::sin(ang) * pl.x() + std::cos(ang) * pl.y(), pl.z());
        EXPECT_NEAR((p - q - (rotated - pl) - v * tau).norm(), 0.0, 1e-9);
      }
    }
    EXPECT_GT(max_tau, 0.099);
    EXPECT_LT(max_road_skew, 1e-4);  // level motion: the road stays flat either way
  }
}

TEST(Weather, StrengthChangesWhatItShould) {
  const Scenario sc = small_scenario();
  const World w = generate_static_world(sc, 0);
  const Raycaster rc(w);
  LidarModel lidar = LidarModel::hdl64();
  lidar.columns = 720;
  const Eigen::Isometry3d T = vehicle_pose(sc.route(), sc.drives[0].profile, 30.0);
  const auto sweep = [&](const Weather& wx) {
    std::mt19937_64 rng(3);
    SweepStats st;
    const PointCloud c = simulate_sweep(
        rc, w, nullptr, nullptr, [&](double) { return T; }, 0.0, lidar, wx, rng, &st);
    return std::make_pair(c, st);
  };
  const auto [clear, s0] = sweep(Weather{});
  EXPECT_EQ(s0.particle_returns, 0u);
  Weather light, heavy;
  light.snow = 0.2;
  heavy.snow = 0.8;
  const auto [c1, s1] = sweep(light);
  const auto [c2, s2] = sweep(heavy);
  EXPECT_GT(s1.particle_returns, 100u);
  EXPECT_GT(s2.particle_returns, 3 * s1.particle_returns);
  for (std::size_t i = 0; i < c2.size(); ++i) {
    if (Label::semantic(c2.label[i]) != cls::outlier) continue;
    EXPECT_LT(c2.xyz[i].norm(), 25.1f);  // near range
    EXPECT_LT(c2.intensity[i], 0.11f);   // low intensity
  }
  Weather fog;
  fog.fog = 0.8;
  const auto [cf, sf] = sweep(fog);
  EXPECT_GT(sf.fog_drops, 1000u);
  const auto far_share = [](const PointCloud& c) {
    std::size_t far = 0;
    for (const auto& p : c.xyz) far += p.norm() > 40.0f;
    return double(far) / c.size();
  };
  EXPECT_LT(far_share(cf), 0.7 * far_share(clear));  // fog takes the far returns first
  Weather wet;
  wet.wet_road = 1.0;
  const auto [cw, sw] = sweep(wet);
  EXPECT_GT(sw.wet_drops, 1000u);
  std::size_t ground_clear = 0, ground_wet = 0;
  for (auto l : clear.label) ground_clear += cls::is_ground(Label::semantic(l));
  for (auto l : cw.label) ground_wet += cls::is_ground(Label::semantic(l));
  EXPECT_LT(ground_wet, ground_clear);
  EXPECT_EQ(clear.size() - ground_clear, cw.size() - ground_wet);  // only the ground is affected
}

TEST(Gnss, ErrorStatisticsMatchTheConfiguration) {
  GnssSpec g;
  g.online_jump_rate_per_s = 0.0;
  g.online_outage_rate_per_s = 0.0;
  g.ppk_bias_walk_m_per_sqrt_s = 0.0;
  g.online_bias_walk_m_per_sqrt_s = 0.0;
  const auto truth = [](double t) { return Eigen::Vector3d(10 * t, 0, 2); };
  const auto never = [](double) { return false; };
  for (const auto kind : {GnssKind::ppk, GnssKind::online}) {
    const auto fixes = simulate_gnss(kind, g, 2000.0, truth, never, 9);
    const double sigma = kind == GnssKind::ppk ? g.ppk_sigma_m : g.online_sigma_m;
    double sx = 0, sz = 0;
    for (const auto& f : fixes) {
      const Eigen::Vector3d e = f.position - truth(f.t);
      sx += e.x() * e.x();
      sz += e.z() * e.z();
    }
    EXPECT_NEAR(std::sqrt(sx / fixes.size()), sigma, 0.05 * sigma);
    EXPECT_NEAR(std::sqrt(sz / fixes.size()), 1.5 * sigma, 0.08 * sigma);  // vertical is worse
  }
  // Outages and tunnels remove fixes; jumps move them.
  GnssSpec bad;
  bad.online_outage_rate_per_s = 0.2;
  const auto denied = [](double t) { return t > 10 && t < 20; };
  const auto fixes = simulate_gnss(GnssKind::online, bad, 100.0, truth, denied, 4);
  EXPECT_LT(fixes.size(), 0.8 * 100.0 * bad.online_rate_hz);
  for (const auto& f : fixes) EXPECT_FALSE(f.t > 10 && f.t < 20);
}

TEST(Imu, MeasuresGravityAndTheTurnRate) {
  ImuSpec quiet;
  quiet.accel_sigma = quiet.gyro_sigma = quiet.accel_bias_walk = quiet.gyro_bias_walk = 0.0;
  const Route r = make_stadium_route(100, 50);
  DriveProfile d;
  d.yaw_wobble_rad = 0.0;
  d.speed_mps = 10.0;
  const auto pose = [&](double t) { return vehicle_pose(r, d, t); };
  const auto imu = simulate_imu(quiet, 30.0, pose, 1);
  ASSERT_EQ(imu.size(), 3000u);
  for (const ImuSample& m : imu) {
    const double s = d.speed_mps * m.t;
    const double k = r.curvature(s);
    const double v = d.speed_mps * (1.0 - k * d.lateral_offset_m);  // speed on the lane
    if (std::fmod(s, r.length()) < 1.0 || std::abs(std::fmod(s, r.length()) - 100.0) < 1.0)
      continue;
    EXPECT_NEAR(m.accel.z(), 9.80665, 1e-3);
    EXPECT_NEAR(m.gyro.z(), v * k / (1.0 - k * d.lateral_offset_m), 1e-4);  // = speed * curvature
    EXPECT_NEAR(m.accel.y(), k * v * v / (1.0 - k * d.lateral_offset_m), 2e-2);  // centripetal
  }
}

TEST(Drive, OutputIsByteIdenticalForAnyThreadCountAndReadable) {
  const Scenario sc = small_scenario();
  const ndtkit::test::TempDir d1("drive1"), d2("drive2");
  const DriveReport r1 = write_drive(sc, 1, d1, 1);
  write_drive(sc, 1, d2, 2);
  ASSERT_EQ(r1.scans, 3u);
  for (const char* f : {"velodyne/000002.bin", "labels/000002.label", "point_times/000002.bin",
                        "poses.txt", "times.txt", "gnss_ppk.txt", "gnss_online.txt", "imu.txt"}) {
    EXPECT_EQ(bytes(d1 / f), bytes(d2 / f)) << f;
  }
  const io::KittiSequence seq(d1);  // SemanticKITTI layout, identity calib: world poses
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_TRUE(seq.has_labels());
  const PointCloud scan = seq.scan(2);
  EXPECT_EQ(scan.size(), bytes(d1 / "point_times/000002.bin").size() / 4);
  EXPECT_NEAR((seq.T_lidar0_lidar(1).translation() -
               vehicle_pose(sc.route(), sc.drives[1].profile, 0.1).translation())
                  .norm(),
              0.0, 1e-9);
}

TEST(Drive, SimulatedSourceIsTheWrittenDriveWithoutTheFiles) {
  const Scenario sc = small_scenario();
  const ndtkit::test::TempDir d("drive_source");
  write_drive(sc, 1, d, 2);
  const io::KittiSequence disk(d);
  const SimulatedDrive mem(sc, 1);
  ASSERT_EQ(mem.size(), disk.size());
  EXPECT_EQ(mem.has_labels(), disk.has_labels());
  EXPECT_EQ(mem.has_point_times(), disk.has_point_times());
  EXPECT_DOUBLE_EQ(mem.sweep_period_s(), sc.lidar.period_s());
  for (std::size_t k = 0; k < mem.size(); ++k) {
    io::ReadReport rm, rd;
    const PointCloud a = mem.scan(k, &rm), b = disk.scan(k, &rd);
    EXPECT_EQ(a.xyz, b.xyz) << k;
    EXPECT_EQ(a.intensity, b.intensity) << k;
    EXPECT_EQ(a.label, b.label) << k;
    EXPECT_EQ(a.time, b.time) << k;
    EXPECT_TRUE(a.ring.empty());
    EXPECT_EQ(rm.points_read, rd.points_read);
    EXPECT_EQ(mem.stamp(k), disk.stamp(k)) << k;
    EXPECT_EQ(mem.T_lidar0_lidar(k).matrix(), disk.T_lidar0_lidar(k).matrix()) << k;
  }
  for (const auto kind : {GnssKind::ppk, GnssKind::online}) {
    const auto a = mem.gnss(kind), b = disk.gnss(kind);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_FALSE(a.empty());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].t, b[i].t);
      EXPECT_EQ(a[i].position, b[i].position);
      EXPECT_EQ(a[i].sigma_m, b[i].sigma_m);
    }
  }
  const auto ia = mem.imu(), ib = disk.imu();
  ASSERT_EQ(ia.size(), ib.size());
  for (std::size_t i = 0; i < ia.size(); ++i) {
    EXPECT_EQ(ia[i].t, ib[i].t);
    EXPECT_EQ(ia[i].accel, ib[i].accel);
    EXPECT_EQ(ia[i].gyro, ib[i].gyro);
  }
  EXPECT_THROW(mem.scan(mem.size()), InvalidArgument);
  EXPECT_NE(mem.name().find("drive 1"), std::string::npos);
}

TEST(Drive, SecondDriveChangesTheScene) {
  const Scenario sc = load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/suburban.yaml");
  const World a = generate_static_world(sc, 0), b = generate_static_world(sc, 1);
  const auto count = [](const World& w, std::uint16_t c) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < w.triangles.size(); ++i)
      n += w.surfaces[w.triangle_surface[i]].semantic == c;
    return n;
  };
  EXPECT_EQ(count(a, cls::building), count(b, cls::building));  // 2 added, 2 removed
  EXPECT_NE(a.vertices.size() == b.vertices.size() &&
                std::equal(a.vertices.begin(), a.vertices.end(), b.vertices.begin()),
            true);
  EXPECT_EQ(count(a, cls::road), count(b, cls::road));  // the road stays
  EXPECT_FALSE(generate_actors(sc, 0).empty());
}

TEST(Scenario, ErrorsNameTheKey) {
  const ndtkit::test::TempDir dir("scenario");
  const auto expect = [&](const std::string& yaml, const std::string& key) {
    std::ofstream(dir / "s.yaml") << yaml;
    try {
      load_scenario(dir / "s.yaml");
      FAIL() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expect("name: x\nroute: {type: stadium, a_m: 100, radius_m: 20}\ndrives: [{name: a}]\nbogus: 1\n",
         "scenario.bogus: unknown key");
  expect("route: {type: circle}\ndrives: [{name: a}]\n", "route.type");
  expect("drives: [{name: a, weather: {snow: 2}}]\n", "scenario.drives[0].weather");
  expect("drives: [{name: a, speed_mps: fast}]\n", "scenario.drives[0].speed_mps");
  expect("lidar: {model: hdl32}\ndrives: [{name: a}]\n", "lidar.model");
  expect("route: {type: stadium, a_m: 100, radius_m: 20}\n", "drives");
  EXPECT_THROW(load_scenario(dir / "missing.yaml"), IoError);
}
