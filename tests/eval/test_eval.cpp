// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/eval/descriptivity.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::eval;

// evo's published figures for ORB-SLAM on KITTI 00 (shared/data/trajectories/res/*/stats.json).
TEST(EvalRealData, ReproducesEvoApeAndRpeForOrbOnKitti00) {
  NDTKIT_REQUIRE_DATA(gt, "trajectories/KITTI_00_gt.txt");
  NDTKIT_REQUIRE_DATA(orb, "trajectories/KITTI_00_ORB.txt");
  const io::Trajectory ref = io::read_kitti_trajectory(gt), est = io::read_kitti_trajectory(orb);
  PosePairs aligned = matched(ref, est);
  align_se3(aligned);
  const ErrorStats ape = statistics(ape_translation(aligned));
  EXPECT_NEAR(ape.rmse, 1.3034497145650266, 1e-6);
  EXPECT_NEAR(ape.mean, 1.1569971285389768, 1e-6);
  EXPECT_NEAR(ape.median, 1.065624769555848, 1e-6);
  EXPECT_NEAR(ape.std, 0.6002822693968323, 1e-6);
  EXPECT_NEAR(ape.max, 3.587949120678954, 1e-6);
  EXPECT_NEAR(ape.min, 0.06931322021483087, 1e-6);
  EXPECT_NEAR(ape.sse, 7715.073440292808, 1e-6 * 7715.07);  // a sum of 4541 squares
  const ErrorStats rpe = statistics(rpe_translation(matched(ref, est), 10.0));  // not aligned
  EXPECT_NEAR(rpe.rmse, 0.22626134329310163, 1e-6);
  EXPECT_NEAR(rpe.mean, 0.16901737200653275, 1e-6);
  EXPECT_NEAR(rpe.median, 0.13848432516645606, 1e-6);
  EXPECT_NEAR(rpe.max, 1.2722090778658726, 1e-6);
  EXPECT_NEAR(rpe.sse, 18.07155100048597, 1e-6 * 18.07);
  EXPECT_EQ(rpe.count, 353u);
}

TEST(Eval, UmeyamaRecoversAKnownTransform) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  const Eigen::Isometry3d T = lie::pose_from_xyzrpy(3, -2, 1, 0.1, -0.2, 2.0);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 50; ++i) {
    a.emplace_back(10 * g(rng), 10 * g(rng), g(rng));
    b.push_back(T * a.back());
  }
  EXPECT_NEAR((umeyama(a, b).matrix() - T.matrix()).norm(), 0.0, 1e-9);
  for (auto& p : b) p = 2.5 * p;
  Eigen::Affine3d S = umeyama(a, b, true);
  EXPECT_NEAR(S.linear().determinant(), 2.5 * 2.5 * 2.5, 1e-6);
  // An SE(3) alignment of fewer than 3 pose pairs is not determined: refused, saying why.
  PosePairs two{{T, T}, {T, T}};
  try {
    align_se3(two);
    FAIL() << "aligned 2 poses";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 3 associated poses, got 2"), std::string::npos);
  }
}

TEST(Eval, PositioningEquationsAndSuccess) {
  PosePairs p;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Isometry3d T = lie::pose_from_xyzrpy(i, 0, 0, 0, 0, 0.1 * i);
    p.ref.push_back(T);
    Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
    E.translation() = Eigen::Vector3d(i == 9 ? 2.0 : 0.1, 0, 0);  // one failure (> 1 m)
    E.linear() = lie::so3_exp(Eigen::Vector3d(0, 0, lie::rad(0.5)));
    p.est.push_back(T * E);
  }
  const PositioningReport r = evaluate_positioning(p);
  EXPECT_EQ(r.scans, 10u);
  EXPECT_EQ(r.successful, 9u);
  EXPECT_NEAR(r.success_pct, 90.0, 1e-12);
  EXPECT_NEAR(r.ate_pos_success_m, 0.1, 1e-12);
  EXPECT_NEAR(r.ate_pos_m, std::sqrt((9 * 0.01 + 4.0) / 10), 1e-12);
  EXPECT_NEAR(r.ate_rot_deg, 0.5, 1e-9);
  // Per axis of the reference lidar frame: the whole error is along x and about z (yaw).
  EXPECT_NEAR(r.rms_pos_axes_m.x(), r.ate_pos_m, 1e-12);
  EXPECT_NEAR(r.mean_pos_axes_m.x(), (9 * 0.1 + 2.0) / 10, 1e-12);
  EXPECT_NEAR(r.rms_pos_axes_m.tail<2>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.rms_rot_axes_deg.z(), 0.5, 1e-9);
  EXPECT_NEAR(r.mean_rot_axes_deg.z(), 0.5, 1e-9);
  EXPECT_NEAR(r.rms_rot_axes_deg.head<2>().norm(), 0.0, 1e-9);
  // A roll error of the estimate shows up as roll, whatever the reference's heading.
  PosePairs roll = p;
  for (std::size_t i = 0; i < roll.est.size(); ++i) {
    roll.est[i] =
        roll.ref[i] * lie::pose_from_xyzrpy(0, 0.05, 0, lie::rad(i % 2 ? 0.2 : -0.2), 0, 0);
  }
  const PositioningReport rr = evaluate_positioning(roll);
  EXPECT_NEAR(rr.rms_rot_axes_deg.x(), 0.2, 1e-9);
  EXPECT_NEAR(rr.mean_rot_axes_deg.x(), 0.0, 1e-9);
  EXPECT_NEAR(rr.rms_rot_axes_deg.tail<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(rr.mean_pos_axes_m.y(), 0.05, 1e-12);
  // A known map-to-reference offset is removed by Eq. 2.
  const Eigen::Isometry3d T_ref_map = lie::pose_from_xyzrpy(5, 5, 0, 0, 0, 0.3);
  PosePairs q = p;
  for (auto& e : q.est) e = T_ref_map.inverse() * e;
  EXPECT_NEAR(evaluate_positioning(q, T_ref_map).ate_pos_m, r.ate_pos_m, 1e-9);
}

TEST(Descriptivity, LogLikelihoodOfOneGaussianIsItsLogDensity) {
  registration::Gaussian g;
  const Eigen::Matrix3d C = Eigen::Vector3d(0.04, 0.09, 0.01).asDiagonal();
  ASSERT_TRUE(registration::make_gaussian({0.5, 0.5, 0.5}, C, 1e-6, 20, 0, g));
  const registration::NdtTarget t({g}, 1.0);
  const std::vector<Eigen::Vector3d> pts{{0.5, 0.5, 0.5}, {0.7, 0.5, 0.5}, {40, 40, 40}};
  const MapLikelihood ll = map_log_likelihood(t, pts);
  const double log_norm = -0.5 * std::log(std::pow(2 * M_PI, 3) * C.determinant());
  const double expected =
      (log_norm + (log_norm - 0.5 * 0.04 / 0.04) + std::log(kLikelihoodFloor)) / 3;
  EXPECT_NEAR(ll.mean_log_likelihood, expected, 1e-9);
  EXPECT_NEAR(ll.coverage, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(ll.mean_log_likelihood_covered, log_norm - 0.25, 1e-9);
}

TEST(Descriptivity, SamplesFollowTheCellsAndEntropyPrefersCrispClouds) {
  registration::Gaussian a, b;
  ASSERT_TRUE(registration::make_gaussian({0, 0, 0}, Eigen::Vector3d(1, 1, 1e-4).asDiagonal(), 1e-6,
                                          30, 0, a));
  ASSERT_TRUE(registration::make_gaussian({5, 0, 0}, Eigen::Vector3d(1, 1, 1e-4).asDiagonal(), 1e-6,
                                          10, 0, b));
  const registration::NdtTarget t({a, b}, 1.0);
  const auto s = sample_map(t, 40000, 3);
  std::size_t near_a = 0;
  double zz = 0.0;
  for (const auto& p : s) {
    near_a += p.x() < 2.5;
    zz += p.z() * p.z();
  }
  EXPECT_NEAR(static_cast<double>(near_a) / s.size(), 0.75, 0.02);  // weights 30 : 10
  EXPECT_NEAR(std::sqrt(zz / s.size()), 0.01, 0.001);
  EXPECT_EQ(sample_map(t, 100, 3), sample_map(t, 100, 3));  // deterministic for a seed
  // Two points d apart: E = -exp(-d^2 / sigma^2) per point.
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {0.03, 0, 0}};
  EXPECT_NEAR(point_cloud_entropy(two), -std::exp(-0.03 * 0.03 / (0.04 * 0.04)), 1e-12);
  // The same surface, blurred: higher (less negative) entropy.
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 0.05);
  std::vector<Eigen::Vector3d> crisp, blurred;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d p(0.02 * (i % 60), 0.02 * (i / 60), 0.0);
    crisp.push_back(p);
    blurred.push_back(p + Eigen::Vector3d(0, 0, n(rng)));
  }
  EXPECT_LT(point_cloud_entropy(crisp), point_cloud_entropy(blurred));
  EntropyConfig two_threads;
  two_threads.num_threads = 2;
  EXPECT_NEAR(point_cloud_entropy(blurred, two_threads), point_cloud_entropy(blurred), 1e-9);
}

TEST(Percentile, NearestRankAndEdges) {
  EXPECT_DOUBLE_EQ(eval::percentile({}, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(eval::percentile({5, 1, 4, 2, 3}, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(eval::percentile({5, 1, 4, 2, 3}, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(eval::percentile({5, 1, 4, 2, 3}, 1.0), 5.0);  // clamped to the last
  EXPECT_DOUBLE_EQ(eval::percentile({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 0.95), 10.0);
}

TEST(AlignmentCheck, AStraightPathLeavesTheRotationAboutItUndetermined) {
  eval::PosePairs line, turn;
  for (int i = 0; i < 20; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(1.0 * i, 0.001 * (i % 2), 0.0);  // 1 mm of wiggle
    line.ref.push_back(T), line.est.push_back(T);
    T.translation() = Eigen::Vector3d(10.0 * std::cos(0.1 * i), 10.0 * std::sin(0.1 * i), 0.0);
    turn.ref.push_back(T), turn.est.push_back(T);
  }
  const eval::AlignmentCheck a = eval::alignment_check(line), b = eval::alignment_check(turn);
  EXPECT_TRUE(a.degenerate);
  EXPECT_NEAR(a.spread_along_m, std::sqrt((20.0 * 20.0 - 1.0) / 12.0), 1e-9);  // a uniform 0..19
  EXPECT_LT(a.spread_across_m, 0.001);
  EXPECT_FALSE(b.degenerate);
  EXPECT_GT(b.spread_across_m, 1.0);
}
