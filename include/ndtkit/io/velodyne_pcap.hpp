// SPDX-License-Identifier: BSD-3-Clause
// A Velodyne capture (pcap or pcapng, read with Debian's libpcap) as a drive: data packets on one
// UDP port assembled into sweeps, one per turn of the sensor, each point carrying its firing time.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/lidar_capture.hpp"
#include "ndtkit/io/velodyne.hpp"

namespace ndtkit::io {

struct VelodynePcapConfig {
  /// The sensor; std::nullopt: from the packets' product id and spacing.
  std::optional<VelodyneModel> model;
  /// A ROS velodyne_pointcloud calibration YAML; empty: the model's published table.
  std::filesystem::path calibration;
  std::uint16_t data_port = 2368;      ///< UDP destination port of the data packets
  std::uint16_t position_port = 8308;  ///< UDP destination port of the position packets
  double min_range_m = 0.4;
  double max_range_m = 200.0;
  /// A sweep that covers less of a turn (the capture's first and last, cut by the recording) is
  /// not a scan of the drive, degrees. A sensor set to a narrower field of view sends only its
  /// part of each turn: then the sweeps need as large a share of the widest one.
  double min_sweep_deg = 350.0;
  /// Sweeps are cut where the azimuth passes this angle, degrees: 0 straight ahead; 180 behind,
  /// so that a forward field of view is not split across two scans.
  double scan_phase_deg = 0.0;
};

/// What a stream of Velodyne packets (a capture, a recorded topic) holds, found when indexed.
struct VelodyneStreamSummary {
  VelodyneModel model = VelodyneModel::vlp16;
  VelodyneReturnMode return_mode = VelodyneReturnMode::strongest;
  std::uint8_t product_id = 0;
  double packet_interval_us = 0;      ///< median spacing of the data packets' own stamps
  std::size_t records = 0;            ///< pcap records or messages read
  std::size_t data_packets = 0;       ///< decoded Velodyne data packets
  std::size_t position_packets = 0;   ///< on position_port
  std::size_t other_packets = 0;      ///< other ports, protocols and IP fragments
  std::size_t malformed_packets = 0;  ///< on data_port but no valid data packet (size, flags)
  std::size_t partial_sweeps = 0;     ///< sweeps under min_sweep_deg, left out
  double sweep_period_s = 0.1;        ///< median sweep length
  /// The first damage (a cut record, a broken header) as "offset N: what"; empty when none.
  /// Everything before it is read.
  std::string damage;
  std::string first_malformed;  ///< the first malformed packet, as damage
};

/// Where a sweep is in a packet stream: its first packet (a stream position: a file offset, a
/// message; its ordinal among the data packets; its block) and the packets to read, through the
/// one that holds the next sweep's start.
struct VelodyneSweep {
  std::int64_t position = 0;
  std::size_t first_packet = 0;
  int first_block = 0;
  std::size_t packets = 0;
  int end_block = kVelodyneBlocks;  ///< blocks of the last packet read that belong to it
  double device_us = 0;             ///< the first packet's stamp, the sensor's clock (unwrapped)
  double turn_deg = 0;              ///< azimuth covered
  double stamp_s = 0;               ///< the first firing, the recorder's clock
};

class VelodynePcap final : public LidarCapture {
 public:
  /// Indexes the capture (one pass, keeping a file offset per sweep; the packets are decoded when
  /// a scan is read). IoError when it cannot be opened, FormatError naming the file when it holds
  /// no Velodyne data packet or the sensor is none of the decoded models. A capture shorter than
  /// a turn has no scans (summary() says so). Sweeps are cut where the azimuth passes 0.
  explicit VelodynePcap(std::filesystem::path path, VelodynePcapConfig config = {});

  std::size_t size() const override { return sweeps_.size(); }
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  double sweep_period_s() const override { return summary_.sweep_period_s; }
  DriveSummary summary() const override;

  const VelodyneStreamSummary& capture() const { return summary_; }

 private:
  void index();

  VelodynePcapConfig config_;
  VelodyneCalibration calibration_;
  VelodyneStreamSummary summary_;
  std::vector<VelodyneSweep> sweeps_;
};

}  // namespace ndtkit::io
