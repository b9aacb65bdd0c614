// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/drive.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/kitti_writer.hpp"
#include "ndtkit/io/png.hpp"
#include "ndtkit/sim/gnss.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"

namespace ndtkit::sim {
namespace fs = std::filesystem;

struct DriveSimulator::Impl {
  Route route;
  World world;
  Raycaster rc;
  std::vector<Actor> actors;
  Impl(const Scenario& sc, std::size_t di)
      : route(sc.route()),
        world(generate_static_world(sc, di)),
        rc(world),
        actors(generate_actors(sc, di)) {}
};

DriveSimulator::DriveSimulator(const Scenario& sc, std::size_t di) : sc_(sc), di_(di) {
  if (di >= sc.drives.size()) throw InvalidArgument("DriveSimulator: no such drive");
  impl_ = std::make_unique<Impl>(sc, di);
  n_scans_ = static_cast<std::size_t>(std::floor(drive().duration_s / sc.lidar.period_s() + 1e-9));
}

DriveSimulator::~DriveSimulator() = default;

Eigen::Isometry3d DriveSimulator::pose(double t) const {
  return vehicle_pose(impl_->route, drive().profile, t);
}

SimScan DriveSimulator::scan(std::size_t k, SweepStats* stats) const {
  const double period = sc_.lidar.period_s();
  const double t0 = k * period;
  // Moving actors are posed at mid-sweep; the ego motion is exact per column.
  const double t_mid = t0 + 0.5 * period;
  const Eigen::Vector2d ego = pose(t_mid).translation().head<2>();
  const World movers = pose_actors(impl_->route, impl_->actors, t_mid, &ego);
  std::unique_ptr<Raycaster> mrc;
  if (!movers.triangles.empty()) mrc = std::make_unique<Raycaster>(movers);
  std::mt19937_64 rng(stream_seed(sc_.seed, 1'000'000ull * (di_ + 1) + k));
  const PoseFn pose_fn = [this](double t) { return pose(t); };
  SimScan out;
  out.t0 = t0;
  out.T_world_lidar = pose(t0);
  out.cloud = simulate_sweep(impl_->rc, impl_->world, mrc.get(), mrc ? &movers : nullptr, pose_fn,
                             t0, sc_.lidar, drive().weather, rng, stats);
  return out;
}

SimulatedDrive::SimulatedDrive(Scenario sc, std::size_t di) : sc_(std::move(sc)), di_(di) {
  sim_ = std::make_unique<DriveSimulator>(sc_, di_);
  const DriveSpec& drive = sc_.drives[di_];
  const double period = sc_.lidar.period_s();
  poses_.reserve(sim_->size());
  for (std::size_t k = 0; k < sim_->size(); ++k) poses_.push_back(sim_->pose(k * period));
  const PoseFn pose = [this](double t) { return sim_->pose(t); };
  const auto truth = [&](double t) { return Eigen::Vector3d(pose(t).translation()); };
  const auto denied = [&](double t) {
    return in_tunnel(sc_, drive.profile.start_s_m + drive.profile.speed_mps * t);
  };
  ppk_ = simulate_gnss(GnssKind::ppk, sc_.gnss, drive.duration_s, truth, denied,
                       stream_seed(sc_.seed, 7000 + di_));
  online_ = simulate_gnss(GnssKind::online, sc_.gnss, drive.duration_s, truth, denied,
                          stream_seed(sc_.seed, 8000 + di_));
  imu_ = simulate_imu(sc_.imu, drive.duration_s, pose, stream_seed(sc_.seed, 9000 + di_));
}

PointCloud SimulatedDrive::scan(std::size_t i, io::ReadReport* report) const {
  if (i >= size()) throw InvalidArgument(fmt::format("{}: no scan {}", name(), i));
  PointCloud cloud = sim_->scan(i).cloud;
  cloud.ring.clear();  // a written drive has none
  if (report) *report = io::ReadReport{cloud.size(), 0};
  return cloud;
}

std::optional<double> SimulatedDrive::recorded_stamp(std::size_t i) const {
  if (i >= size()) throw InvalidArgument(fmt::format("{}: no scan {}", name(), i));
  return static_cast<double>(i) * sc_.lidar.period_s();
}

std::vector<io::GnssFix> SimulatedDrive::gnss(io::GnssKind kind, io::Need) const {
  return kind == GnssKind::ppk ? ppk_ : online_;
}

std::string SimulatedDrive::name() const {
  return fmt::format("simulated {} drive {} ({})", sc_.name, di_, sc_.drives[di_].name);
}

DriveReport write_drive(const Scenario& sc, std::size_t di, const fs::path& dir, int num_threads,
                        const std::function<void(std::size_t, std::size_t)>& progress) {
  if (di >= sc.drives.size()) throw InvalidArgument("write_drive: no such drive");
  const auto t_start = std::chrono::steady_clock::now();
  const SimulatedDrive drive(sc, di);
  std::vector<std::size_t> rays(drive.size()), particles(drive.size());
  io::KittiWriteOptions o;
  o.num_threads = num_threads;
  o.progress = progress;
  o.scan = [&](std::size_t k) {  // the simulator's own sweep, keeping its ray statistics
    SweepStats st;
    PointCloud cloud = drive.simulator().scan(k, &st).cloud;
    rays[k] = st.rays;
    particles[k] = st.particle_returns;
    return cloud;
  };
  const io::KittiWriteReport w = io::write_kitti_drive(drive, dir, o);
  DriveReport rep;
  rep.name = sc.drives[di].name;
  rep.scans = w.scans;
  rep.points = w.points;
  for (std::size_t k = 0; k < drive.size(); ++k) {
    rep.rays += rays[k];
    rep.particle_returns += particles[k];
  }
  rep.imu = w.imu;
  rep.gnss_ppk = w.gnss_ppk;
  rep.gnss_online = w.gnss_online;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return rep;
}

namespace {

std::array<std::uint8_t, 3> class_colour(std::uint16_t c) {
  switch (c) {
    case cls::road:
      return {80, 80, 80};
    case cls::parking:
      return {120, 100, 120};
    case cls::sidewalk:
      return {170, 150, 170};
    case cls::terrain:
      return {150, 190, 100};
    case cls::building:
      return {200, 120, 60};
    case cls::fence:
      return {230, 200, 60};
    case cls::other_structure:
      return {160, 60, 200};
    case cls::vegetation:
      return {30, 130, 30};
    case cls::trunk:
      return {110, 70, 20};
    case cls::pole:
      return {250, 250, 250};
    case cls::traffic_sign:
      return {255, 0, 0};
    case cls::car:
      return {60, 120, 250};
    default:
      return {0, 0, 0};
  }
}

}  // namespace

void write_topdown_png(const Scenario& sc, std::size_t di, const fs::path& png, double px) {
  const World world = generate_static_world(sc, di);
  const Raycaster rc(world);
  const Route route = sc.route();
  Eigen::AlignedBox2d box;
  for (double s = 0; s < route.length(); s += 5.0) {
    const double e = sc.road.half_width_m() + 30.0;
    box.extend(route.at(s, e));
    box.extend(route.at(s, -e));
  }
  const int W = static_cast<int>(box.sizes().x() / px) + 1,
            H = static_cast<int>(box.sizes().y() / px) + 1;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(W) * H * 3, 255);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const Eigen::Vector3d o(box.min().x() + (c + 0.5) * px, box.max().y() - (r + 0.5) * px, 60.0);
      if (auto hit = rc.cast(o, -Eigen::Vector3d::UnitZ(), 100.0)) {
        const auto col = class_colour(world.surfaces[hit->surface].semantic);
        std::copy(col.begin(), col.end(), img.begin() + 3 * (static_cast<std::size_t>(r) * W + c));
      }
    }
  const std::array<std::array<std::uint8_t, 3>, 4> traj_col = {
      {{255, 0, 255}, {0, 220, 255}, {255, 140, 0}, {0, 0, 0}}};
  for (std::size_t d = 0; d < sc.drives.size(); ++d) {
    for (double t = 0; t < sc.drives[d].duration_s; t += 0.02) {
      const Eigen::Vector3d p = vehicle_pose(route, sc.drives[d].profile, t).translation();
      const int c = static_cast<int>((p.x() - box.min().x()) / px),
                r = static_cast<int>((box.max().y() - p.y()) / px);
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (r + dr < 0 || r + dr >= H || c + dc < 0 || c + dc >= W) continue;
          const auto& col = traj_col[std::min<std::size_t>(d, 3)];
          std::copy(col.begin(), col.end(),
                    img.begin() + 3 * (static_cast<std::size_t>(r + dr) * W + c + dc));
        }
    }
  }
  io::write_png_rgb(png, W, H, img);
}

}  // namespace ndtkit::sim
