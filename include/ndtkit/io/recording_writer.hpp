// SPDX-License-Identifier: BSD-3-Clause
// A drive's scans written as a recording other tools open: an MCAP file (ROS 2 profile, CDR
// PointCloud2 messages; Foxglove, rosbag2) or a ROS 1 bag (Debian's librosbag-storage).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::io {

enum class RecordingFormat { mcap, rosbag1 };

struct RecordingWriteOptions {
  RecordingFormat format = RecordingFormat::mcap;
  std::string lidar_topic = "/points";
  std::string frame_id = "lidar";
  std::vector<std::size_t> frames;  ///< the scans to write, in order; empty: all
  /// The drive's GNSS fixes of this kind are written as sensor_msgs/NavSatFix on `gnss_topic`
  /// when the drive's GNSS frame lies on Earth: at `geodetic_origin` (east-north-up), else at
  /// the drive's own (ScanSource::geodetic_origin). Neither, or no fixes: no GNSS topic.
  std::string gnss_topic = "/fix";
  GnssKind gnss_kind = GnssKind::online;
  std::optional<Geodetic> geodetic_origin;
  std::function<void(std::size_t done, std::size_t total)> progress;
};

/// Writes every scan as a sensor_msgs/PointCloud2 (x y z intensity, ring and time when the drive
/// has them; io::encode_point_cloud2) stamped with its sweep start, logged at that time, and the
/// GNSS fixes within the scans' time span as NavSatFix (see above), in time order. Written
/// under a temporary name, synced and renamed into place: a killed writer leaves no partial file.
/// Returns the scans written. MCAP: messages in the data section (no chunks, no summary), which
/// readers find by scanning.
std::size_t write_recording(const ScanSource& drive, const std::filesystem::path& path,
                            const RecordingWriteOptions& options = {});

}  // namespace ndtkit::io
