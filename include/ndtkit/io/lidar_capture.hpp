// SPDX-License-Identifier: BSD-3-Clause
// What every lidar capture (a pcap of one sensor's packets) has in common as a drive: scans with
// per-point times and a recorder's stamp, no labels, no reference poses, no GNSS or IMU stream.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::io {

/// The warnings of a packet stream read (a capture, a recorded packet topic) named `name`: the
/// damage it was read up to and the malformed packets skipped, each a sentence; none when clean.
std::vector<std::string> packet_stream_warnings(const std::string& name, const std::string& damage,
                                                std::size_t malformed,
                                                const std::string& first_malformed);

class LidarCapture : public ScanSource {
 public:
  bool has_labels() const override { return false; }
  bool has_point_times() const override { return true; }
  bool has_poses() const override { return false; }
  /// InvalidArgument: a capture holds no reference poses.
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override;
  /// None; IoError naming the capture when `need` is Need::required.
  std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const override;
  std::vector<ImuSample> imu(Need need = Need::optional) const override;
  std::string name() const override { return path_.string(); }

 protected:
  /// `sensor`: the family, for messages ("Velodyne").
  LidarCapture(std::filesystem::path path, std::string sensor)
      : path_(std::move(path)), sensor_(std::move(sensor)) {}

  std::filesystem::path path_;
  std::string sensor_;
};

}  // namespace ndtkit::io
