// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <thread>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/map/tiles.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/tracking/local_map_tracker.hpp"
#include "ndtkit/tracking/map_window.hpp"
#include "ndtkit/tracking/motion_model.hpp"
#include "ndtkit/tracking/preprocess.hpp"
#include "test_data.hpp"

using namespace ndtkit;
using namespace ndtkit::tracking;

namespace {

/// Points on a street: the ground, two facades 8 m either side with window recesses, and
/// posts every 6 m, sampled every 0.25 m over x in [-40, 80] m.
std::vector<Eigen::Vector3d> street() {
  std::vector<Eigen::Vector3d> w;
  for (double x = -40; x <= 80; x += 0.25) {
    for (double y = -8; y <= 8; y += 0.25) w.emplace_back(x, y, 0.0);
    for (double z = 0; z <= 6; z += 0.25) {
      const double recess = std::fmod(std::abs(x), 5.0) < 1.5 && z > 2 ? 0.4 : 0.0;
      w.emplace_back(x, 8.0 + recess, z);
      w.emplace_back(x, -8.0 - recess, z);
    }
  }
  for (double x = -36; x <= 80; x += 6)
    for (double z = 0; z <= 3; z += 0.1)
      for (int a = 0; a < 8; ++a) {
        w.emplace_back(x + 0.1 * std::cos(a * 0.785), 5 + 0.1 * std::sin(a * 0.785), z);
      }
  return w;
}

/// The street seen from T_world_lidar within 30 m, in the lidar frame, with labels: cars (10)
/// on every 97th point.
PointCloud scan_at(const std::vector<Eigen::Vector3d>& world, const Eigen::Isometry3d& T) {
  PointCloud c;
  const Eigen::Isometry3d inv = T.inverse();
  std::size_t i = 0;
  for (const auto& p : world) {
    const Eigen::Vector3d q = inv * p;
    if (q.norm() > 30.0) continue;
    c.xyz.push_back(q.cast<float>());
    c.intensity.push_back(0.5f);
    c.label.push_back(i++ % 97 == 0 ? semantic_kitti::car : semantic_kitti::road);
  }
  return c;
}

/// The street as a map, targets of it whole (or moved by `offset`, a map that disagrees).
class StreetMap final : public LocalMap {
 public:
  explicit StreetMap(const std::vector<Eigen::Vector3d>& world) {
    for (const auto& p : world) map_.insert_point(p, 0.5);
  }
  registration::NdtTarget target(const Eigen::Isometry3d&) override {
    map::NdtMap m = map_;
    if (offset.norm() > 0) {
      m = map::NdtMap(map::NdtMapConfig{}, "map");
      for (const auto& p : world_moved) m.insert_point(p, 0.5);
    }
    return registration::make_target(m);
  }
  void add(const PointCloud& scan, const Eigen::Isometry3d&) override {
    ++added;
    for (const auto& p : scan.xyz) min_range = std::min(min_range, double(p.norm()));
    dynamic_added += std::count(scan.label.begin(), scan.label.end(), semantic_kitti::car);
  }
  std::size_t cells() override { return map_.size(); }
  std::size_t memory_bytes() const override { return 0; }
  int added = 0;
  std::size_t dynamic_added = 0;
  double min_range = 1e9;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> world_moved;

 private:
  map::NdtMap map_{map::NdtMapConfig{}, "map"};
};

}  // namespace

// The motion over one interval is the measured motion itself, over two it is applied twice, over
// none it is the identity; a motion measured over another time step is scaled to the interval.
TEST(MotionModel, ScalesTheSmoothedVelocityToAnyTimeStep) {
  MotionModel m(0.5, 0.1);
  EXPECT_FALSE(m.known());
  EXPECT_TRUE(m.over(0.1).isApprox(Eigen::Isometry3d::Identity()));
  const Eigen::Isometry3d v = lie::pose_from_xyzrpy(1.2, 0.05, 0.01, 0.001, 0.002, 0.03);
  m.reset(v, 0.1);
  ASSERT_TRUE(m.known());
  EXPECT_TRUE(m.over(0.1).isApprox(v, 1e-14));
  EXPECT_LT((m.over(0.2).matrix() - (v * v).matrix()).norm(), 1e-12);
  EXPECT_TRUE((m.over(0.05) * m.over(0.05)).isApprox(v, 1e-12));
  EXPECT_TRUE(m.over(0.0).isApprox(Eigen::Isometry3d::Identity(), 1e-14));
  // A dropped scan: the two-scan motion over 0.2 s is the same velocity, not a faster one.
  m.update(v * v, 0.2);
  EXPECT_DOUBLE_EQ(m.interval_s(), 0.1);
  EXPECT_LT((m.over(0.1).matrix() - v.matrix()).norm(), 1e-12);
  m.update(v);  // no time step: over the interval
  EXPECT_LT((m.over(0.1).matrix() - v.matrix()).norm(), 1e-12);
  // The same motion measured over twice the time is half the speed (no smoothing: gain 1).
  MotionModel raw(1.0, 0.1);
  raw.reset(v, 0.1);
  raw.update(v, 0.2);
  EXPECT_LT((raw.over(0.2).matrix() - v.matrix()).norm(), 1e-12);
  EXPECT_THROW(MotionModel(0.0, 0.1), ConfigError);
  EXPECT_THROW(MotionModel(0.5, 0.0), ConfigError);
  EXPECT_THROW(m.reset(std::nullopt, -1.0), InvalidArgument);
}

// Each stage does what its own function does, in the documented order; a scan that no stage
// changes is returned itself, and the result does not depend on the thread count.
TEST(Preprocess, StagesInOrderAndNoCopyWhenNothingChanges) {
  const auto world = street();
  PointCloud raw = scan_at(world, lie::pose_from_xyzrpy(10, 0, 1.8, 0, 0, 0.1));
  raw.time.resize(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) raw.time[i] = 0.1f * float(i) / float(raw.size());
  const Eigen::Isometry3d sweep = lie::pose_from_xyzrpy(1.5, 0.02, 0, 0, 0, 0.02);
  PreprocessConfig cfg;
  cfg.drop_transient = false;
  cfg.deskew = false;
  PointCloud work;
  EXPECT_EQ(&preprocess_scan(raw, cfg, sweep, 1, work), &raw);
  cfg.deskew = true;
  EXPECT_EQ(&preprocess_scan(raw, cfg, std::nullopt, 1, work), &raw);  // no motion: no deskew
  cfg.drop_transient = true;
  cfg.weather_filter = true;
  cfg.min_range_m = 3.0;
  PointCloud expected = filters::dror_filter(raw, cfg.dror);
  expected = map::without_transient(expected);
  deskew(expected, sweep, cfg.sweep_period_s);
  expected = registration::range_filtered(expected, cfg.min_range_m);
  for (int threads : {1, 2}) {
    const PointCloud& out = preprocess_scan(raw, cfg, sweep, threads, work);
    EXPECT_EQ(&out, &work);
    EXPECT_EQ(out.xyz, expected.xyz) << threads;
    EXPECT_EQ(out.label, expected.label) << threads;
    EXPECT_EQ(out.time, expected.time) << threads;
  }
  EXPECT_LT(expected.size(), raw.size());
  cfg.sweep_period_s = 0.0;
  EXPECT_THROW(cfg.validate(), ConfigError);
}

// The loop follows a drive down the street on a map of it, hands the map only preprocessed
// scans (no car, nothing within the range gate), and keeps the prediction when the map
// disagrees by more than the gate.
TEST(LocalMapTracker, FollowsADriveAndGatesWhatTheMapDisagreesWith) {
  const auto world = street();
  StreetMap map(world);
  LocalTrackerConfig cfg;
  cfg.preprocess.min_range_m = 2.0;
  const Eigen::Isometry3d step = lie::pose_from_xyzrpy(1.0, 0.0, 0.0, 0, 0, 0.005);
  Eigen::Isometry3d T = lie::pose_from_xyzrpy(0, 0, 1.8, 0, 0, 0);
  LocalMapTracker tracker(cfg, map, T);
  double worst = 0.0;
  for (int k = 0; k < 12; ++k) {
    const TrackedScan s =
        tracker.step(scan_at(world, T), k == 0 ? std::optional(step) : std::nullopt);
    EXPECT_FALSE(s.rejected) << k;
    worst = std::max(worst, (s.T_map_lidar.translation() - T.translation()).norm());
    T = T * step;
  }
  EXPECT_LT(worst, 0.02);
  EXPECT_EQ(map.added, 12);
  EXPECT_EQ(map.dynamic_added, 0u);
  EXPECT_GE(map.min_range, 2.0);
  EXPECT_EQ(tracker.poses().size(), 12u);
  EXPECT_TRUE(tracker.prediction().isApprox(step, 0.05));
  // A map 1 m off to the side, a gate of 0.5 m: the fit moves the scan by about 1 m, past the
  // gate, so the scan keeps its prediction, and the velocity stays.
  StreetMap moved(world);
  for (const auto& p : world) moved.world_moved.push_back(p + Eigen::Vector3d(0, 1.0, 0));
  moved.offset = Eigen::Vector3d(0, 1.0, 0);
  LocalTrackerConfig tight = cfg;
  tight.max_correction_m = 0.5;
  LocalMapTracker gated(tight, moved, T);
  gated.step(scan_at(world, T), step);
  const Eigen::Isometry3d predicted = T * step;
  const TrackedScan s = gated.step(scan_at(world, predicted));
  EXPECT_TRUE(s.rejected);
  EXPECT_GT(s.registration.num_correspondences, 0u);
  EXPECT_EQ(s.T_map_lidar.matrix(), predicted.matrix());
  EXPECT_TRUE(gated.prediction().isApprox(step, 1e-12));
  EXPECT_THROW(LocalMapTracker(cfg, map).relocalize(T), InvalidArgument);
}

// A tiled map's window follows the vehicle: the first window holds the tiles near the start, a
// move past the reload distance swaps in the window around the new position (built on a worker
// thread), and the figures count it. A single map file is one fixed target.
TEST(MapWindow, TheTiledWindowFollowsTheVehicle) {
  const ndtkit::test::TempDir d("map_window");
  map::NdtMap m(map::NdtMapConfig{}, "map");
  for (const auto& p : street()) m.insert_point(p, 0.5);
  const map::MapFileContent content = map::to_map_file_content(m);
  map::save_ndt_map(d / "street.ndtmap", m);
  map::write_map_tiles(d / "tiles", content, 20.0);
  MapWindowConfig wc;
  wc.radius_m = 30.0;
  wc.reload_m = 10.0;
  MapWindow window(d / "tiles", wc);
  ASSERT_TRUE(window.tiled());
  const auto first = window.initial(Eigen::Vector3d(0, 0, 0));
  ASSERT_GT(first->size(), 0u);
  EXPECT_LT(first->size(), registration::make_target(m).size());  // 30 m of a 120 m street
  EXPECT_EQ(window.poll(Eigen::Vector3d(5, 0, 0)), nullptr);      // within the reload distance
  // Past 1.5 x the reload distance the vehicle has outrun the worker: poll waits for it.
  const auto next = window.poll(Eigen::Vector3d(25, 0, 0));
  ASSERT_NE(next, nullptr);
  double mean_x_first = 0, mean_x_next = 0;
  for (const auto& g : first->cells()) mean_x_first += g.mean.x() / double(first->size());
  for (const auto& g : next->cells()) mean_x_next += g.mean.x() / double(next->size());
  EXPECT_GT(mean_x_next, mean_x_first + 10.0);
  EXPECT_EQ(window.poll(Eigen::Vector3d(26, 0, 0)), nullptr);  // the new centre is near
  // The swap point is a distance, not the worker's timing: a window built in time still waits
  // for 1.5 x reload_m (15 m from the centre at 25 m).
  EXPECT_EQ(window.poll(Eigen::Vector3d(36, 0, 0)), nullptr);  // 11 m: the worker starts
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(window.poll(Eigen::Vector3d(39, 0, 0)), nullptr);  // 14 m: built, not taken
  EXPECT_NE(window.poll(Eigen::Vector3d(41, 0, 0)), nullptr);  // 16 m: taken
  const MapWindowStats st = window.stats();
  EXPECT_EQ(st.reloads, 2u);
  EXPECT_LE(st.stalls, 1u);  // the first swap: 1 unless the worker finished before the look
  EXPECT_EQ(st.map_cells, content.cells.size());
  EXPECT_GT(st.tile_reads, 0u);
  EXPECT_THROW(MapWindow(d / "tiles", MapWindowConfig{10.0, 10.0}), InvalidArgument);
  MapWindow single(d / "street.ndtmap", wc);
  EXPECT_FALSE(single.tiled());
  EXPECT_EQ(single.initial(Eigen::Vector3d(50, 0, 0))->size(), registration::make_target(m).size());
  EXPECT_EQ(single.poll(Eigen::Vector3d(500, 0, 0)), nullptr);
  EXPECT_EQ(single.stats().reloads, 0u);
  EXPECT_THROW(MapWindow(d.path(), wc), IoError);  // a folder without tiles.yaml
}
