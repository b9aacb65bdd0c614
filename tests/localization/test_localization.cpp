// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <array>
#include <random>
#include <set>
#include <tuple>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/localization/drive.hpp"
#include "ndtkit/localization/integrity.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/localization/setup.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/sim/drive.hpp"
#include "test_data.hpp"

using namespace ndtkit;

namespace {

sim::Scenario small_highway() {
  sim::Scenario sc = sim::load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/highway.yaml");
  sc.lidar = sim::LidarModel::hdl64();
  for (auto& d : sc.drives) d.duration_s = 1.5;
  return sc;
}

/// The scenario config/scenarios/NAME.yaml with drive 1 lasting map_s and drive 2 pos_s, s.
sim::Scenario shortened(const std::string& name, double map_s, double pos_s) {
  sim::Scenario sc = sim::load_scenario(NDTKIT_SOURCE_DIR "/config/scenarios/" + name + ".yaml");
  sc.drives[0].duration_s = map_s;
  sc.drives[1].duration_s = pos_s;
  return sc;
}

std::filesystem::path written_drive(const sim::Scenario& sc, std::size_t drive,
                                    const std::filesystem::path& dir) {
  sim::write_drive(sc, drive, dir, 2);
  return dir;
}

/// The scenario's drive 1 ("feb") and drive 2 ("jun") written to a temporary folder, and the
/// 1 m NDT target built from every scan of drive 1 with its true poses.
struct TwoDrives {
  TwoDrives(const sim::Scenario& sc, const std::string& name)
      : dir(name),
        feb(written_drive(sc, 0, dir / "feb")),
        jun(written_drive(sc, 1, dir / "jun")),
        target(registration::make_target(
            map::build_ndt_map(feb, io::parse_frame_range("0:", feb.size()), map::NdtMapConfig{},
                               {.min_range_m = 0.5}, 2, &report))) {}

  ndtkit::test::TempDir dir;
  io::KittiSequence feb, jun;
  map::BuildReport report;  // of the map build; declared before `target`, which fills it
  registration::NdtTarget target;
};

/// The first scan of `seq` at least `m` metres from scan `from` (the last scan if none is).
std::size_t scan_ahead(const io::KittiSequence& seq, std::size_t from, double m) {
  std::size_t k = from;
  const Eigen::Vector3d p = seq.T_lidar0_lidar(from).translation();
  while (k + 1 < seq.size() && (seq.T_lidar0_lidar(k).translation() - p).norm() < m) ++k;
  return k;
}

/// Starts `loc` at scan 0 of `seq` with its true first motion and tracks scans 0 and 1.
void track_first_two(localization::Localizer& loc, const io::KittiSequence& seq) {
  const Eigen::Isometry3d T0 = seq.T_lidar0_lidar(0);
  loc.reset(T0, seq.stamp(0), T0.inverse() * seq.T_lidar0_lidar(1), 0.1);
  for (std::size_t k = 0; k < 2; ++k) ASSERT_TRUE(loc.step(seq.scan(k), seq.stamp(k)).ok) << k;
}

}  // namespace

// Each reason the localizer rejects a fit for, one at a time, from a fit that passes.
TEST(Judge, AcceptsAGoodFitAndNamesEachReason) {
  const Eigen::Isometry3d from = lie::pose_from_xyzrpy(5.0, 2.0, 0.0, 0.0, 0.0, 0.3);
  registration::RegistrationResult good;
  good.reason = registration::StopReason::converged;
  good.T_target_source = from * lie::pose_from_xyzrpy(0.1, -0.05, 0.0, 0.0, 0.0, lie::rad(0.5));
  good.num_source = 100;
  good.num_correspondences = 400;
  good.score = 90.0;
  good.H = registration::Matrix6d::Identity() * 10.0;
  localization::JudgeBounds b;
  b.max_correction_m = 2.0;
  b.max_rotation_correction_deg = 6.0;
  b.score_reference = 120.0;
  EXPECT_TRUE(localization::judge_fit(good, from, b).accepted());
  EXPECT_EQ(localization::judge_fit(good, from, b).detail, "");
  const auto why = [&](const registration::RegistrationResult& r) {
    return localization::judge_fit(r, from, b).detail;
  };
  const auto reason = [&](const registration::RegistrationResult& r) {
    return localization::judge_fit(r, from, b).reason;
  };
  auto r = good;
  r.reason = registration::StopReason::no_correspondences;
  EXPECT_EQ(why(r), "no correspondences");
  EXPECT_EQ(reason(r), localization::Rejection::no_correspondences);
  r = good;
  r.num_correspondences = 20;
  EXPECT_NE(why(r).find("correspondence ratio 0.20"), std::string::npos) << why(r);
  EXPECT_EQ(reason(r), localization::Rejection::correspondence_ratio);
  r = good;
  r.H(4, 4) = -1.0;  // a saddle: not a minimum
  EXPECT_EQ(why(r), "Hessian not positive definite");
  EXPECT_EQ(reason(r), localization::Rejection::not_a_minimum);
  r.H(4, 4) = 0.0;  // flat along one direction
  EXPECT_EQ(why(r), "Hessian not positive definite");
  r = good;
  r.score = 50.0;  // 0.42 of the recent median
  EXPECT_NE(why(r).find("score 50, 0.42"), std::string::npos) << why(r);
  EXPECT_EQ(reason(r), localization::Rejection::score);
  b.score_reference = 0.0;  // no recent scores: not compared
  EXPECT_EQ(why(r), "");
  r = good;
  r.T_target_source = from * lie::pose_from_xyzrpy(2.5, 0.0, 0.0, 0.0, 0.0, 0.0);
  EXPECT_NE(why(r).find("correction 2.50 m"), std::string::npos) << why(r);
  EXPECT_EQ(reason(r), localization::Rejection::correction);
  b.max_correction_m = 0.0;  // unbounded (the first scan's start is not a prediction)
  EXPECT_EQ(why(r), "");
  r = good;
  r.T_target_source = from * lie::pose_from_xyzrpy(0.0, 0.0, 0.0, 0.0, 0.0, lie::rad(8.0));
  EXPECT_NE(why(r).find("rotation correction 8.00 deg"), std::string::npos) << why(r);
  EXPECT_EQ(reason(r), localization::Rejection::rotation_correction);
  EXPECT_STREQ(localization::to_string(reason(r)), "rotation_correction");
  // The scan's points off the map at the result: failed, however good the fit's own figures.
  localization::MapAgreement off;
  off.points = 100;
  off.inlier_share = 0.2;
  b.min_inlier_share = 0.5;
  EXPECT_TRUE(localization::judge_fit(good, from, b).accepted());  // no agreement given
  const localization::Judgement j = localization::judge_fit(good, from, b, &off);
  EXPECT_EQ(j.reason, localization::Rejection::map_agreement);
  EXPECT_EQ(j.detail, "0.20 of the points on the map");
  off.inlier_share = 0.9;
  EXPECT_TRUE(localization::judge_fit(good, from, b, &off).accepted());
}

// A scan agrees with the map at its true pose, not metres off or as random points; a scan of
// random points is not reported usable, and a start turned by 90 degrees is corrected on the
// first scan.
TEST(Localizer, FlagsJunkAndCorrectsATurnedStart) {
  const TwoDrives d(small_highway(), "integrity");
  const io::KittiSequence& jun = d.jun;
  const PointCloud scan = jun.scan(3);
  const Eigen::Isometry3d T = jun.T_lidar0_lidar(3);
  const localization::MapAgreement at_truth = localization::map_agreement(d.target, scan, T);
  EXPECT_GT(at_truth.inlier_share, 0.75);
  EXPECT_GT(at_truth.nvtl, 0.2);
  EXPECT_LE(at_truth.points, localization::AgreementConfig{}.max_points);
  EXPECT_GT(at_truth.points, localization::AgreementConfig{}.max_points / 2);
  const localization::MapAgreement off =
      localization::map_agreement(d.target, scan, T * lie::pose_from_xyzrpy(0, 3.0, 0, 0, 0, 0));
  EXPECT_LT(off.inlier_share, 0.5 * at_truth.inlier_share);

  localization::Localizer loc(d.target, {}, {}, {}, {});
  track_first_two(loc, jun);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-50.0f, 50.0f);
  PointCloud junk;
  for (int i = 0; i < 20000; ++i) {
    junk.xyz.emplace_back(u(rng), u(rng), 0.1f * u(rng));
    junk.intensity.push_back(0.0f);
  }
  const localization::ScanEstimate e = loc.step(junk, jun.stamp(2));
  EXPECT_FALSE(e.ok) << e.status;
  EXPECT_LT(e.agreement.inlier_share, 0.1);

  localization::Localizer turned(d.target, {}, {}, {}, {});
  const Eigen::Isometry3d T0 = jun.T_lidar0_lidar(0);
  turned.reset(T0 * lie::pose_from_xyzrpy(0, 0, 0, 0, 0, lie::rad(90.0)), jun.stamp(0),
               T0.inverse() * jun.T_lidar0_lidar(1), 0.1);
  const localization::ScanEstimate first = turned.step(jun.scan(0), jun.stamp(0));
  ASSERT_TRUE(first.ok) << first.status;
  EXPECT_TRUE(first.recovered);
  const Eigen::Isometry3d E = T0.inverse() * first.T_map_lidar;
  EXPECT_LT(E.translation().norm(), 0.1);
  EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 0.5);
}

// Side streams that cannot poison a drive: a GNSS fix 60 m off and a gyro turning 30 deg in a
// scan are set aside while tracking (the scan is positioned as if they were absent); fixes that
// go on disagreeing are believed from the gnss_outlier_fixes-th on. A scan stamped before the last
// and a sweep delivered twice are not registered and leave the state as it was.
TEST(Localizer, GatesOutlyingSamplesAndRefusesStaleScans) {
  const TwoDrives d(small_highway(), "gating");
  const io::KittiSequence& jun = d.jun;
  localization::Localizer loc(d.target, {}, {}, {}, {});
  track_first_two(loc, jun);
  const auto error_m = [&](const localization::ScanEstimate& e, std::size_t k) {
    return (jun.T_lidar0_lidar(k).inverse() * e.T_map_lidar).translation().norm();
  };
  localization::GnssObservation far;
  far.position = jun.T_lidar0_lidar(2).translation() + Eigen::Vector3d(60.0, 0.0, 0.0);
  localization::GyroMotion spin;
  spin.R_prev_curr = Eigen::AngleAxisd(lie::rad(30.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  spin.R_sweep = spin.R_prev_curr;
  const localization::ScanEstimate e2 = loc.step(jun.scan(2), jun.stamp(2), far, spin);
  EXPECT_TRUE(e2.ok) << e2.status;
  EXPECT_TRUE(e2.gnss_gated);
  EXPECT_TRUE(e2.gyro_gated);
  EXPECT_LT(error_m(e2, 2), 0.05);
  // The reported position sigma: the inverse Hessian with the floor added in quadrature.
  const double floor_m = localization::LocalizerConfig{}.position_sigma_floor_m;
  for (int i = 0; i < 3; ++i) EXPECT_GE(e2.covariance(i, i), floor_m * floor_m) << i;
  // A clean gyro (the motion model's own rotation) passes the gate.
  localization::GyroMotion still;
  const localization::ScanEstimate e3 = loc.step(jun.scan(3), jun.stamp(3), std::nullopt, still);
  EXPECT_FALSE(e3.gyro_gated);
  // Stale and reordered scans.
  const localization::ScanEstimate again = loc.step(jun.scan(3), jun.stamp(4));
  EXPECT_FALSE(again.ok);
  EXPECT_EQ(again.rejection, localization::Rejection::stale) << again.status;
  const localization::ScanEstimate back = loc.step(jun.scan(2), jun.stamp(2));
  EXPECT_EQ(back.rejection, localization::Rejection::stamp) << back.status;
  localization::GnssObservation right;  // an agreeing fix: the count of disagreeing ones restarts
  right.position = jun.T_lidar0_lidar(4).translation();
  const localization::ScanEstimate e4 = loc.step(jun.scan(4), jun.stamp(4), right);
  EXPECT_FALSE(e4.gnss_gated);
  ASSERT_TRUE(e4.ok) << e4.status;
  EXPECT_LT(error_m(e4, 4), 0.05);
  // Fixes that keep disagreeing by 8 m: the third is believed, and the scan is registered from it.
  const int n = localization::LocalizerConfig{}.gnss_outlier_fixes;
  for (int i = 0; i < n; ++i) {
    const std::size_t k = 5 + static_cast<std::size_t>(i);
    localization::GnssObservation off;
    off.position = jun.T_lidar0_lidar(k).translation() + Eigen::Vector3d(0.0, 8.0, 0.0);
    const localization::ScanEstimate e = loc.step(jun.scan(k), jun.stamp(k), off);
    EXPECT_EQ(e.gnss_gated, i + 1 < n) << k;
  }
}

// Drive 1 (snow) builds the map with its true poses; drive 2 (rain, wet road, other lane, scene
// changed) is positioned scan after scan from a perturbed start.
TEST(Localizer, PositionsTheSecondDriveOnTheFirstDrivesMap) {
  const TwoDrives d(small_highway(), "localize");
  const io::KittiSequence& jun = d.jun;
  ASSERT_TRUE(jun.has_point_times());
  EXPECT_LT(d.report.points_used, d.report.points_in);  // snow returns were dropped from the map
  localization::LocalizerConfig lc;
  lc.method = registration::Method::p2d;
  localization::Localizer loc(d.target, lc, {}, {}, {});
  const Eigen::Isometry3d start =
      jun.T_lidar0_lidar(0) * lie::pose_from_xyzrpy(0.3, 0.2, 0, 0, 0, lie::rad(1.0));
  loc.reset(start, 0.0, jun.T_lidar0_lidar(0).inverse() * jun.T_lidar0_lidar(1), 0.1);
  double sse = 0.0;
  for (std::size_t k = 0; k < jun.size(); ++k) {
    const auto est = loc.step(jun.scan(k), jun.stamp(k));
    EXPECT_TRUE(est.ok) << k << " " << est.status;
    const Eigen::Isometry3d E = jun.T_lidar0_lidar(k).inverse() * est.T_map_lidar;
    sse += E.translation().squaredNorm();
    EXPECT_LT(E.translation().norm(), 0.05) << k;
    EXPECT_LT(lie::deg(lie::rotation_angle(E.linear())), 0.2) << k;
  }
  EXPECT_LT(std::sqrt(sse / jun.size()), 0.03);
}

// D2D with 4 m source cells on the 1 m map from a start 0.58 m and 2 deg off: large source cells
// alone settled 0.6 m below the road on the full highway drive. The first scan's finest fit (map-
// sized source cells) runs from the start as one of Localizer::align_first's two starts.
TEST(Localizer, LargeSourceCellsFromAPerturbedStartFindTheRoad) {
  // The scenario's VLS-128; the wrong minimum needs the map of the road ahead (5 s of drive 1).
  const TwoDrives d(shortened("highway", 5.0, 0.3), "localize_d2d4");
  const io::KittiSequence& jun = d.jun;
  registration::SourceConfig source;
  source.cell_size_m = 4.0;
  localization::Localizer loc(d.target, {}, {}, source, {});
  const Eigen::Isometry3d start =
      jun.T_lidar0_lidar(0) * lie::pose_from_xyzrpy(0.5, 0.3, 0, 0, 0, lie::rad(2.0));
  loc.reset(start, 0.0, jun.T_lidar0_lidar(0).inverse() * jun.T_lidar0_lidar(1), 0.1);
  for (std::size_t k = 0; k < jun.size(); ++k) {
    const auto est = loc.step(jun.scan(k), jun.stamp(k));
    EXPECT_TRUE(est.ok) << k << " " << est.status;
    const Eigen::Isometry3d E = jun.T_lidar0_lidar(k).inverse() * est.T_map_lidar;
    EXPECT_LT(E.translation().norm(), 0.1) << k << ": " << E.translation().transpose();
  }
}

// The first scan from starts 1-2 m along the road and 5 deg off, on 4 s of the suburban drive.
// A single D2D run from such a start stopped 0.7-2.2 m off in 20 of 36 starts with 1 m source
// cells, 11 with 2 m and 3 with 4 m (measured; 6 / 4 / 2 with align_first). Below: the starts
// where 1 m and 2 m cells alone both ended off, and 4 m cells in one of them.
TEST(Localizer, FirstScanFromAStartAlongTheRoadFindsTheRoad) {
  const TwoDrives d(shortened("suburban", 4.0, 0.2), "localize_first");
  const io::KittiSequence& jun = d.jun;
  const Eigen::Isometry3d T0 = jun.T_lidar0_lidar(0);
  const Eigen::Isometry3d motion = T0.inverse() * jun.T_lidar0_lidar(1);
  for (const double cell : {1.0, 2.0, 4.0}) {
    registration::SourceConfig source;
    source.cell_size_m = cell;
    for (const auto& [x, y, yaw] : {std::array{1.0, 0.5, 5.0}, std::array{2.0, 0.0, -5.0},
                                    std::array{1.0, -0.5, -5.0}, std::array{2.0, 0.5, -5.0}}) {
      localization::Localizer loc(d.target, {}, {}, source, {});
      loc.reset(T0 * lie::pose_from_xyzrpy(x, y, 0, 0, 0, lie::rad(yaw)), 0.0, motion, 0.1);
      const auto est = loc.step(jun.scan(0), jun.stamp(0));
      EXPECT_TRUE(est.ok) << est.status;
      const Eigen::Vector3d e = (T0.inverse() * est.T_map_lidar).translation();
      EXPECT_LT(e.norm(), 0.05) << cell << " m cells from " << x << " " << y << " " << yaw << ": "
                                << e.transpose();
    }
  }
}

// A scan taken 3 m further along the road than the prediction says (a skipped stretch of drive),
// with a GNSS fix 0.75 m off the truth: the fit from the prediction either moves it by more than
// max_correction_m (rejected) or is re-seeded, and the recovery from the fix with the widest
// search positions it. (Without the fix the widest search from the prediction stopped 2.6 m
// along the road and was accepted there: docs/registration.md, "Known limits".)
TEST(Localizer, RecoversFromAGnssFixAfterABadPrediction) {
  const TwoDrives d(shortened("suburban", 6.0, 1.0), "localize_recover");
  const io::KittiSequence& jun = d.jun;
  const auto at = [&](std::size_t k) { return jun.T_lidar0_lidar(k); };
  const std::size_t far = scan_ahead(jun, 2, 3.0);  // the first scan 3 m or more ahead of scan 2
  ASSERT_GE((at(far).translation() - at(2).translation()).norm(), 3.0) << "drive 2 too short";
  localization::Localizer loc(d.target, {}, {}, {}, {});
  ASSERT_NO_FATAL_FAILURE(track_first_two(loc, jun));
  // Scan `far` arrives where scan 2 was due.
  const localization::GnssObservation fix{at(far).translation() + Eigen::Vector3d(0.6, -0.4, 0.2),
                                          1.0};
  const auto est = loc.step(jun.scan(far), jun.stamp(2), fix);
  EXPECT_TRUE(est.ok) << est.status;
  EXPECT_TRUE(est.recovered) << est.status;
  EXPECT_FALSE(est.rejected.empty());  // the first fit's judgement, kept for the report
  const Eigen::Vector3d e = (at(far).inverse() * est.T_map_lidar).translation();
  EXPECT_LT(e.norm(), 0.1) << e.transpose();
}

// A scan fed 3 m ahead of its prediction without a GNSS fix can be accepted metres off along the
// road (docs/registration.md, "Known limits"). Tracking must come back with the scans after it,
// which have fixes: on the suburban street the fits find the road again by themselves (within
// 0.1 m from the fifth scan on); on the highway the next fit is rejected and
// recovers from the fix (from the second scan on). A recovered pose does not update the velocity:
// when it did, the recovery's 3 m jump entered the prediction and the highway took 9 scans, up to
// 1.5 m off, to settle.
TEST(Localizer, ComesBackAfterAFitAcceptedOffAlongTheRoad) {
  for (const auto& [name, map_s, back] :
       {std::tuple<const char*, double, std::size_t>{"suburban", 4.0, 4}, {"highway", 6.0, 1}}) {
    SCOPED_TRACE(name);
    const TwoDrives d(shortened(name, map_s, 2.5), std::string("localize_back_") + name);
    const io::KittiSequence& jun = d.jun;
    const auto at = [&](std::size_t k) { return jun.T_lidar0_lidar(k); };
    const std::size_t far = scan_ahead(jun, 2, 3.0);
    ASSERT_GE(jun.size(), far + 12) << "drive 2 too short";
    localization::Localizer loc(d.target, {}, {}, {}, {});
    ASSERT_NO_FATAL_FAILURE(track_first_two(loc, jun));
    const auto error = [&](const localization::ScanEstimate& e, std::size_t k) {
      return (at(k).inverse() * e.T_map_lidar).translation().norm();
    };
    // Scan `far` arrives where scan 2 was due, without a fix; the scans after it follow on.
    const auto bad = loc.step(jun.scan(far), jun.stamp(2));
    ASSERT_GT(error(bad, far), 1.0) << "premise: the fit was not accepted off the road";
    std::vector<double> errors;
    for (std::size_t k = far + 1; k < far + 12; ++k) {
      const localization::GnssObservation fix{at(k).translation() + Eigen::Vector3d(0.3, -0.2, 0.1),
                                              0.3};
      const auto est = loc.step(jun.scan(k), jun.stamp(2) + 0.1 * double(k - far), fix);
      EXPECT_TRUE(est.ok) << k << ": " << est.status;
      errors.push_back(error(est, k));
    }
    for (std::size_t i = back; i < errors.size(); ++i)
      EXPECT_LT(errors[i], 0.1) << "scan " << i + 1 << " after";
  }
}

namespace {

/// A drive of three scans 0.1 s apart, moving 1 m along x per scan, turned by 10 deg.
class ThreeScans final : public io::ScanSource {
 public:
  explicit ThreeScans(bool poses) {
    for (int k = 0; k < 3 && poses; ++k) {
      poses_.push_back(lie::pose_from_xyzrpy(k, 0.5, 0, 0, 0, lie::rad(10.0)));
    }
  }
  std::size_t size() const override { return 3; }
  PointCloud scan(std::size_t, io::ReadReport*) const override { return {}; }
  std::optional<double> recorded_stamp(std::size_t i) const override { return 5.0 + 0.1 * i; }
  bool has_labels() const override { return false; }
  bool has_point_times() const override { return false; }
  bool has_poses() const override { return !poses_.empty(); }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override { return poses_.at(i); }
  std::vector<io::GnssFix> gnss(io::GnssKind, io::Need) const override { return {}; }
  std::vector<io::ImuSample> imu(io::Need) const override { return {}; }
  std::string name() const override { return "three scans"; }

 private:
  std::vector<Eigen::Isometry3d> poses_;
};

registration::NdtTarget labelled_target(std::uint16_t cls) {
  std::vector<registration::Gaussian> cells(1);
  map::LabelVector lv;
  lv.class_a = static_cast<std::uint8_t>(cls);
  lv.share_a = 1.0f;
  registration::make_gaussian(Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Matrix3d::Identity() * 0.01,
                              0.01, 10, map::pack_label_vector(lv), cells[0]);
  return registration::NdtTarget(std::move(cells), 1.0);
}

}  // namespace

// Each start mode: the pose, the stamp, the first motion and the period as the localizer needs
// them; the perturbation is applied in the lidar frame; missing inputs are errors.
TEST(Start, FromTheReferenceAGnssFixOrAPose) {
  using localization::StartFrom;
  const ThreeScans drive(true), no_poses(false);
  const std::vector<std::size_t> frames{0, 2};
  localization::StartConfig sc;
  sc.perturb = lie::pose_from_xyzrpy(0.3, 0, 0, 0, 0, 0);
  const localization::Start ref = localization::start_of(drive, frames, {}, sc);
  EXPECT_TRUE(ref.T_map_lidar.isApprox(drive.T_lidar0_lidar(0) * sc.perturb));
  EXPECT_DOUBLE_EQ(ref.stamp, 5.0);
  EXPECT_NEAR(ref.scan_period_s, 0.2, 1e-12);
  ASSERT_TRUE(ref.motion_per_scan);
  EXPECT_NEAR(ref.motion_per_scan->translation().norm(), 2.0, 1e-12);
  EXPECT_THROW(localization::start_of(no_poses, frames, {}, sc), InvalidArgument);

  sc.from = StartFrom::gnss;
  std::vector<io::GnssFix> fixes{{5.0, Eigen::Vector3d(10, 20, 1), 0.02},
                                 {5.2, Eigen::Vector3d(12, 20, 1), 0.02}};
  const localization::Start g = localization::start_of(drive, frames, fixes, sc);
  EXPECT_TRUE(g.T_map_lidar.linear().isApprox(drive.T_lidar0_lidar(0).linear()));  // heading
  EXPECT_TRUE(g.T_map_lidar.translation().isApprox(
      Eigen::Vector3d(10, 20, 1) + drive.T_lidar0_lidar(0).linear() * Eigen::Vector3d(0.3, 0, 0)));
  ASSERT_TRUE(g.motion_per_scan);  // 2 m between the fixes, in the lidar frame
  EXPECT_TRUE((g.T_map_lidar.linear() * g.motion_per_scan->translation())
                  .isApprox(Eigen::Vector3d(2, 0, 0)));
  EXPECT_THROW(localization::start_of(drive, frames, {{9.0, Eigen::Vector3d::Zero(), 0.1}}, sc),
               InvalidArgument);

  sc.from = StartFrom::pose;
  sc.pose = lie::pose_from_xyzrpy(1, 2, 3, 0, 0, 0);
  const localization::Start p = localization::start_of(no_poses, {1}, {}, sc);
  EXPECT_TRUE(p.T_map_lidar.isApprox(sc.pose * sc.perturb));
  EXPECT_FALSE(p.motion_per_scan);
  EXPECT_DOUBLE_EQ(p.scan_period_s, no_poses.sweep_period_s());  // one scan: the sweep period
  EXPECT_THROW(localization::start_of(drive, {}, {}, sc), InvalidArgument);
}

// D2D on an EA-NDT map is class-matched unless the map is the geometric labeller's and the scans
// carry semantic labels; an NDT map or P2D never is; a version-1 map is judged by its classes.
TEST(Start, ClassMatchingFollowsTheMapsLabelSpace) {
  using map::LabelSpace;
  using map::MapType;
  using registration::ClassMatch;
  using registration::Method;
  const registration::NdtTarget road = labelled_target(semantic_kitti::road);
  const registration::NdtTarget fence = labelled_target(semantic_kitti::fence);
  auto c = localization::class_matching(MapType::ndt, LabelSpace::unstated, road, true, Method::d2d,
                                        ClassMatch::hard);
  EXPECT_FALSE(c.split_source_by_class);
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::semantic, road, true, Method::p2d,
                                   ClassMatch::hard);
  EXPECT_FALSE(c.split_source_by_class);
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::semantic, road, true, Method::d2d,
                                   ClassMatch::soft);
  EXPECT_TRUE(c.split_source_by_class);
  EXPECT_EQ(c.match, ClassMatch::soft);
  EXPECT_FALSE(c.labelled_scans_on_geometric_map);
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::geometric, fence, true, Method::d2d,
                                   ClassMatch::hard);
  EXPECT_EQ(c.match, ClassMatch::off);
  EXPECT_TRUE(c.labelled_scans_on_geometric_map);
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::unstated, road, true, Method::d2d,
                                   ClassMatch::hard);
  EXPECT_EQ(c.match, ClassMatch::off);  // every cell a geometric class: a geometric map
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::unstated, fence, true, Method::d2d,
                                   ClassMatch::hard);
  EXPECT_EQ(c.match, ClassMatch::hard);
  c = localization::class_matching(MapType::ea_ndt, LabelSpace::geometric, road, false, Method::d2d,
                                   ClassMatch::hard);
  EXPECT_TRUE(c.unlabelled_scans);
  EXPECT_FALSE(c.labelled_scans_on_geometric_map);
  EXPECT_TRUE(localization::only_geometric_classes(road));
  EXPECT_FALSE(localization::only_geometric_classes(fence));
}

namespace {

/// `base` with the scans `bad` unreadable, as truncated files would be.
class Unreadable final : public io::ScanSource {
 public:
  Unreadable(const io::ScanSource& base, std::set<std::size_t> bad)
      : base_(base), bad_(std::move(bad)) {}
  std::size_t size() const override { return base_.size(); }
  PointCloud scan(std::size_t i, io::ReadReport* report) const override {
    if (bad_.count(i) > 0) throw IoError("scan " + std::to_string(i) + ": truncated");
    return base_.scan(i, report);
  }
  std::optional<double> recorded_stamp(std::size_t i) const override {
    return base_.recorded_stamp(i);
  }
  double sweep_period_s() const override { return base_.sweep_period_s(); }
  bool has_labels() const override { return base_.has_labels(); }
  bool has_point_times() const override { return base_.has_point_times(); }
  bool has_poses() const override { return base_.has_poses(); }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override {
    return base_.T_lidar0_lidar(i);
  }
  std::vector<io::GnssFix> gnss(io::GnssKind kind, io::Need need) const override {
    return base_.gnss(kind, need);
  }
  std::vector<io::ImuSample> imu(io::Need need) const override { return base_.imu(need); }
  std::string name() const override { return base_.name(); }

 private:
  const io::ScanSource& base_;
  std::set<std::size_t> bad_;
};

}  // namespace

// A whole drive on a map file, generated on demand: every readable scan positioned within 5 cm
// of the truth from a perturbed start, the unreadable one skipped (the run goes on), the figures
// and callbacks consistent with the scans; a drive with no readable scan is an error.
TEST(DriveLocalizer, PositionsADriveAndGoesOnPastAnUnreadableScan) {
  const sim::Scenario sc = small_highway();
  const ndtkit::test::TempDir dir("drive_localizer");
  const sim::SimulatedDrive feb(sc, 0), jun(sc, 1);
  map::save_ndt_map(dir.path() / "map.ndtmap",
                    map::build_ndt_map(feb, io::parse_frame_range("0:", feb.size()), {},
                                       {.min_range_m = 0.5}, 2));
  const Unreadable drive(jun, {5});
  const std::vector<std::size_t> frames = io::parse_frame_range("0:", drive.size());
  localization::DriveConfig dc;
  dc.start.perturb = lie::pose_from_xyzrpy(0.3, 0.2, 0, 0, 0, lie::rad(1.0));
  tracking::MapWindow window(dir.path() / "map.ndtmap", {});
  localization::DriveLocalizer loc(drive, frames, jun.gnss(io::GnssKind::online), window, dc);
  EXPECT_GT(loc.initial_cells(), 1000u);
  EXPECT_EQ(loc.gyro_samples(), jun.imu().size());
  std::vector<std::size_t> seen, skipped;
  const localization::DriveResult r =
      loc.run([&](std::size_t k, const localization::ScanEstimate&) { seen.push_back(k); },
              [&](const localization::SkippedScan& s) { skipped.push_back(s.frame); });
  ASSERT_EQ(r.skipped.size(), 1u);
  EXPECT_EQ(r.skipped[0].frame, 5u);
  EXPECT_NE(r.skipped[0].error.find("truncated"), std::string::npos);
  EXPECT_EQ(skipped, std::vector<std::size_t>{5});
  ASSERT_EQ(r.scans.size(), frames.size() - 1);
  ASSERT_EQ(seen.size(), r.scans.size());
  EXPECT_EQ(r.ok, r.scans.size());
  EXPECT_EQ(r.trajectory.frame, window.frame());
  for (std::size_t i = 0; i < r.scans.size(); ++i) {
    EXPECT_EQ(frames[seen[i]], r.frames[i]);
    EXPECT_NE(r.frames[i], 5u);
    EXPECT_DOUBLE_EQ(r.trajectory.stamps[i], drive.stamp(r.frames[i]));
    const Eigen::Isometry3d E = drive.T_lidar0_lidar(r.frames[i]).inverse() * r.trajectory.poses[i];
    EXPECT_LT(E.translation().norm(), 0.05) << r.frames[i];
  }
  EXPECT_GT(r.median_ms, 0.0);
  EXPECT_GE(r.p95_ms, r.median_ms);
  EXPECT_DOUBLE_EQ(r.first_ms, r.scans.front().time_ms);

  std::set<std::size_t> all(frames.begin(), frames.end());
  const Unreadable none(jun, all);
  tracking::MapWindow window2(dir.path() / "map.ndtmap", {});
  localization::DriveLocalizer nothing(none, frames, {}, window2, dc);
  EXPECT_THROW(nothing.run(), FormatError);
}
