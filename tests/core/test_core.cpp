// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/core/voxel_key.hpp"

using namespace ndtkit;
using lie::Mat3;
using lie::Vec3;
using lie::Vec6;

namespace {

std::vector<Vec3> test_angles() {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::vector<Vec3> out = {Vec3::Zero(), Vec3(1e-9, 0, 0), Vec3(0, 1e-7, 2e-7),
                           Vec3(0, 0, std::numbers::pi - 1e-6), Vec3(1, 2, 3).normalized() * 3.0};
  for (int i = 0; i < 50; ++i) out.push_back(Vec3(g(rng), g(rng), g(rng)));
  return out;
}

}  // namespace

TEST(Lie, So3ExpLogRoundTrip) {
  for (const Vec3& phi : test_angles()) {
    const Mat3 R = lie::so3_exp(phi);
    EXPECT_NEAR((R.transpose() * R - Mat3::Identity()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    if (phi.norm() < std::numbers::pi) {
      EXPECT_NEAR((lie::so3_log(R) - phi).norm(), 0.0, 1e-9) << phi.transpose();
    }
  }
}

TEST(Lie, LeftJacobianMatchesFiniteDifferences) {
  // Exp(phi + d) = Exp(Jl(phi) d) Exp(phi) to first order.
  const double h = 1e-6;
  for (const Vec3& phi : test_angles()) {
    if (phi.norm() > 3.0) continue;
    const Mat3 Jl = lie::so3_left_jacobian(phi);
    Mat3 num;
    for (int k = 0; k < 3; ++k) {
      const Vec3 d = Vec3::Unit(k) * h;
      const Vec3 plus = lie::so3_log(lie::so3_exp(phi + d) * lie::so3_exp(phi).transpose());
      const Vec3 minus = lie::so3_log(lie::so3_exp(phi - d) * lie::so3_exp(phi).transpose());
      num.col(k) = (plus - minus) / (2 * h);
    }
    EXPECT_NEAR((num - Jl).norm(), 0.0, 1e-6) << phi.transpose();
    EXPECT_NEAR((lie::so3_left_jacobian_inverse(phi) * Jl - Mat3::Identity()).norm(), 0.0, 1e-9);
    EXPECT_NEAR((lie::so3_right_jacobian(phi) - lie::so3_left_jacobian(-phi)).norm(), 0.0, 1e-15);
  }
}

TEST(Lie, Se3ExpLogAndAdjoint) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (int i = 0; i < 50; ++i) {
    Vec6 xi;
    for (int k = 0; k < 6; ++k) xi[k] = g(rng);
    if (xi.tail<3>().norm() > 3.0) xi.tail<3>() *= 3.0 / xi.tail<3>().norm();  // log's domain
    const Eigen::Isometry3d T = lie::se3_exp(xi);
    EXPECT_NEAR((lie::se3_log(T) - xi).norm(), 0.0, 1e-9);
    Vec6 eta;
    for (int k = 0; k < 6; ++k) eta[k] = 0.1 * g(rng);
    const Eigen::Isometry3d lhs = T * lie::se3_exp(eta) * T.inverse();
    const Eigen::Isometry3d rhs = lie::se3_exp(lie::se3_adjoint(T) * eta);
    EXPECT_NEAR((lhs.matrix() - rhs.matrix()).norm(), 0.0, 1e-9);
  }
}

TEST(Lie, RotationAngleAndRpy) {
  EXPECT_NEAR(lie::rotation_angle(lie::so3_exp(Vec3(0, 0, 1e-8))), 1e-8, 1e-20);
  EXPECT_NEAR(lie::rotation_angle(lie::so3_exp(Vec3(0.3, -0.2, 0.1))), Vec3(0.3, -0.2, 0.1).norm(),
              1e-12);
  EXPECT_NEAR(lie::rotation_angle(lie::so3_exp(Vec3(0, std::numbers::pi, 0))), std::numbers::pi,
              1e-9);
  const Mat3 R = lie::rotation_from_rpy(0.1, 0.2, 0.3);
  const Mat3 expected = lie::so3_exp(Vec3::UnitZ() * 0.3) * lie::so3_exp(Vec3::UnitY() * 0.2) *
                        lie::so3_exp(Vec3::UnitX() * 0.1);
  EXPECT_NEAR((R - expected).norm(), 0.0, 1e-14);
}

TEST(VoxelKey, PackUnpackRoundTripAndFloor) {
  for (const VoxelCoord& c :
       {VoxelCoord(0, 0, 0), VoxelCoord(-1, 2, -3), VoxelCoord(-(1 << 20), (1 << 20) - 1, 12345)}) {
    EXPECT_EQ(unpack_voxel(pack_voxel(c)), c);
  }
  EXPECT_EQ(voxel_coord(Vec3(-0.01, 0.99, 1.0), 1.0), VoxelCoord(-1, 0, 1));
  EXPECT_FALSE(voxel_in_range(VoxelCoord(1 << 20, 0, 0)));
}

TEST(PointCloud, VoxelDownsampleAveragesAndKeepsChannels) {
  PointCloud c;
  c.xyz = {Vec3f(0.1f, 0.1f, 0.1f), Vec3f(0.3f, 0.3f, 0.3f), Vec3f(1.5f, 0, 0)};
  c.intensity = {1, 3, 5};
  c.label = {7, 8, 9};
  const PointCloud d = voxel_downsample(c, 1.0);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NEAR(d.xyz[0].x(), 0.2f, 1e-6);
  EXPECT_FLOAT_EQ(d.intensity[0], 2.0f);
  EXPECT_EQ(d.label[0], 7u);
  EXPECT_THROW(voxel_downsample(c, 0.0), InvalidArgument);
}

TEST(PointCloud, TransformSelectAndConsistency) {
  PointCloud c;
  c.xyz = {Vec3f(1, 0, 0), Vec3f(0, 1, 0)};
  c.intensity = {1, 2};
  const Eigen::Isometry3d T = lie::pose_from_xyzrpy(1, 2, 3, 0, 0, std::numbers::pi / 2);
  const PointCloud t = transformed(c, T, "map");
  EXPECT_EQ(t.frame, "map");
  EXPECT_NEAR((t.xyz[0] - Vec3f(1, 3, 3)).norm(), 0.0f, 1e-6f);
  const PointCloud s = select(c, {0, 1});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_FLOAT_EQ(s.intensity[0], 2.0f);
  c.label = {1};
  EXPECT_THROW(c.check_consistent(), InvalidArgument);
  EXPECT_EQ(Label::semantic(Label::pack(40, 7)), 40);
  EXPECT_EQ(Label::instance(Label::pack(40, 7)), 7);
}

TEST(Deskew, UndoesConstantVelocityMotion) {
  PointCloud c;
  c.xyz = {Vec3f(10, 0, 0), Vec3f(10, 0, 0)};
  c.intensity = {1, 1};
  c.time = {0.0f, 0.05f};
  const Eigen::Isometry3d motion = lie::pose_from_xyzrpy(2.0, 0, 0, 0, 0, 0);  // over 0.1 s
  const PointCloud d = deskewed(c, motion, 0.1);
  EXPECT_NEAR((d.xyz[0] - Vec3f(10, 0, 0)).norm(), 0.0f, 1e-6f);
  EXPECT_NEAR((d.xyz[1] - Vec3f(11, 0, 0)).norm(), 0.0f, 1e-5f);  // fired 1 m further along
}

// Property: the tabulated deskew equals the exact SE(3) exponential point by point, for fast
// motions (2 m and 0.1 rad per sweep), far points and times slightly outside the sweep.
TEST(Deskew, MatchesTheExactExponentialAtEveryTime) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> pos(-100.0f, 100.0f), t(-0.002f, 0.102f);
  PointCloud c;
  for (int i = 0; i < 2000; ++i) {
    c.xyz.emplace_back(pos(rng), pos(rng), 0.1f * pos(rng));
    c.intensity.push_back(0.0f);
    c.time.push_back(t(rng));
  }
  c.time[0] = 0.0f;
  c.time[1] = 0.1f;
  for (const Eigen::Isometry3d& motion : {lie::pose_from_xyzrpy(2.0, 0.3, 0.05, 0.01, -0.02, 0.1),
                                          lie::pose_from_xyzrpy(-1.0, 0.0, 0.0, 0.0, 0.0, -0.05)}) {
    const PointCloud d = deskewed(c, motion, 0.1);
    const lie::Vec6 xi = lie::se3_log(motion);
    double worst = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Eigen::Vector3d exact = lie::se3_exp(xi * (c.time[i] / 0.1)) * c.xyz[i].cast<double>();
      worst = std::max(worst, (d.xyz[i].cast<double>() - exact).norm());
      EXPECT_EQ(d.time[i], 0.0f);
    }
    EXPECT_LT(worst, 1e-5) << "float rounding of 100 m coordinates is about 4e-6";
  }
}

namespace {

// A scan of `n` points with every channel, times spread over a 0.1 s sweep in firing order.
PointCloud swept_scan(std::size_t n) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> pos(-100.0f, 100.0f);
  PointCloud c;
  c.reserve(n, true, true, true);
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(pos(rng), pos(rng), 0.1f * pos(rng));
    c.intensity.push_back(static_cast<float>(i % 97));
    c.label.push_back(
        Label::pack(static_cast<std::uint16_t>(i % 7), static_cast<std::uint16_t>(i)));
    c.time.push_back(0.1f * static_cast<float>(i) / static_cast<float>(n));
    c.ring.push_back(static_cast<std::uint16_t>(i % 128));
  }
  return c;
}

}  // namespace

// The parts a large cloud is deskewed in change nothing: in place on 1 or 2 threads gives the
// copy's cloud bit for bit (100 000 points, 4 parts).
TEST(Deskew, InPlaceOnAnyThreadCountIsTheCopy) {
  const PointCloud c = swept_scan(100000);
  const Eigen::Isometry3d motion = lie::pose_from_xyzrpy(1.5, 0.2, 0.0, 0.0, 0.01, 0.08);
  const PointCloud copy = deskewed(c, motion, 0.1);
  for (int threads : {1, 2}) {
    PointCloud d = c;
    deskew(d, motion, 0.1, threads);
    EXPECT_EQ(d.xyz, copy.xyz) << threads << " threads";
    EXPECT_EQ(d.time, std::vector<float>(c.size(), 0.0f));
    EXPECT_EQ(d.label, c.label);
    EXPECT_EQ(d.ring, c.ring);
  }
  EXPECT_NE(copy.xyz, c.xyz);
  PointCloud bad = c;
  bad.time.pop_back();
  EXPECT_THROW(deskew(bad, motion, 0.1, 2), InvalidArgument);
  PointCloud good = c;
  EXPECT_THROW(deskew(good, motion, 0.0), InvalidArgument);
}

// Property: select keeps exactly the masked points in order, every channel with them.
TEST(PointCloud, SelectKeepsTheMaskedPointsOfEveryChannelInOrder) {
  const PointCloud c = swept_scan(5000);
  std::mt19937 rng(3);
  for (double share : {0.0, 0.3, 0.9, 1.0}) {
    std::bernoulli_distribution take(share);
    std::vector<std::uint8_t> keep(c.size());
    for (auto& k : keep) k = take(rng) ? static_cast<std::uint8_t>(1 + rng() % 255) : 0;
    const PointCloud s = select(c, keep);
    std::size_t j = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!keep[i]) continue;
      ASSERT_LT(j, s.size());
      EXPECT_EQ(s.xyz[j], c.xyz[i]);
      EXPECT_EQ(s.intensity[j], c.intensity[i]);
      EXPECT_EQ(s.label[j], c.label[i]);
      EXPECT_EQ(s.time[j], c.time[i]);
      EXPECT_EQ(s.ring[j], c.ring[i]);
      ++j;
    }
    EXPECT_EQ(s.size(), j);
    EXPECT_NO_THROW(s.check_consistent());
  }
}

// The vocabulary against semantic-kitti.yaml: 34 named classes; the transient set is outlier,
// the id range of the vehicle and people classes (10-32: ten named ids and the unused ones between
// them) and the eight moving-* classes (252-259).
TEST(SemanticKitti, NamesAndTransientClassesFollowTheDatasetTable) {
  int named = 0, transient = 0, named_transient = 0, ground = 0;
  for (std::uint32_t c = 0; c < 65536; ++c) {
    const auto id = static_cast<std::uint16_t>(c);
    const std::string_view n = semantic_kitti::name(id);
    named += !n.empty();
    transient += semantic_kitti::is_transient(id);
    named_transient += semantic_kitti::is_transient(id) && !n.empty();
    ground += semantic_kitti::is_ground(id);
    if (semantic_kitti::is_ground(id)) {
      EXPECT_FALSE(n.empty()) << c;
    }
    EXPECT_FALSE(semantic_kitti::is_transient(id) && semantic_kitti::is_ground(id)) << c;
  }
  EXPECT_EQ(named, 34);
  EXPECT_EQ(transient, 1 + 23 + 8);
  EXPECT_EQ(named_transient, 1 + 10 + 8);
  EXPECT_EQ(ground, 6);
  EXPECT_EQ(semantic_kitti::name(semantic_kitti::moving_car), "moving-car");
  EXPECT_EQ(semantic_kitti::name(semantic_kitti::other_ground), "other-ground");
  EXPECT_FALSE(semantic_kitti::is_transient(semantic_kitti::unlabeled));
}
