// SPDX-License-Identifier: BSD-3-Clause
// Writing a simulated drive in SemanticKITTI layout with its side files (see docs/simulation.md).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/sim/scenario.hpp"

namespace ndtkit::sim {

struct DriveReport {
  std::string name;
  std::size_t scans = 0, points = 0, rays = 0, particle_returns = 0;
  std::size_t gnss_ppk = 0, gnss_online = 0, imu = 0;
  double seconds = 0.0;  ///< wall time to simulate and write
};

/// One simulated sweep: the raw (motion-distorted) cloud with labels and point times, and the true
/// pose at the sweep start.
struct SimScan {
  PointCloud cloud;
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();  ///< at the sweep start
  double t0 = 0.0;                                                  ///< sweep start, s
};

/// The sweeps of one drive, in memory (for experiments that need no files). scan(k) is a pure
/// function of the scenario, the drive and k, and may be called from several threads at once.
class DriveSimulator {
 public:
  DriveSimulator(const Scenario& sc, std::size_t drive_index);
  ~DriveSimulator();
  DriveSimulator(const DriveSimulator&) = delete;
  DriveSimulator& operator=(const DriveSimulator&) = delete;

  std::size_t size() const { return n_scans_; }
  SimScan scan(std::size_t k, SweepStats* stats = nullptr) const;
  /// True pose T_world_lidar at absolute drive time t.
  Eigen::Isometry3d pose(double t) const;
  const DriveSpec& drive() const { return sc_.drives[di_]; }

 private:
  struct Impl;
  const Scenario& sc_;
  std::size_t di_;
  std::size_t n_scans_;
  std::unique_ptr<Impl> impl_;
};

/// A simulated drive as a scan source: sweeps are generated on demand (nothing is written to
/// disk), so drives of any length cost no files. Scan for scan, stamp for stamp and fix for fix it
/// is what write_drive writes and io::KittiSequence reads back: x, y, z, intensity, labels and
/// point times (no ring), the true poses in the world frame, PPK and online GNSS, and the IMU.
class SimulatedDrive final : public io::ScanSource {
 public:
  SimulatedDrive(Scenario sc, std::size_t drive_index);

  std::size_t size() const override { return poses_.size(); }
  PointCloud scan(std::size_t i, io::ReadReport* report = nullptr) const override;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  double sweep_period_s() const override { return sc_.lidar.period_s(); }
  bool has_labels() const override { return true; }
  bool has_point_times() const override { return true; }
  bool has_poses() const override { return true; }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override { return poses_.at(i); }
  std::vector<io::GnssFix> gnss(io::GnssKind kind,
                                io::Need need = io::Need::optional) const override;
  std::vector<io::ImuSample> imu(io::Need need = io::Need::optional) const override { return imu_; }
  std::string name() const override;

  const Scenario& scenario() const { return sc_; }
  const DriveSimulator& simulator() const { return *sim_; }

 private:
  Scenario sc_;
  std::size_t di_;
  std::unique_ptr<DriveSimulator> sim_;  // refers to sc_
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<io::GnssFix> ppk_, online_;
  std::vector<io::ImuSample> imu_;
};

/// Simulates drive `drive_index` of `sc` into `dir` (created). Scans run in parallel on
/// `num_threads`; the bytes written do not depend on the thread count.
/// `progress(done, total)` is called from the calling thread after each batch.
DriveReport write_drive(const Scenario& sc, std::size_t drive_index,
                        const std::filesystem::path& dir, int num_threads,
                        const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Top-down PNG of the drive-`drive_index` world coloured by class, with every drive's true
/// trajectory drawn on top.
void write_topdown_png(const Scenario& sc, std::size_t drive_index,
                       const std::filesystem::path& png, double pixel_m = 0.5);

}  // namespace ndtkit::sim
