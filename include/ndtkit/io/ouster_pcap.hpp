// SPDX-License-Identifier: BSD-3-Clause
// An Ouster capture (pcap or pcapng, read with Debian's libpcap) with its sensor's metadata JSON
// as a drive: the lidar packets grouped into frames by frame id, one scan per frame, each point
// carrying its column's time.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/lidar_capture.hpp"
#include "ndtkit/io/ouster.hpp"

namespace ndtkit::io {

struct OusterConfig {
  /// The sensor's metadata JSON; empty: found beside the capture (find_ouster_metadata).
  std::filesystem::path metadata;
  OusterCloudConfig cloud;
  /// A frame holding less of the column window (the recording's first and last, cut by it) is
  /// not a scan of the drive.
  double min_frame_share = 0.9;
};

/// What a stream of Ouster packets (a capture, a recorded topic) holds, found when indexed.
struct OusterStreamSummary {
  std::size_t records = 0;            ///< pcap records or messages read
  std::size_t lidar_packets = 0;      ///< packets of the profile's size
  std::size_t imu_packets = 0;        ///< on the metadata's IMU port
  std::size_t other_packets = 0;      ///< other protocols and IP fragments
  std::size_t malformed_packets = 0;  ///< lidar-port datagrams of another size
  std::size_t partial_frames = 0;     ///< under min_frame_share, left out
  double frame_period_s = 0.1;        ///< median frame length
  /// The first damage (a cut record) as "offset N: what"; empty when none. Everything before it
  /// is read.
  std::string damage;
  std::string first_malformed;
};

/// Where a frame is in a packet stream: the position of its first packet (a file offset, a
/// message), the lidar packets to read from there (through its last one), its id, the columns it
/// holds and its stamp (the recorder's time of its first packet).
struct OusterFrameRef {
  std::int64_t position = 0;
  std::size_t first_packet = 0;
  std::size_t packets = 0;
  int frame_id = 0;
  std::size_t columns = 0;
  double stamp_s = 0;
};

/// The metadata of capture `pcap` in its folder: `<stem>.json`, else the JSON whose name is the
/// longest start of the capture's (ouster-sdk's `OS-1-128_v2.3.0_1024x10.json` beside
/// `OS-1-128_v2.3.0_1024x10_lb_n3.pcap`), if it holds Ouster metadata.
std::optional<std::filesystem::path> find_ouster_metadata(const std::filesystem::path& pcap);

class OusterPcap final : public LidarCapture {
 public:
  /// Reads the metadata and indexes the capture (one pass, keeping a file offset per frame; the
  /// packets are decoded when a scan is read). IoError when a file cannot be opened, FormatError
  /// naming the file when the metadata is missing or broken or the capture holds no lidar
  /// packet of its profile.
  explicit OusterPcap(std::filesystem::path path, OusterConfig config = {});

  std::size_t size() const override { return frames_.size(); }
  PointCloud scan(std::size_t i, ReadReport* report = nullptr) const override;
  /// Frame i's fields, as the sensor sent them.
  OusterFrame frame(std::size_t i) const;
  std::optional<double> recorded_stamp(std::size_t i) const override;
  double sweep_period_s() const override { return summary_.frame_period_s; }
  DriveSummary summary() const override;

  const OusterMetadata& metadata() const { return metadata_; }
  const OusterStreamSummary& capture() const { return summary_; }

 private:
  OusterConfig config_;
  OusterMetadata metadata_;
  OusterRays rays_;
  OusterStreamSummary summary_;
  std::vector<OusterFrameRef> frames_;
};

}  // namespace ndtkit::io
