// SPDX-License-Identifier: BSD-3-Clause
// A folder of scan files as a drive: one file per sweep, in name order.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::io {

/// Scans as files of one kind: .bin (KITTI float32 x y z i), .pcd, .ply, .xyz or .csv (text
/// columns, io/cloud_file.hpp), in name order with the numbers in names compared as numbers
/// (scan_2 before scan_10). Stamps, the first that applies:
/// - a `times.txt` or `timestamps.txt` in the folder: one per scan, seconds (integers of 16 or
///   more digits: nanoseconds);
/// - names that are stamps: decimal numbers are seconds; integers of 10, 13, 16 or 19 digits are
///   seconds, milliseconds, microseconds or nanoseconds since 1970 (other integers are indices);
/// - none: scan i at i × 0.1 s.
/// Per-point times come from the files' time field (seconds since the sweep start). The side files
/// gnss_ppk.txt, gnss_online.txt and imu.txt are read as in a KITTI folder; reference poses come
/// only from a trajectory given with the drive (`--poses`).
class ScanFolder final : public ScanSource {
 public:
  /// FormatError naming the folder when it holds no scan file, scans of several kinds, or a
  /// stamps file whose count or order does not fit.
  explicit ScanFolder(std::filesystem::path dir);

  std::size_t size() const override { return scans_.size(); }
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  bool has_labels() const override { return has_labels_; }
  bool has_point_times() const override { return has_point_times_; }
  bool has_poses() const override { return false; }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override;
  std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const override;
  std::vector<ImuSample> imu(Need need = Need::optional) const override;
  std::string name() const override { return dir_.string(); }
  std::string scan_name(std::size_t i) const override { return scans_.at(i).string(); }
  DriveSummary summary() const override;

  /// Whether `dir` holds scan files of a kind read here (and no velodyne/ folder).
  static bool holds_scans(const std::filesystem::path& dir);

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> scans_;
  std::vector<double> stamps_;  ///< empty: none
  std::string stamps_from_;     ///< where the stamps come from, for summary()
  bool has_labels_ = false, has_point_times_ = false;
};

}  // namespace ndtkit::io
