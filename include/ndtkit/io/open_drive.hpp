// SPDX-License-Identifier: BSD-3-Clause
// One way in for every drive: the kind is found from the content, not the name.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "ndtkit/io/ouster_pcap.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"

namespace ndtkit::io {

/// The readers' settings, for the kinds that need them.
struct DriveOptions {
  VelodynePcapConfig velodyne;  ///< Velodyne captures and packet topics
  OusterConfig ouster;          ///< Ouster captures and packet topics
  /// Recordings: the topics (empty: the one of its type; io/bag_drive.hpp).
  std::string lidar_topic, gnss_topic, imu_topic;
  /// Recordings: the origin of the east-north-up frame their NavSatFix fixes are turned into
  /// (none: the first fix; io/bag_drive.hpp).
  std::optional<Geodetic> geodetic_origin;
};

/// The drive at `path`:
/// - a folder with velodyne/: a KITTI / SemanticKITTI sequence (io/kitti.hpp);
/// - a folder of scan files (.bin, .pcd, .ply, .xyz, .csv; io/scan_folder.hpp);
/// - a file starting as a pcap or pcapng capture: Ouster lidar packets when the sensor's metadata
///   is given or found beside it (io/ouster_pcap.hpp), else Velodyne data packets
///   (io/velodyne_pcap.hpp);
/// - a recording (io/bag_drive.hpp): a ROS 1 bag, a rosbag2 folder (metadata.yaml, .db3 or
///   .mcap files), one .db3 file or one MCAP file. IoError or
/// FormatError naming the path when it is none of these.
std::unique_ptr<ScanSource> open_scan_source(const std::filesystem::path& path,
                                             const DriveOptions& options);

}  // namespace ndtkit::io
