// SPDX-License-Identifier: BSD-3-Clause
// A recording of ROS topics as a drive: the lidar topic's messages as scans (point clouds as they
// are, Velodyne packets assembled into sweeps, Ouster packets into frames), NavSatFix as GNSS fixes
// in a local east-north-up frame (GeographicLib), Imu as IMU samples.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/bag.hpp"
#include "ndtkit/io/ouster_pcap.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/tf_tree.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"

namespace ndtkit::io {

struct BagDriveConfig {
  /// The topics; empty: the one topic of its type (sensor_msgs/PointCloud2,
  /// velodyne_msgs/VelodyneScan or an Ouster PacketMsg topic not named *imu* for the lidar,
  /// NavSatFix, Imu), none when there is none.
  std::string lidar_topic, gnss_topic, imu_topic;
  VelodynePcapConfig velodyne;  ///< Velodyne packet topics: the sensor, its calibration, ranges
  /// Ouster packet topics: the metadata (empty: the recording's metadata topic), ranges.
  OusterConfig ouster;
  /// The origin of the east-north-up frame the NavSatFix fixes are turned into (a map's, so
  /// that this drive's fixes are in its frame); none: the first fix.
  std::optional<Geodetic> geodetic_origin;
};

class BagDrive final : public ScanSource {
 public:
  /// Indexes the lidar topic (a packet topic is read once to find its sweeps; Ouster packets need
  /// the metadata: the config's file, else the recording's std_msgs/String topic named
  /// *metadata*) and decodes the GNSS and IMU topics. With a /tf_static topic that links the IMU
  /// messages' frame to the lidar messages', the IMU samples are rotated into the lidar frame.
  /// FormatError naming the recording when it has no lidar topic, several without one chosen, a
  /// chosen topic it does not hold (listing those it does), or a message type this reader does not
  /// decode.
  BagDrive(std::unique_ptr<BagReader> bag, BagDriveConfig config = {});

  std::size_t size() const override;
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  double sweep_period_s() const override;
  bool has_labels() const override { return has_labels_; }
  bool has_point_times() const override { return has_point_times_; }
  bool has_poses() const override { return false; }
  const Eigen::Isometry3d& T_lidar0_lidar(std::size_t i) const override;
  /// The GNSS topic's fixes as GnssKind::online; a recording holds no post-processed ones.
  std::vector<GnssFix> gnss(GnssKind kind, Need need = Need::optional) const override;
  std::vector<ImuSample> imu(Need need = Need::optional) const override;
  /// The configured origin, else the first fix; none without a GNSS topic.
  std::optional<Geodetic> geodetic_origin() const override { return origin_; }
  std::string name() const override { return bag_->name(); }
  std::string scan_name(std::size_t i) const override;
  DriveSummary summary() const override;

  const BagReader& bag() const { return *bag_; }
  /// Frame i of an Ouster packet topic, its fields as the sensor sent them.
  OusterFrame ouster_frame(std::size_t i) const;
  /// The recording's /tf_static transforms (empty without the topic).
  const TfTree& static_transforms() const { return tf_; }

 private:
  void index_packets();
  void index_ouster();
  void read_gnss(const std::string& topic);
  void read_imu(const std::string& topic);
  void read_tf_static();
  std::string read_lidar_frame() const;
  PointCloud sweep(std::size_t i) const;

  std::unique_ptr<BagReader> bag_;
  BagDriveConfig config_;
  std::size_t lidar_ = 0;
  enum class Lidar { clouds, velodyne, ouster } lidar_kind_ = Lidar::clouds;
  bool has_point_times_ = false, has_labels_ = false;
  std::vector<BagMessageRef> lidar_msgs_;
  mutable std::vector<std::optional<double>> cloud_stamps_;  ///< filled when first asked
  mutable std::mutex stamps_mutex_;
  std::vector<VelodyneSweep> sweeps_;
  std::vector<std::size_t> accepted_before_;  ///< data packets in the messages before each
  VelodyneStreamSummary packets_summary_;
  VelodyneCalibration calibration_;
  OusterMetadata ouster_;
  std::string ouster_metadata_;  ///< where it came from
  OusterRays rays_;
  std::vector<OusterFrameRef> frames_;
  OusterStreamSummary ouster_summary_;
  std::vector<GnssFix> gnss_;
  std::vector<ImuSample> imu_;
  std::optional<Geodetic> origin_;
  std::string gnss_topic_, imu_topic_, imu_frame_, lidar_frame_;
  TfTree tf_;
  std::optional<Eigen::Isometry3d> T_lidar_imu_;  ///< applied to the IMU samples
};

}  // namespace ndtkit::io
