// SPDX-License-Identifier: BSD-3-Clause
// KITTI / SemanticKITTI readers and writers. Frames: KITTI poses.txt holds T_cam0_camk (left
// camera); calib.txt's Tr is T_cam0_velo; lidar poses are T_velo0_velok = Tr^-1 P_k Tr.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::io {

/// KITTI .bin: float32 x y z intensity per point. FormatError if the size is not a multiple of
/// 16 bytes (truncated file). Non-finite points are dropped and counted in `report`.
PointCloud read_kitti_bin(const std::filesystem::path& path, ReadReport* report = nullptr);
void write_kitti_bin(const std::filesystem::path& path, const PointCloud& cloud);

/// SemanticKITTI .label: one uint32 per point (semantic low 16 bits, instance high 16 bits).
std::vector<std::uint32_t> read_labels(const std::filesystem::path& path);
void write_labels(const std::filesystem::path& path, const std::vector<std::uint32_t>& labels);

/// A scan and its labels read together; the label count must equal the raw point count (before
/// non-finite points are dropped, which drops their labels too).
PointCloud read_labelled_scan(const std::filesystem::path& bin, const std::filesystem::path& label,
                              ReadReport* report = nullptr);

/// KITTI poses.txt: 12 numbers per line, row-major 3x4 [R|t].
std::vector<Eigen::Isometry3d> read_kitti_poses(const std::filesystem::path& path);
void write_kitti_poses(const std::filesystem::path& path,
                       const std::vector<Eigen::Isometry3d>& poses);

/// calib.txt's `Tr:` entry (T_cam0_velo); identity if the file has no Tr line is NOT assumed:
/// FormatError names the file.
Eigen::Isometry3d read_kitti_calib_tr(const std::filesystem::path& path);

/// times.txt: one timestamp (s) per line.
std::vector<double> read_kitti_times(const std::filesystem::path& path);

/// A sequence directory in SemanticKITTI layout: velodyne/NNNNNN.bin, optional labels/*.label,
/// poses.txt (optional), calib.txt (required with poses), times.txt (optional), the simulator's
/// optional point_times/NNNNNN.bin (float32 seconds since the sweep start per point), and the side
/// files gnss_ppk.txt, gnss_online.txt and imu.txt (io/side_files.hpp).
class KittiSequence final : public ScanSource {
 public:
  explicit KittiSequence(std::filesystem::path dir);

  std::size_t size() const override { return scans_.size(); }
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  bool has_labels() const override { return has_labels_; }
  bool has_point_times() const override { return has_point_times_; }
  bool has_poses() const override { return !T_lidar0_lidar_.empty(); }
  /// Lidar pose of scan i in the first lidar frame ("lidar0"): Tr^-1 P_i Tr.
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override;
  /// gnss_ppk.txt or gnss_online.txt; Need::required makes an absent file an IoError naming it.
  std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const override;
  /// imu.txt, as gnss().
  std::vector<ImuSample> imu(Need need = Need::optional) const override;
  std::string name() const override { return dir_.string(); }
  std::string scan_name(std::size_t i) const override { return scans_.at(i).string(); }

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path scan_path(std::size_t i) const { return scans_.at(i); }

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> scans_;
  bool has_labels_ = false;
  bool has_point_times_ = false;
  std::vector<Eigen::Isometry3d> T_lidar0_lidar_;
  std::vector<double> times_;
};

/// Frame selection "A:B[:STEP]" (B exclusive, empty B = end) over a sequence of n scans.
std::vector<std::size_t> parse_frame_range(const std::string& spec, std::size_t n);

}  // namespace ndtkit::io
