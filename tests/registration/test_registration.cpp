// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/ndt_cost.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::registration;

namespace {

/// Random Gaussians on a 1 m grid around the origin and source elements near them, placed away
/// from leaf boundaries so that finite differences do not change correspondences.
struct FdProblem {
  std::unique_ptr<NdtTarget> target;
  std::vector<Eigen::Vector3d> points;
  std::vector<Gaussian> cells;
  Eigen::Isometry3d T = lie::pose_from_xyzrpy(0.05, -0.03, 0.02, 0.02, -0.01, 0.03);
};

FdProblem make_fd_problem() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  FdProblem p;
  std::vector<Gaussian> target;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d m(std::floor(6 * u(rng)) + 0.5 + 0.1 * u(rng),
                            std::floor(6 * u(rng)) + 0.5 + 0.1 * u(rng), 0.5 + 0.1 * u(rng));
    Eigen::Matrix3d A;
    for (int k = 0; k < 9; ++k) A(k / 3, k % 3) = 0.3 * u(rng);
    Gaussian g;
    if (!make_gaussian(m, A * A.transpose() + 0.002 * Eigen::Matrix3d::Identity(), 0.01, 10, 0,
                       g)) {
      continue;
    }
    target.push_back(g);
    for (int k = 0; k < 5; ++k) {
      p.points.push_back(p.T.inverse() *
                         (m + Eigen::Vector3d(0.2 * u(rng), 0.2 * u(rng), 0.1 * u(rng))));
    }
    Gaussian s = g;
    s.mean = p.T.inverse() * (m + Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.05 * u(rng)));
    s.cov = p.T.linear().transpose() * (0.5 * g.cov + 0.01 * Eigen::Matrix3d::Identity()) *
            p.T.linear();
    p.cells.push_back(s);
  }
  p.target = std::make_unique<NdtTarget>(target, 1.0);
  return p;
}

void check_derivatives(const std::function<CostEvaluation(const Eigen::Isometry3d&, bool)>& eval,
                       const Eigen::Isometry3d& T) {
  const CostEvaluation c = eval(T, true);
  ASSERT_GT(c.correspondences, 50u);
  const double h = 1e-5;
  const auto f = [&](const Vector6d& d) { return eval(apply_perturbation(T, d), false).cost; };
  Vector6d g_num;
  Matrix6d H_num;
  for (int i = 0; i < 6; ++i) {
    const Vector6d ei = Vector6d::Unit(i) * h;
    g_num[i] = (f(ei) - f(-ei)) / (2 * h);
    for (int j = 0; j < 6; ++j) {
      const Vector6d ej = Vector6d::Unit(j) * h;
      H_num(i, j) = (f(ei + ej) - f(ei - ej) - f(-ei + ej) + f(-ei - ej)) / (4 * h * h);
    }
  }
  const double gs = c.gradient.norm(), hs = c.hessian.norm();
  EXPECT_LT((g_num - c.gradient).norm(), 1e-6 * gs + 1e-7) << g_num.transpose() << "\n"
                                                           << c.gradient.transpose();
  EXPECT_LT((H_num - c.hessian).norm(), 1e-4 * hs) << H_num << "\n\n" << c.hessian;
  EXPECT_LT((c.hessian - c.hessian.transpose()).norm(), 1e-12 * hs);
}

}  // namespace

TEST(NdtCost, P2dDerivativesMatchCentralDifferences) {
  const FdProblem p = make_fd_problem();
  RegistrationSettings s;
  s.neighbourhood = Neighbourhood::k27;
  check_derivatives([&](const Eigen::Isometry3d& T,
                        bool d) { return evaluate_p2d(*p.target, p.points, T, s, d); },
                    p.T);
}

TEST(NdtCost, D2dDerivativesMatchCentralDifferences) {
  const FdProblem p = make_fd_problem();
  RegistrationSettings s;
  s.d2d_neighbourhood = Neighbourhood::k27;
  check_derivatives(
      [&](const Eigen::Isometry3d& T, bool d) { return evaluate_d2d(*p.target, p.cells, T, s, d); },
      p.T);
}

// EA-NDT leaves can hold many cells: here 60 target cells share the leaves around 3 source
// cells (or points, for P2D), 180 pairs in one chunk (more than the chunk reserves). Every pair is
// within the 27 visited leaves, so the cost is the plain sum over all pairs (sum) or, per source
// cell, sum f^2 / sum f (soft), computed here pair by pair.
TEST(NdtCost, CostOfCrowdedLeavesIsTheSumOverEveryPair) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const auto random_gaussian = [&](const Eigen::Vector3d& centre, double spread) {
    Eigen::Matrix3d A;
    for (int k = 0; k < 9; ++k) A(k / 3, k % 3) = 0.3 * u(rng);
    Gaussian g;
    EXPECT_TRUE(make_gaussian(centre + spread * Eigen::Vector3d(u(rng), u(rng), u(rng)),
                              A * A.transpose() + 0.01 * Eigen::Matrix3d::Identity(), 0.01, 10, 0,
                              g));
    return g;
  };
  const Eigen::Vector3d centre(0.5, 0.5, 0.5);  // the middle of leaf (0, 0, 0)
  std::vector<Gaussian> target, source;
  for (int i = 0; i < 60; ++i) target.push_back(random_gaussian(centre, 0.45));
  for (int i = 0; i < 3; ++i) source.push_back(random_gaussian(centre, 0.3));
  const NdtTarget map(target, 1.0);
  const Eigen::Isometry3d T = lie::pose_from_xyzrpy(0.02, -0.01, 0.01, 0.01, 0.0, -0.02);
  const GaussConstants k = gauss_constants(1.0, 0.55);
  // An evaluation against its pair-by-pair sum: every pair counted, the cost, its derivatives.
  const auto check_sum = [&](const auto& evaluate, std::size_t pairs, double expected) {
    const CostEvaluation c = evaluate(T, true);
    EXPECT_EQ(c.correspondences, pairs);
    EXPECT_NEAR(c.cost, expected, 1e-12 * std::abs(expected));
    check_derivatives(evaluate, T);
  };
  for (const D2dMatch m : {D2dMatch::sum, D2dMatch::soft}) {
    SCOPED_TRACE(to_string(m));
    double expected = 0.0;
    for (const Gaussian& s : source) {
      double sum = 0.0, sum_sq = 0.0;
      const Eigen::Vector3d x = T * s.mean;
      const Eigen::Matrix3d C = T.linear() * s.cov * T.linear().transpose();
      for (const Gaussian& g : target) {
        const Eigen::Vector3d e = x - g.mean;
        const double f = k.d1 * std::exp(-0.5 * k.d2 * e.dot((C + g.cov).inverse() * e));
        sum += f;
        sum_sq += f * f;
      }
      expected += m == D2dMatch::sum ? sum : sum_sq / sum;
    }
    RegistrationSettings settings;
    settings.d2d_match = m;
    check_sum([&](const Eigen::Isometry3d& Tq,
                  bool d) { return evaluate_d2d(map, source, Tq, settings, d); },
              source.size() * target.size(), expected);
  }
  // P2D goes through the same pairs (C = 0): the source means as points, every term summed.
  std::vector<Eigen::Vector3d> points;
  double expected = 0.0;
  for (const Gaussian& s : source) {
    points.push_back(s.mean);
    for (const Gaussian& g : target) {
      const Eigen::Vector3d e = T * s.mean - g.mean;
      expected += k.d1 * std::exp(-0.5 * k.d2 * e.dot(g.cov.inverse() * e));
    }
  }
  RegistrationSettings settings;
  settings.neighbourhood = Neighbourhood::k27;
  check_sum([&](const Eigen::Isometry3d& Tq,
                bool d) { return evaluate_p2d(map, points, Tq, settings, d); },
            points.size() * target.size(), expected);
}

TEST(NdtCost, SoftClassMatchedD2dDerivativesMatchCentralDifferences) {
  FdProblem p = make_fd_problem();
  // Label the cells with mixed label vectors so that the soft weights differ from 0 and 1.
  std::vector<Gaussian> target = p.target->cells();
  for (std::size_t i = 0; i < target.size(); ++i) {
    map::LabelVector lv{static_cast<std::uint8_t>(50 + i % 3), static_cast<std::uint8_t>(70),
                        0.6f + 0.1f * static_cast<float>(i % 3), 0.2f};
    target[i].label = map::pack_label_vector(lv);
  }
  for (std::size_t i = 0; i < p.cells.size(); ++i) {
    p.cells[i].label =
        map::pack_label_vector({static_cast<std::uint8_t>(50 + i % 2), 0, 1.0f, 0.0f});
  }
  const NdtTarget labelled(target, 1.0);
  RegistrationSettings s;
  s.class_match = ClassMatch::soft;
  check_derivatives(
      [&](const Eigen::Isometry3d& T, bool d) { return evaluate_d2d(labelled, p.cells, T, s, d); },
      p.T);
  // The soft weights change the cost: it is not the unweighted one.
  RegistrationSettings off = s;
  off.class_match = ClassMatch::off;
  EXPECT_LT(std::abs(evaluate_d2d(labelled, p.cells, p.T, s, false).cost),
            std::abs(evaluate_d2d(labelled, p.cells, p.T, off, false).cost));
}

TEST(NdtCost, BestAndSoftMatchD2dDerivativesMatchCentralDifferences) {
  const FdProblem p = make_fd_problem();
  RegistrationSettings sum;
  const CostEvaluation summed = evaluate_d2d(*p.target, p.cells, p.T, sum, false);
  for (const D2dMatch m : {D2dMatch::best, D2dMatch::soft}) {
    SCOPED_TRACE(to_string(m));
    RegistrationSettings s;
    s.d2d_match = m;
    check_derivatives([&](const Eigen::Isometry3d& T,
                          bool d) { return evaluate_d2d(*p.target, p.cells, T, s, d); },
                      p.T);
    // Neither is the sum: one term per cell, or a mean of the terms, scores less.
    const CostEvaluation c = evaluate_d2d(*p.target, p.cells, p.T, s, false);
    EXPECT_GT(c.cost, summed.cost);
    EXPECT_LT(c.cost, 0.0);
  }
}

// The simulated highway's failure in miniature (docs/registration.md): a road of flat 1 m cells in
// two layers (it lies on a leaf boundary) and guard rails of line cells 0.6 m above it on both
// sides. The scan's 4 m cells: rail segments (lines) and one road cell. Summed over the 27 visited
// leaves, the rail lines score higher lying in the dense road than on the rails, and the cost
// prefers the scan 0.6 m low; with the best or the soft match, the truth wins.
TEST(NdtCost, BestAndSoftMatchD2dAreNotDrawnToDenseTargetCells) {
  const auto cell = [](double x, double y, double z, const Eigen::Vector3d& var) {
    Gaussian g;
    EXPECT_TRUE(make_gaussian({x, y, z}, var.asDiagonal(), 0.0, 50, 0, g));
    return g;
  };
  std::vector<Gaussian> target;
  for (double x = -9.5; x < 10.0; x += 1.0) {
    for (double y = -3.5; y < 4.0; y += 1.0) {
      for (const double z : {-0.02, 0.02}) target.push_back(cell(x, y, z, {0.083, 0.083, 0.001}));
    }
    for (const double y : {-3.5, 3.5}) target.push_back(cell(x, y, 0.6, {0.083, 0.001, 0.001}));
  }
  const NdtTarget map(target, 1.0);
  std::vector<Gaussian> scan;
  for (const double x : {-6.0, -2.0, 2.0, 6.0}) {
    for (const double y : {-3.5, 3.5}) scan.push_back(cell(x, y, 0.6, {1.33, 0.013, 0.013}));
  }
  scan.push_back(cell(0.0, 0.0, 0.0, {1.33, 1.33, 0.013}));
  const Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d low = lie::pose_from_xyzrpy(0, 0, -0.6, 0, 0, 0);
  RegistrationSettings s;
  EXPECT_LT(evaluate_d2d(map, scan, low, s, false).cost,
            evaluate_d2d(map, scan, truth, s, false).cost);  // the sum's bias (lower is better)
  for (const D2dMatch m : {D2dMatch::best, D2dMatch::soft}) {
    SCOPED_TRACE(to_string(m));
    s.d2d_match = m;
    EXPECT_LT(evaluate_d2d(map, scan, truth, s, false).cost,
              evaluate_d2d(map, scan, low, s, false).cost);
    // Registered from 0.15 m low, the cost settles on the road (along x the scene does not
    // constrain the pose).
    const RegistrationResult r =
        align_d2d(map, scan, lie::pose_from_xyzrpy(0, 0, -0.15, 0, 0, 0), s);
    EXPECT_LT(std::abs(r.T_target_source.translation().z()), 0.02)
        << r.T_target_source.translation().transpose();
  }
}

namespace {

// n points uniform in a flat box (half-width half_m, a fifth of it high), labelled by turns from
// `classes`.
PointCloud flat_labelled_scan(int n, float half_m, unsigned seed,
                              const std::vector<std::uint32_t>& classes) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-half_m, half_m);
  PointCloud scan;
  for (int i = 0; i < n; ++i) {
    scan.xyz.emplace_back(u(rng), u(rng), 0.2f * u(rng));
    scan.intensity.push_back(float(i % 5));
    scan.label.push_back(classes[i % classes.size()]);
  }
  return scan;
}

}  // namespace

// The pyramid's larger cells are those of the points at that size: the same cells, labels and
// (up to rounding) the same Gaussians, with one NDT of all points and with one per class.
TEST(Source, PyramidCellsAreTheSourceNdtsOfTheirSize) {
  const PointCloud scan = flat_labelled_scan(20000, 12.0f, 3, {40, 50, 50});  // road, building
  const double sizes[] = {2.0, 4.0};
  for (const bool by_class : {false, true}) {
    SCOPED_TRACE(by_class ? "one NDT per class" : "one NDT");
    SourceConfig cfg;
    cfg.cell_size_m = 1.0;
    cfg.split_by_class = by_class;
    const auto sets = prepare_d2d_source_pyramid(scan, cfg, {}, sizes);
    ASSERT_EQ(sets.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      SourceConfig at = cfg;
      at.cell_size_m = k == 0 ? 1.0 : sizes[k - 1];
      const std::vector<Gaussian> direct = prepare_d2d_source(scan, at, {});
      ASSERT_EQ(sets[k].size(), direct.size()) << at.cell_size_m << " m";
      ASSERT_GT(direct.size(), 20u);
      for (std::size_t i = 0; i < direct.size(); ++i) {
        EXPECT_EQ(sets[k][i].count, direct[i].count);
        EXPECT_EQ(sets[k][i].label, direct[i].label);
        EXPECT_LT((sets[k][i].mean - direct[i].mean).norm(), 1e-9);
        EXPECT_LT((sets[k][i].cov - direct[i].cov).norm(), 1e-9);
      }
    }
  }
}

// The source NDT of 100 000 points is built in parts (32 768 points each) and merged: its cells
// are those of one NDT of every point, in the same order, and the same for any thread count.
TEST(Source, PartsMergedAreTheNdtOfEveryPointForAnyThreadCount) {
  const PointCloud scan = flat_labelled_scan(100000, 15.0f, 4, {40, 50, 70, 70});  // + vegetation
  for (const bool by_class : {false, true}) {
    SCOPED_TRACE(by_class ? "one NDT per class" : "one NDT");
    SourceConfig cfg;
    cfg.cell_size_m = 1.0;
    cfg.split_by_class = by_class;
    const map::NdtMapConfig cells;
    const std::vector<Gaussian> one = prepare_d2d_source(scan, cfg, cells, 1);
    const std::vector<Gaussian> two = prepare_d2d_source(scan, cfg, cells, 2);
    // The NDTs of every point, built point by point (one per class, in class order).
    std::vector<Gaussian> direct;
    for (const std::uint32_t cls :
         by_class ? std::vector<std::uint32_t>{40, 50, 70} : std::vector<std::uint32_t>{0}) {
      map::NdtMapConfig c = cells;
      c.cell_size_m = cfg.cell_size_m;
      map::NdtMap m(c, scan.frame);
      for (std::size_t i = 0; i < scan.size(); ++i) {
        const bool in_range = scan.xyz[i].norm() >= cfg.min_range_m;
        if (in_range && (cls == 0 || scan.label[i] == cls))
          m.insert_point(scan.xyz[i].cast<double>(), scan.intensity[i]);
      }
      for (const Gaussian& g : make_source_gaussians(m)) direct.push_back(g);
    }
    ASSERT_EQ(one.size(), direct.size());
    ASSERT_EQ(two.size(), direct.size());
    ASSERT_GT(direct.size(), 1000u);
    for (std::size_t i = 0; i < direct.size(); ++i) {
      EXPECT_EQ(one[i].mean, two[i].mean);
      EXPECT_EQ(one[i].cov, two[i].cov);
      EXPECT_EQ(one[i].count, direct[i].count);
      EXPECT_LT((one[i].mean - direct[i].mean).norm(), 1e-9);
      EXPECT_LT((one[i].cov - direct[i].cov).norm(), 1e-9);
    }
  }
}

TEST(Registration, HardClassMatchIgnoresCellsOfOtherClasses) {
  // A wall (class 50) at x = 0 and a fence (class 51) at x = 0.6 m, both planes x = const.
  // The source holds only wall cells, starting 0.45 m off: nearer the fence than the wall.
  const auto plane_cell = [](double x, double y, double z, std::uint8_t cls) {
    Gaussian g;
    Eigen::Matrix3d C = Eigen::Vector3d(0.02, 0.08, 0.08).asDiagonal();
    EXPECT_TRUE(make_gaussian({x, y, z}, C, 0.001, 50, 0, g));
    g.label = map::pack_label_vector({cls, 0, 1.0f, 0.0f});
    return g;
  };
  std::vector<Gaussian> target, source;
  for (int y = -4; y <= 4; ++y) {
    for (int z = 0; z <= 3; ++z) {
      target.push_back(plane_cell(0.02, y + 0.5, z + 0.5, 50));
      target.push_back(plane_cell(0.6, y + 0.5, z + 0.5, 51));
      // Other geometry (ground at z = 0, class 40) constrains z; both see it.
      target.push_back(plane_cell(y + 0.5, z - 1.5, 0.0, 40));
      source.push_back(plane_cell(0.02, y + 0.5, z + 0.5, 50));
    }
  }
  for (auto& g : target) {
    if (map::unpack_label_vector(g.label).class_a == 40) {
      g.cov = Eigen::Vector3d(0.08, 0.08, 0.02).asDiagonal();
      g.icov = g.cov.inverse();
    }
  }
  const NdtTarget t(target, 1.0);
  Eigen::Isometry3d init = Eigen::Isometry3d::Identity();
  init.translation().x() = 0.45;
  RegistrationSettings s;
  s.max_step_m = 0.2;
  s.class_match = ClassMatch::hard;
  const RegistrationResult hard = align_d2d(t, source, init, s);
  EXPECT_NEAR(hard.T_target_source.translation().x(), 0.0, 0.02);
  s.class_match = ClassMatch::off;
  const RegistrationResult off = align_d2d(t, source, init, s);
  EXPECT_GT(off.T_target_source.translation().x(), 0.2);  // pulled away by the fence
}

namespace {

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T, std::mt19937& rng, double max_m,
                            double max_deg) {
  std::uniform_real_distribution<double> u(-1, 1), mag(0.3, 1.0);
  const Eigen::Vector3d dt = Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng)).normalized();
  const Eigen::Vector3d dr = Eigen::Vector3d(0.2 * u(rng), 0.2 * u(rng), u(rng)).normalized();
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();  // error in the source frame
  delta.linear() = lie::so3_exp(dr * lie::rad(max_deg) * mag(rng));
  delta.translation() = dt * max_m * mag(rng);
  return T * delta;
}

struct Errors {
  double t_m, r_deg;
};
Errors errors(const Eigen::Isometry3d& ref, const Eigen::Isometry3d& est) {
  const Eigen::Isometry3d E = ref.inverse() * est;
  return {E.translation().norm(), lie::deg(lie::rotation_angle(E.linear()))};
}

Eigen::Isometry3d read_matrix4(const std::filesystem::path& p) {
  std::ifstream in(p);
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) in >> M(i / 4, i % 4);
  return Eigen::Isometry3d(M);
}

/// The suburban scenario's static world, scanned by an HDL-64 from still poses (noise seed 1).
struct SuburbanWorld {
  sim::Scenario sc = sim::load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/suburban.yaml");
  sim::World world = sim::generate_static_world(sc, 0);
  sim::Raycaster rc{world};
  sim::LidarModel lidar = sim::LidarModel::hdl64();
  PointCloud scan(const Eigen::Isometry3d& T_world_lidar) const {
    std::mt19937_64 rng(1);
    return sim::simulate_sweep(
        rc, world, nullptr, nullptr, [&](double) { return T_world_lidar; }, 0.0, lidar,
        sim::Weather{}, rng);
  }
  /// The vehicle's pose on drive 1 at time t, s.
  Eigen::Isometry3d pose(double t) const {
    return sim::vehicle_pose(sc.route(), sc.drives[0].profile, t);
  }
};

}  // namespace

TEST(Registration, DeterministicAcrossThreadCounts) {
  const SuburbanWorld w;
  const Eigen::Isometry3d T_w_a = w.pose(3.0);
  const Eigen::Isometry3d T_w_b = w.pose(3.15);
  map::NdtMap m{map::NdtMapConfig{}};
  m.insert(w.scan(T_w_a), T_w_a);
  const NdtTarget target = make_target(m);
  const auto pts = prepare_p2d_source(w.scan(T_w_b), SourceConfig{});
  RegistrationSettings s1, s2;
  s2.num_threads = 2;
  Eigen::Isometry3d init = T_w_b;
  init.translation() += Eigen::Vector3d(0.4, -0.3, 0.0);
  const auto a = align_p2d(target, pts, init, s1), b = align_p2d(target, pts, init, s2);
  EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_TRUE(a.converged) << to_string(a.reason);
  // Known geometry: the true pose is recovered.
  const Errors e = errors(T_w_b, a.T_target_source);
  EXPECT_LT(e.t_m, 0.02);
  EXPECT_LT(e.r_deg, 0.1);
}

// D2D from starts 1-2 m along the simulated suburban road and 5 deg off, on a map of five scans
// of the static world: coarse 4 m source cells take every start into the basin of the 2 m fit.
TEST(Registration, CoarseToFineD2dFromStartsAlongTheRoad) {
  const SuburbanWorld w;
  map::NdtMap m{map::NdtMapConfig{}};
  for (const double t : {2.0, 2.5, 3.0, 3.5, 4.0}) m.insert(w.scan(w.pose(t)), w.pose(t));
  const NdtTarget target = make_target(m);
  const Eigen::Isometry3d T_gt = w.pose(3.15);
  const PointCloud source = w.scan(T_gt);
  SourceConfig sc2;
  sc2.cell_size_m = 2.0;
  const map::NdtMapConfig cells;
  RegistrationSettings s;
  s.num_threads = 2;
  int single_off = 0;
  for (const auto& [x, y, yaw] : {std::array{1.0, 0.5, 5.0}, std::array{2.0, 0.0, -5.0},
                                  std::array{-1.5, -0.5, 5.0}, std::array{1.5, 0.5, -5.0}}) {
    const Eigen::Isometry3d init = T_gt * lie::pose_from_xyzrpy(x, y, 0, 0, 0, lie::rad(yaw));
    const auto one = align_d2d(target, prepare_d2d_source(source, sc2, cells), init, s);
    const auto two = align_d2d_coarse_to_fine(target, source, sc2, cells, init, s, 4.0);
    single_off += errors(T_gt, one.T_target_source).t_m > 0.1;
    const Errors e = errors(T_gt, two.T_target_source);
    EXPECT_LT(e.t_m, 0.05) << x << " " << y << " " << yaw;
    EXPECT_LT(e.r_deg, 0.1) << x << " " << y << " " << yaw;
    EXPECT_GT(two.iterations, 0);
    // With no coarser cells it is exactly one align_d2d.
    const auto same = align_d2d_coarse_to_fine(target, source, sc2, cells, init, s, 2.0);
    EXPECT_EQ(same.T_target_source.matrix(), one.T_target_source.matrix());
    EXPECT_EQ(same.iterations, one.iterations);
    // It is the two stages written out, the coarse cells merged from the 2 m NDT (4 m) or
    // built from the points (3 m, not a whole multiple): the same poses up to rounding.
    for (const double coarse_m : {4.0, 3.0}) {
      SourceConfig scc = sc2;
      scc.cell_size_m = coarse_m;
      RegistrationSettings sum = s;
      sum.d2d_match = D2dMatch::sum;
      const auto a = align_d2d(target, prepare_d2d_source(source, scc, cells), init, sum);
      const auto b =
          align_d2d(target, prepare_d2d_source(source, sc2, cells), a.T_target_source, s);
      const auto both = align_d2d_coarse_to_fine(target, source, sc2, cells, init, s, coarse_m);
      const Errors d = errors(b.T_target_source, both.T_target_source);
      EXPECT_LT(d.t_m, 1e-6) << coarse_m;
      EXPECT_LT(d.r_deg, 1e-5) << coarse_m;
      EXPECT_EQ(both.iterations, a.iterations + b.iterations) << coarse_m;
    }
  }
  // Measured: 3 of the 4 starts end 0.1 m or more off with 2 m cells alone.
  EXPECT_GE(single_off, 1) << "no start needs the coarse stage any more: choose wider starts";
}

TEST(Registration, EmptyTargetReportsNoCorrespondences) {
  const NdtTarget empty({}, 1.0);
  const std::vector<Eigen::Vector3d> pts = {Eigen::Vector3d(1, 2, 3)};
  const auto r = align_p2d(empty, pts, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.reason, StopReason::no_correspondences);
  RegistrationSettings bad;
  bad.max_iterations = 0;
  EXPECT_THROW(align_p2d(empty, pts, Eigen::Isometry3d::Identity(), bad), ConfigError);
}

// Real outdoor pair (fast_gicp / ndt_omp data): reference tolerance 5 cm / 1 deg.
TEST(RegistrationRealData, ScanPairConvergesFromManyStarts) {
  NDTKIT_REQUIRE_DATA(dir, "scanpair_velodyne_pcd");
  const PointCloud tgt = io::read_pcd(dir / "251370668.pcd");
  const PointCloud src = io::read_pcd(dir / "251371071.pcd");
  const Eigen::Isometry3d T_ref = read_matrix4(dir / "relative.txt");
  const SourceConfig sc;
  const map::NdtMapConfig mc;
  const NdtTarget target = make_target(map::build_ndt_map(range_filtered(tgt, sc.min_range_m), mc));
  const auto pts = prepare_p2d_source(src, sc);
  const auto cells = prepare_d2d_source(src, sc, mc);
  std::mt19937 rng(2026);
  const RegistrationSettings s;
  for (int draw = 0; draw < 10; ++draw) {
    const Eigen::Isometry3d init = perturbed(T_ref, rng, 1.0, 10.0);
    const auto p2d = align_p2d(target, pts, init, s);
    const auto d2d = align_d2d(target, cells, init, s);  // 27 leaves by default
    const Errors ep = errors(T_ref, p2d.T_target_source), ed = errors(T_ref, d2d.T_target_source);
    EXPECT_LT(ep.t_m, 0.05) << "p2d draw " << draw;
    EXPECT_LT(ep.r_deg, 1.0) << "p2d draw " << draw;
    EXPECT_LT(ed.t_m, 0.05) << "d2d draw " << draw;
    EXPECT_LT(ed.r_deg, 1.0) << "d2d draw " << draw;
  }
}

// KITTI 00 scans k -> k+g with ground-truth poses. The ground truth does not fit these scans
// exactly (registrations find ~11.7 m of travel over 0-15 where it says 12.87 m; see
// kitti00_first16/SOURCE.txt), so P2D and D2D are checked against each other tightly (a
// lidar-consistent answer) and against the ground truth with a tolerance growing with the gap.
TEST(RegistrationRealData, KittiScanToScanAgainstGroundTruth) {
  NDTKIT_REQUIRE_DATA(dir, "kitti00_first16");
  const io::KittiSequence seq(dir);
  const SourceConfig sc;
  const map::NdtMapConfig mc;
  const RegistrationSettings s;
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();  // start error: 0.42 m, 3 deg
  delta.translation() = Eigen::Vector3d(0.3, -0.3, 0.05);
  delta.linear() = lie::so3_exp(Eigen::Vector3d(0, 0, lie::rad(3.0)));
  for (int k : {0, 10}) {
    const NdtTarget target =
        make_target(map::build_ndt_map(range_filtered(seq.scan(k), sc.min_range_m), mc));
    for (int g : {1, 3, 5}) {
      const PointCloud scan = seq.scan(k + g);
      const Eigen::Isometry3d T_gt = seq.T_lidar0_lidar(k).inverse() * seq.T_lidar0_lidar(k + g);
      const auto p = align_p2d(target, prepare_p2d_source(scan, sc), T_gt * delta, s);
      const auto d = align_d2d(target, prepare_d2d_source(scan, sc, mc), T_gt * delta, s);
      EXPECT_TRUE(p.converged) << k << "->" << k + g << " " << to_string(p.reason);
      EXPECT_TRUE(d.converged) << k << "->" << k + g << " " << to_string(d.reason);
      const Errors pd = errors(p.T_target_source, d.T_target_source);
      EXPECT_LT(pd.t_m, 0.03) << k << "->" << k + g;
      EXPECT_LT(pd.r_deg, 0.1) << k << "->" << k + g;
      const Errors gt = errors(T_gt, p.T_target_source);
      EXPECT_LT(gt.t_m, 0.05 + 0.2 * g) << k << "->" << k + g;
      EXPECT_LT(gt.r_deg, 0.15 + 0.2 * g) << k << "->" << k + g;
      // The documented bias: lidar finds less travel than the ground truth says.
      EXPECT_LT(p.T_target_source.translation().norm(), T_gt.translation().norm());
    }
  }
}

// Scan-to-map D2D on KITTI (odd scans on the even-scan map, as ndtkit_bench_localization does).
// Near the minimum the cost is piecewise smooth, and before the stop rule for sub-tolerance
// line-search steps the optimiser crawled there for up to 10 iterations. The rule must cut that
// without moving the answer: it is checked against a run with ten times tighter tolerances and a
// larger iteration budget.
TEST(RegistrationRealData, KittiScanToMapStopsAtTheToleranceScale) {
  NDTKIT_REQUIRE_DATA(dir, "kitti00_first16");
  const io::KittiSequence seq(dir);
  const SourceConfig sc;
  const map::NdtMapConfig mc;
  const NdtTarget target = make_target(
      map::build_ndt_map(seq, {0, 2, 4, 6, 8, 10, 12, 14}, mc, {.min_range_m = sc.min_range_m}, 2));
  SourceConfig sc2 = sc;
  sc2.cell_size_m = 2.0;
  RegistrationSettings s;
  s.num_threads = 2;
  RegistrationSettings tight = s;
  tight.translation_tolerance_m *= 0.1;
  tight.rotation_tolerance_rad *= 0.1;
  tight.max_iterations = 100;
  int evaluations = 0;
  for (const std::size_t f : {1u, 3u, 5u, 7u}) {
    const Eigen::Isometry3d gt = seq.T_lidar0_lidar(f);
    const Eigen::Isometry3d init =
        gt * lie::pose_from_xyzrpy(0.25, -0.15, 0.05, 0.0, 0.0, lie::rad(1.0));
    const auto cells = prepare_d2d_source(seq.scan(f), sc2, mc);
    const auto r = align_d2d(target, cells, init, s);
    const auto ref = align_d2d(target, cells, init, tight);
    EXPECT_TRUE(r.converged) << f << " " << to_string(r.reason);
    evaluations += r.evaluations;
    const Errors e = errors(ref.T_target_source, r.T_target_source);
    EXPECT_LT(e.t_m, 0.005) << f;
    EXPECT_LT(e.r_deg, 0.02) << f;
  }
  EXPECT_LE(evaluations, 70);  // 86 for these four scans before the rule, 56 with it
}
