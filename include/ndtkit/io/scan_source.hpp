// SPDX-License-Identifier: BSD-3-Clause
// The scan-source seam: one interface for an ordered drive of lidar scans, whatever holds it (a
// SemanticKITTI folder, a simulator generating sweeps on demand, a recording). Every algorithm
// that walks a drive (map building, aggregation, map update, odometry, georeferencing, loop
// checks) takes a ScanSource, never a folder.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/geodetic.hpp"
#include "ndtkit/io/side_files.hpp"

namespace ndtkit::io {

/// What a reader dropped, so that nothing is lost silently.
struct ReadReport {
  std::size_t points_read = 0;
  std::size_t dropped_non_finite = 0;  ///< NaN/inf coordinates (and their labels)
  /// Finite returns farther than kMaxReturnRange_m from the sensor (a corrupt value: no lidar
  /// measures that far), dropped with their labels and times.
  std::size_t dropped_out_of_range = 0;
  std::size_t dropped() const { return dropped_non_finite + dropped_out_of_range; }
};

/// Farther than this from the sensor a scan point is not a return, m.
inline constexpr double kMaxReturnRange_m = 10'000.0;

/// What a drive holds, for `ndtkit info`: its kind, its sensor and further figures and facts of
/// its reader, in order.
struct DriveSummary {
  std::string kind;    ///< "kitti", "scan folder", "velodyne pcap", "simulated"
  std::string sensor;  ///< e.g. "VLP-16"; empty when the drive does not say
  std::vector<std::pair<std::string, double>> figures;     ///< e.g. {"data_packets", 1902}
  std::vector<std::pair<std::string, std::string>> facts;  ///< e.g. {"return_mode", "dual"}
  /// What the reader set aside or doubts (damage it stopped at, packets it skipped), each a
  /// sentence naming the file.
  std::vector<std::string> warnings;
};

/// An ordered, random-access drive of lidar scans. Scan i is a pure function of i: scan() may
/// be called in any order and from several threads at once. The count is always known (a source
/// over a stream indexes it when opened).
///
/// Frames: each scan is in its lidar frame at the sweep start ("lidar"); reference poses are
/// T_lidar0_lidar, the lidar at scan i in the drive's map frame "lidar0" (KITTI: the first lidar
/// pose; the simulator: its world frame). GNSS fixes are in the same frame.
class ScanSource {
 public:
  virtual ~ScanSource() = default;

  virtual std::size_t size() const = 0;
  /// Scan i with its channels: labels when has_labels(), per-point times (seconds since the
  /// sweep start) when has_point_times(). Non-finite points are dropped and counted in `report`.
  virtual PointCloud scan(std::size_t i, ReadReport* report = nullptr) const = 0;
  /// The sweep-start stamp the source recorded for scan i (seconds), if it has stamps.
  virtual std::optional<double> recorded_stamp(std::size_t i) const = 0;
  /// Seconds per sweep: the spacing of scans without stamps and the length of one sweep.
  virtual double sweep_period_s() const { return 0.1; }

  virtual bool has_labels() const = 0;
  virtual bool has_point_times() const = 0;
  virtual bool has_poses() const = 0;
  /// Reference lidar pose of scan i (see the frames above); InvalidArgument without poses.
  virtual const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const = 0;

  /// GNSS solutions of one kind in the map frame, sorted by time (empty when absent and optional).
  virtual std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const = 0;
  /// IMU samples in the lidar frame, sorted by time (empty when absent and optional).
  virtual std::vector<ImuSample> imu(Need need = Need::optional) const = 0;
  /// Where the GNSS fixes' frame lies on Earth: the geodetic origin of the east-north-up frame
  /// that geodetic fixes (a recording's NavSatFix) were turned into. None when the fixes are
  /// given in a local frame (the side files of a folder, the simulator).
  virtual std::optional<Geodetic> geodetic_origin() const { return std::nullopt; }

  /// Where the scans come from, for messages: a folder, a file, a simulated drive.
  virtual std::string name() const = 0;
  /// Where scan i comes from, for messages (a file, or the name and the index).
  virtual std::string scan_name(std::size_t i) const;
  /// What the drive holds beyond the scans (the default: kind "drive", nothing else).
  virtual DriveSummary summary() const { return {"drive", {}, {}, {}, {}}; }

  /// The stamp of scan i, seconds. The one rule for a missing stamp: a source without recorded
  /// stamps has scan i at i * sweep_period_s().
  double stamp(std::size_t i) const;
  /// stamp(i) of every scan.
  std::vector<double> stamps() const;
  /// T_lidar0_lidar(i) of every scan.
  std::vector<Eigen::Isometry3d> lidar_poses() const;
};

/// A source whose reference poses are replaced by others (one per scan, e.g. the lidar poses of
/// `ndtkit georef`); everything else is the base source's.
class WithPoses final : public ScanSource {
 public:
  /// A view of `base`, which must outlive it. InvalidArgument naming `origin` (where the poses
  /// come from) on a count mismatch.
  WithPoses(const ScanSource& base, std::vector<Eigen::Isometry3d> T_lidar0_lidar,
            const std::string& origin);
  /// The same, sharing the ownership of `base`.
  WithPoses(std::shared_ptr<const ScanSource> base, std::vector<Eigen::Isometry3d> T_lidar0_lidar,
            const std::string& origin);

  std::size_t size() const override { return base_->size(); }
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override {
    return base_->scan(i, report);
  }
  std::optional<double> recorded_stamp(std::size_t i) const override {
    return base_->recorded_stamp(i);
  }
  double sweep_period_s() const override { return base_->sweep_period_s(); }
  bool has_labels() const override { return base_->has_labels(); }
  bool has_point_times() const override { return base_->has_point_times(); }
  bool has_poses() const override { return true; }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override { return poses_.at(i); }
  std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const override {
    return base_->gnss(kind, need);
  }
  std::vector<ImuSample> imu(Need need = Need::optional) const override { return base_->imu(need); }
  std::optional<Geodetic> geodetic_origin() const override { return base_->geodetic_origin(); }
  std::string name() const override { return base_->name(); }
  std::string scan_name(std::size_t i) const override { return base_->scan_name(i); }
  DriveSummary summary() const override { return base_->summary(); }

 private:
  std::shared_ptr<const ScanSource> base_;
  std::vector<Eigen::Isometry3d> poses_;
};

/// The drive at `path` with the default reader settings (io/open_drive.hpp says what is read).
std::unique_ptr<ScanSource> open_scan_source(const std::filesystem::path& path);

}  // namespace ndtkit::io
