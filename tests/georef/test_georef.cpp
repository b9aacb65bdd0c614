// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/descriptivity.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/georef/georef.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/open_drive.hpp"
#include "ndtkit/io/recording_writer.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/scenario.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::georef;

namespace {

Matrix6d info(double sigma_m, double sigma_rad) {
  Matrix6d I = Matrix6d::Zero();
  I.diagonal().head<3>().setConstant(1.0 / (sigma_m * sigma_m));
  I.diagonal().tail<3>().setConstant(1.0 / (sigma_rad * sigma_rad));
  return I;
}

/// A closed square loop of poses, 1 m apart, turning left at the corners.
std::vector<Eigen::Isometry3d> square_loop(int side) {
  std::vector<Eigen::Isometry3d> poses;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int k = 0; k < 4 * side; ++k) {
    poses.push_back(T);
    Eigen::Isometry3d step = lie::pose_from_xyzrpy(1.0, 0, 0, 0, 0, 0);
    if ((k + 1) % side == 0) step.linear() = lie::rotation_from_rpy(0, 0, lie::rad(90));
    T = T * step;
  }
  return poses;
}

double ate(const std::vector<Eigen::Isometry3d>& a, const std::vector<Eigen::Isometry3d>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    s += (a[i].translation() - b[i].translation()).squaredNorm();
  return std::sqrt(s / double(a.size()));
}

sim::Scenario short_suburban(double duration_s) {
  sim::Scenario sc = sim::load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/suburban.yaml");
  sc.lidar = sim::LidarModel::hdl64();
  for (auto& d : sc.drives) d.duration_s = duration_s;
  sc.drives.resize(1);
  sc.drives[0].weather = {};
  return sc;
}

/// Drive 0 of short_suburban(duration_s), written into a fresh temporary directory.
std::unique_ptr<test::TempDir> write_short_drive(const char* name, double duration_s) {
  auto dir = std::make_unique<test::TempDir>(name);
  sim::write_drive(short_suburban(duration_s), 0, *dir, 2);
  return dir;
}

}  // namespace

TEST(PoseGraph, LoopClosureRemovesOdometryDrift) {
  const auto truth = square_loop(10);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<RelativeEdge> edges;
  std::vector<Eigen::Isometry3d> odom{truth[0]};
  for (std::size_t k = 1; k < truth.size(); ++k) {
    Eigen::Isometry3d Z = truth[k - 1].inverse() * truth[k];
    const Eigen::Isometry3d noise = lie::pose_from_xyzrpy(0.02 * n(rng), 0.02 * n(rng), 0, 0, 0,
                                                          lie::rad(0.2) + lie::rad(0.1) * n(rng));
    Z = Z * noise;  // a biased yaw: the loop does not close
    edges.push_back({k - 1, k, Z, info(0.02, lie::rad(0.2)), false});
    odom.push_back(odom.back() * Z);
  }
  const double before = ate(truth, odom);
  EXPECT_GT(before, 0.5);
  edges.push_back({0, truth.size() - 1, truth.front().inverse() * truth.back(),
                   info(0.01, lie::rad(0.05)), false});
  const PoseGraphResult r = optimize_pose_graph(odom, edges, {});
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.final_cost, r.initial_cost);
  EXPECT_TRUE(r.poses[0].isApprox(truth[0]));  // no priors: the first node is the gauge
  EXPECT_LT(ate(truth, r.poses), 0.3 * before);
  // A wrong loop closure (3 m off) with the robust loss barely moves the solution.
  auto with_outlier = edges;
  with_outlier.push_back({5, 25,
                          truth[5].inverse() * truth[25] * lie::pose_from_xyzrpy(3, 0, 0, 0, 0, 0),
                          info(0.05, lie::rad(0.1)), true});
  const PoseGraphResult ro = optimize_pose_graph(r.poses, with_outlier, {});
  EXPECT_LT(ate(truth, ro.poses), ate(truth, r.poses) + 0.1);
}

TEST(PoseGraph, GnssPriorsAnchorTheGraphAndRejectAJump) {
  const auto truth = square_loop(8);
  std::vector<RelativeEdge> edges;
  for (std::size_t k = 1; k < truth.size(); ++k)
    edges.push_back(
        {k - 1, k, truth[k - 1].inverse() * truth[k], info(0.01, lie::rad(0.1)), false});
  std::vector<PositionPrior> priors;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    Eigen::Vector3d p =
        truth[k].translation() + Eigen::Vector3d(5.0, -3.0, 1.0);  // a shifted frame
    if (k == 10) p += Eigen::Vector3d(3.0, 0, 0);  // a GNSS jump: Huber keeps it from pulling
    priors.push_back({k, p, 0.02});
  }
  std::vector<Eigen::Isometry3d> init(truth.size(), Eigen::Isometry3d::Identity());
  for (std::size_t k = 0; k < truth.size(); ++k) init[k].translation() = truth[k].translation();
  // The initial headings are the truth's: the graph has to find the offset, not a rotation.
  for (std::size_t k = 0; k < truth.size(); ++k) init[k].linear() = truth[k].linear();
  const PoseGraphResult r = optimize_pose_graph(init, edges, priors);
  for (std::size_t k = 0; k < truth.size(); ++k) {
    EXPECT_LT(
        (r.poses[k].translation() - truth[k].translation() - Eigen::Vector3d(5, -3, 1)).norm(), 0.1)
        << k;
  }
  RelativeEdge bad{0, 1, Eigen::Isometry3d::Identity(), Matrix6d::Zero(), false};
  EXPECT_THROW(optimize_pose_graph(init, {bad}, {}), InvalidArgument);
  EXPECT_THROW(
      optimize_pose_graph(init, {{0, 999, Eigen::Isometry3d::Identity(), info(1, 1), false}}, {}),
      InvalidArgument);
}

// Two nodes joined by a stiff edge, and two priors that disagree with it by 4 cm in x and in z.
// The solution splits each disagreement by the priors' weights: x at the midpoint (equal
// sigmas), z 9:1 towards the second prior (the first one's vertical sigma is 3x larger).
TEST(PoseGraph, AVerticalSigmaWeighsHeightsOnItsOwn) {
  const std::vector<Eigen::Isometry3d> init(2, Eigen::Isometry3d::Identity());
  const std::vector<RelativeEdge> edges{
      {0, 1, Eigen::Isometry3d::Identity(), info(1e-4, 1e-4), false}};
  const std::vector<PositionPrior> priors{{0, Eigen::Vector3d(0, 0, 0), 0.02, 0.06},
                                          {1, Eigen::Vector3d(0.04, 0, 0.04), 0.02, 0.02}};
  const PoseGraphResult r = optimize_pose_graph(init, edges, priors);
  EXPECT_NEAR(r.poses[0].translation().x(), 0.02, 1e-3);        // equal weights: the midpoint
  EXPECT_NEAR(r.poses[0].translation().z(), 0.04 * 0.9, 1e-3);  // weights 1/9 : 1
  EXPECT_THROW(optimize_pose_graph(init, edges, {{0, Eigen::Vector3d::Zero(), 0.02, -1.0}}),
               InvalidArgument);
}

TEST(PoseGraph, GyroEdgesRemoveTheOdometrysRotationScatter) {
  // Odometry edges whose rotations scatter by 0.2 deg per edge (as the lidar odometry's yaw does),
  // GNSS positions, and exact gyro rotations between consecutive nodes: the fused headings follow
  // the gyro, without it they keep the scatter.
  const auto truth = square_loop(8);
  std::mt19937 rng(3);
  std::normal_distribution<double> yaw_noise(0.0, lie::rad(0.2));
  std::vector<RelativeEdge> edges;
  std::vector<RotationEdge> gyro;
  for (std::size_t k = 1; k < truth.size(); ++k) {
    Eigen::Isometry3d z = truth[k - 1].inverse() * truth[k];
    gyro.push_back({k - 1, k, z.linear(), lie::rad(0.01)});
    z.linear() = z.linear() * lie::rotation_from_rpy(0, 0, yaw_noise(rng));
    edges.push_back({k - 1, k, z, info(0.01, lie::rad(0.2)), false});
  }
  std::vector<PositionPrior> priors;
  for (std::size_t k = 0; k < truth.size(); ++k)
    priors.push_back({k, truth[k].translation(), 0.02});
  const auto rms_yaw = [&](const std::vector<Eigen::Isometry3d>& poses) {
    double s = 0.0;
    for (std::size_t k = 0; k < poses.size(); ++k)
      s += std::pow(lie::rotation_angle(truth[k].linear().transpose() * poses[k].linear()), 2);
    return lie::deg(std::sqrt(s / double(poses.size())));
  };
  std::vector<Eigen::Isometry3d> init = truth;
  for (auto& T : init) T = T * lie::pose_from_xyzrpy(0.05, -0.05, 0, 0, 0, 0.5);
  const double without = rms_yaw(optimize_pose_graph(init, edges, priors).poses);
  const double with = rms_yaw(optimize_pose_graph(init, edges, priors, {}, gyro).poses);
  EXPECT_GT(without, 0.08);
  EXPECT_LT(with, 0.5 * without);
  EXPECT_THROW(
      optimize_pose_graph(init, edges, priors, {}, {{0, 999, Eigen::Matrix3d::Identity(), 0.01}}),
      InvalidArgument);
  EXPECT_THROW(
      optimize_pose_graph(init, edges, priors, {}, {{0, 1, Eigen::Matrix3d::Identity(), 0.0}}),
      InvalidArgument);
}

TEST(PoseGraph, AnAttitudePriorHoldsTheRollThatCollinearFixesLeaveFree) {
  // Nodes 1 m apart on a straight line along x, exact odometry, exact fixes on that line. The
  // initial poses are all rolled 30 deg about x: the fixes and edges fit them as well as the
  // truth, so only an attitude prior (here on node 0, 0.5 deg) brings the roll back.
  std::vector<Eigen::Isometry3d> truth, init;
  std::vector<RelativeEdge> edges;
  std::vector<PositionPrior> priors;
  const Eigen::Isometry3d roll = lie::pose_from_xyzrpy(0, 0, 0, lie::rad(30), 0, 0);
  for (std::size_t k = 0; k < 20; ++k) {
    truth.push_back(lie::pose_from_xyzrpy(double(k), 0, 0, 0, 0, 0));
    init.push_back(truth.back() * roll);
    priors.push_back({k, truth.back().translation(), 0.02});
    if (k > 0)
      edges.push_back(
          {k - 1, k, truth[k - 1].inverse() * truth[k], info(0.01, lie::rad(0.1)), false});
  }
  const auto max_angle = [&](const std::vector<Eigen::Isometry3d>& poses) {
    double worst = 0.0;
    for (std::size_t k = 0; k < poses.size(); ++k)
      worst = std::max(
          worst, lie::deg(lie::rotation_angle(truth[k].linear().transpose() * poses[k].linear())));
    return worst;
  };
  EXPECT_GT(max_angle(optimize_pose_graph(init, edges, priors).poses), 29.0);
  const std::vector<AttitudePrior> attitude{{0, Eigen::Matrix3d::Identity(), lie::rad(0.5)}};
  const PoseGraphResult r = optimize_pose_graph(init, edges, priors, {}, {}, attitude);
  EXPECT_LT(max_angle(r.poses), 0.01);
  EXPECT_LT(ate(truth, r.poses), 1e-3);
  EXPECT_THROW(
      optimize_pose_graph(init, edges, priors, {}, {}, {{99, Eigen::Matrix3d::Identity(), 0.01}}),
      InvalidArgument);
  EXPECT_THROW(
      optimize_pose_graph(init, edges, priors, {}, {}, {{0, Eigen::Matrix3d::Identity(), 0.0}}),
      InvalidArgument);
}

TEST(GnssIns, PositionsInterpolatedHeadingFromTheTrackAndGapsBridged) {
  std::vector<io::GnssFix> fixes;
  for (int i = 0; i <= 50; ++i) {
    if (i >= 20 && i < 30) continue;  // a 1 s outage
    const double t = 0.1 * i;
    fixes.push_back(
        {t, Eigen::Vector3d(10.0 * t * std::cos(0.5), 10.0 * t * std::sin(0.5), 2.0), 0.02});
  }
  std::vector<double> stamps;
  for (int i = 0; i <= 50; ++i) stamps.push_back(0.1 * i);
  GnssInsConfig cfg;
  cfg.max_gap_s = 0.5;  // the outage is not interpolated across
  const GnssInsTrajectory g = gnss_ins_trajectory(stamps, fixes, {}, cfg);
  ASSERT_EQ(g.T_world_lidar.size(), stamps.size());
  EXPECT_FALSE(g.has_fix[25]);
  EXPECT_TRUE(g.has_fix[5]);
  for (std::size_t k = 0; k < stamps.size(); ++k) {
    const Eigen::Vector3d expect(10.0 * stamps[k] * std::cos(0.5), 10.0 * stamps[k] * std::sin(0.5),
                                 2.0);
    EXPECT_LT((g.T_world_lidar[k].translation() - expect).norm(), 1e-6) << k;  // bridged linearly
    const Eigen::Matrix3d& R = g.T_world_lidar[k].linear();
    EXPECT_NEAR(std::atan2(R(1, 0), R(0, 0)), 0.5, 1e-6) << k;
  }
  const auto v = initial_velocity_of(g, stamps);
  ASSERT_TRUE(v);
  EXPECT_NEAR(v->x(), 10.0, 1e-6);
  EXPECT_THROW(gnss_ins_trajectory(stamps, {}, {}), InvalidArgument);
}

TEST(GnssDeskew, VelocityIsTheCentralDifferenceWithItsSigma) {
  std::vector<io::GnssFix> fixes;
  for (int i = 0; i <= 40; ++i) {
    const double t = 0.1 * i;  // constant acceleration: 5 m/s at t = 0, 2 m/s^2
    fixes.push_back({t, Eigen::Vector3d(5.0 * t + t * t, -1.0 * t, 3.0), 0.02});
  }
  const auto v = gnss_velocity(fixes, 2.0, 0.5, 1.0);
  ASSERT_TRUE(v);
  EXPECT_LT((v->v_world - Eigen::Vector3d(9.0, -1.0, 0.0)).norm(), 1e-9);  // exact at the centre
  EXPECT_NEAR(v->sigma_mps, std::sqrt(2.0) * 0.02, 1e-12);
  EXPECT_FALSE(gnss_velocity(fixes, 3.8, 0.5, 1.0));  // the window leaves the data
  EXPECT_THROW(gnss_velocity(fixes, 2.0, 0.0, 1.0), InvalidArgument);
}

// On a simulated drive, PPK fixes give each sweep's translation in its start's lidar frame to
// within a few millimetres of the truth; online GNSS (sigma 0.5 m) is too noisy and is not used.
TEST(GnssDeskew, SweepTranslationsFromPpkMatchTheTruthAndOnlineGnssIsNotUsed) {
  const auto tmp = write_short_drive("gnss_deskew", 3.0);
  const std::filesystem::path& dir = *tmp;
  const io::KittiSequence seq(dir);
  const auto imu = io::read_imu(dir / "imu.txt");
  const auto& truth = seq.lidar_poses();
  std::vector<double> stamps;
  for (std::size_t k = 0; k < seq.size(); ++k) stamps.push_back(seq.stamp(k));
  GnssDeskewConfig cfg;
  cfg.max_sigma_mps = 0.1;  // on (the default is off)
  const auto ppk =
      gnss_sweep_translations(stamps, 0.1, io::read_gnss(dir / "gnss_ppk.txt"), imu, cfg);
  ASSERT_EQ(ppk.size(), seq.size());
  std::size_t used = 0;
  double worst = 0.0;
  for (std::size_t k = 0; k + 1 < seq.size(); ++k) {
    if (!ppk[k]) continue;
    ++used;
    const Eigen::Vector3d t_true = (truth[k].inverse() * truth[k + 1]).translation();
    ASSERT_GT(t_true.norm(), 0.3);  // the vehicle moves
    worst = std::max(worst, (*ppk[k] - t_true).norm());
  }
  EXPECT_GE(used, seq.size() / 2);  // all but the ends of the data (the velocity window)
  EXPECT_LT(worst, 0.02);
  const auto online =
      gnss_sweep_translations(stamps, 0.1, io::read_gnss(dir / "gnss_online.txt"), imu, cfg);
  for (const auto& t : online) EXPECT_FALSE(t);
  GnssDeskewConfig off;
  off.max_sigma_mps = 0.0;
  for (const auto& t :
       gnss_sweep_translations(stamps, 0.1, io::read_gnss(dir / "gnss_ppk.txt"), imu, off))
    EXPECT_FALSE(t);
}

TEST(LoopCandidates, NearestEarlierScanWithinRadiusAndTimeGap) {
  std::vector<Eigen::Vector3d> pos;
  std::vector<double> stamps;
  for (int k = 0; k < 120; ++k) {  // a circle of 100 scans, then 20 more: the revisit
    const double a = 2.0 * 3.14159265 * k / 100.0;
    pos.emplace_back(30.0 * std::cos(a), 30.0 * std::sin(a), 0.0);
    stamps.push_back(0.1 * k);
  }
  LoopClosureConfig cfg;
  cfg.search_radius_m = 5.0;
  cfg.min_time_gap_s = 5.0;
  cfg.candidate_stride = 5;
  const auto c = find_loop_candidates(pos, stamps, cfg);
  ASSERT_FALSE(c.empty());
  for (const auto& l : c) {
    EXPECT_GE(stamps[l.query] - stamps[l.match], 5.0);
    EXPECT_LE(l.distance_m, 5.0);
    EXPECT_GE(l.query, 97u);
    if (l.query >= 100) {
      EXPECT_EQ(l.match, l.query - 100);
    }
  }
}

TEST(MapQuality, PlaneVarianceIsTheNoiseAndNoiseRaisesTheEntropies) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> mme, ent;
  for (const double sigma : {0.01, 0.03}) {
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 40000; ++i) pts.emplace_back(u(rng), u(rng), sigma * n(rng));
    eval::MapQualityConfig mq;
    mq.max_points = 3000;
    const auto q = eval::map_quality(pts, mq);
    EXPECT_NEAR(q.mean_plane_variance, sigma * sigma, 0.25 * sigma * sigma);
    mme.push_back(q.mean_map_entropy);
    eval::EntropyConfig ec;
    ec.max_points = 3000;
    ent.push_back(eval::point_cloud_entropy(pts, ec));
  }
  EXPECT_LT(mme[0], mme[1]);
  EXPECT_LT(ent[0], ent[1]);  // Eq. 1: a crisper cloud has the lower (more negative) entropy
}

// The whole chain on a short simulated drive (PPK GNSS, IMU): every graph variant near the
// truth, a loop verified between two scans of the same street, and the true poses' cloud the
// crispest (a sanity check of the metric).
TEST(Georef, SimulatedDriveChainAndEntropySanity) {
  const auto tmp = write_short_drive("georef", 4.0);
  const std::filesystem::path& dir = *tmp;
  const io::KittiSequence seq(dir);
  const auto gnss = io::read_gnss(dir / "gnss_ppk.txt");
  const auto imu = io::read_imu(dir / "imu.txt");
  GeorefConfig cfg;
  cfg.num_threads = 2;
  cfg.loops.min_time_gap_s = 2.5;
  cfg.loops.search_radius_m = 40.0;
  cfg.loops.candidate_stride = 5;
  const GeorefResult r = georeference(seq, gnss, imu, cfg);
  ASSERT_NE(r.find("gnss_ins"), nullptr);
  ASSERT_NE(r.find("graph_gnss"), nullptr);
  EXPECT_EQ(r.frame, "world");
  EXPECT_EQ(r.best().name, "graph_gnss");
  const auto& truth = seq.lidar_poses();
  EXPECT_LT(ate(truth, r.find("graph_gnss")->poses), 0.1);
  EXPECT_LT(ate(truth, r.find("odometry")->poses), 0.3);
  ASSERT_FALSE(r.loops.empty());
  for (const auto& l : r.loops) {
    if (!l.accepted) continue;
    const Eigen::Isometry3d E =
        (truth[l.match].inverse() * truth[l.query]).inverse() * l.T_match_query;
    EXPECT_LT(E.translation().norm(), 0.05) << l.query << " -> " << l.match;
  }
  CloudConfig cc;
  cc.scan_stride = 4;
  const auto score = [&](const std::vector<Eigen::Isometry3d>& poses) {
    const PointCloud c = accumulate_cloud(seq, poses, cc, "world", 2);
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : c.xyz) pts.push_back(p.cast<double>());
    eval::EntropyConfig ec;
    ec.max_points = 20000;
    ec.num_threads = 2;
    return eval::point_cloud_entropy(pts, ec);
  };
  const double e_truth = score(truth);
  EXPECT_LT(e_truth, score(r.find("gnss_ins")->poses));
  EXPECT_LT(e_truth, score(r.find("graph_gnss")->poses));
}

TEST(Georef, AStraightDriveKeepsItsOrientationWithGnss) {
  // 2 s of the suburban drive, about 20 m of straight road: the GNSS fixes lie on a line, and
  // fitting the odometry to them by a rotation would leave the roll about the road to noise
  // (it came out 136 deg off before the fit checked how well the fixes fix a rotation).
  const auto tmp = write_short_drive("georef_straight", 2.0);
  const std::filesystem::path& dir = *tmp;
  const io::KittiSequence seq(dir);
  GeorefConfig cfg;
  cfg.num_threads = 2;
  const GeorefResult r =
      georeference(seq, io::read_gnss(dir / "gnss_ppk.txt"), io::read_imu(dir / "imu.txt"), cfg);
  ASSERT_NE(r.find("graph_gnss"), nullptr);
  const auto& truth = seq.lidar_poses();
  const auto& est = r.find("graph_gnss")->poses;
  ASSERT_EQ(est.size(), truth.size());
  for (std::size_t k = 0; k < est.size(); ++k) {
    const double deg = Eigen::AngleAxisd(truth[k].linear().transpose() * est[k].linear()).angle() *
                       180.0 / std::numbers::pi;
    EXPECT_LT(deg, 1.0) << "scan " << k;
  }
  EXPECT_LT(ate(truth, est), 0.1);
}

// The same simulated drive as a KITTI folder, an MCAP file and a ROS 1 bag (ndtkit's writers):
// the same scans, so the same odometry; only the stamps are rounded to nanoseconds.
TEST(Drives, OdometryIsTheSameFromAKittiFolderMcapAndARos1Bag) {
  const auto tmp = write_short_drive("drive_formats", 1.0);
  const io::KittiSequence kitti(*tmp);
  for (const io::RecordingFormat f : {io::RecordingFormat::mcap, io::RecordingFormat::rosbag1}) {
    io::RecordingWriteOptions w;
    w.format = f;
    w.geodetic_origin = io::Geodetic{60.4518, 22.2666, 25.0};  // the folder's frame on Earth
    const auto path = *tmp / (f == io::RecordingFormat::mcap ? "drive.mcap" : "drive.bag");
    ASSERT_EQ(io::write_recording(kitti, path, w), kitti.size());
    const auto rec = io::open_scan_source(path);
    ASSERT_EQ(rec->size(), kitti.size());
    // The fixes come back in the frame they left, once the recording is read at that origin.
    io::DriveOptions at;
    at.geodetic_origin = w.geodetic_origin;
    const auto placed = io::open_scan_source(path, at);
    const auto sent = kitti.gnss(io::GnssKind::online), got = placed->gnss(io::GnssKind::online);
    ASSERT_FALSE(got.empty());
    EXPECT_EQ(placed->geodetic_origin(), w.geodetic_origin);
    const double t0 = kitti.stamp(0) - 1.0, t1 = kitti.stamp(kitti.size() - 1) + 1.0;
    EXPECT_EQ(got.size(), std::count_if(sent.begin(), sent.end(), [&](const io::GnssFix& g) {
                return g.t >= t0 && g.t <= t1;
              }));
    for (const io::GnssFix& g : got) {
      const auto s = io::nearest_fix(sent, g.t, 1e-6);
      ASSERT_TRUE(s) << g.t;
      EXPECT_LT((s->position - g.position).norm(), 1e-6);
      EXPECT_NEAR(s->sigma_m, g.sigma_m, 1e-9);
    }
    ASSERT_TRUE(rec->has_labels() && rec->has_point_times());
    for (std::size_t i = 0; i < kitti.size(); ++i) {
      const PointCloud x = rec->scan(i), y = kitti.scan(i);
      ASSERT_EQ(x.xyz, y.xyz);
      ASSERT_EQ(x.label, y.label);
      ASSERT_EQ(x.time, y.time);
      ASSERT_NEAR(rec->stamp(i), kitti.stamp(i), 1e-9);
    }
    GeorefConfig cfg;
    const auto a = run_odometry(kitti, {}, {}, cfg), b = run_odometry(*rec, {}, {}, cfg);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i)
      EXPECT_LT((a[i].T_odom_lidar.translation() - b[i].T_odom_lidar.translation()).norm(), 1e-9)
          << i;
  }
}
