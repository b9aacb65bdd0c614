// SPDX-License-Identifier: BSD-3-Clause
// One way in for every drive: the kind is found from the content, not the name.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"

namespace ndtkit::io {

/// The readers' settings, for the kinds that need them.
struct DriveOptions {
  VelodynePcapConfig velodyne;  ///< Velodyne captures and packet topics
  /// Recordings: the topics (empty: the one of its type; io/bag_drive.hpp).
  std::string lidar_topic, gnss_topic, imu_topic;
};

/// The drive at `path`:
/// - a folder with velodyne/: a KITTI / SemanticKITTI sequence (io/kitti.hpp);
/// - a folder of scan files (.bin, .pcd, .ply, .xyz, .csv; io/scan_folder.hpp);
/// - a file starting as a pcap or pcapng capture: Velodyne data packets (io/velodyne_pcap.hpp);
/// - a rosbag2 folder with sqlite3 storage (metadata.yaml or .db3 files), or one .db3 file
///   (io/bag_drive.hpp).
/// ROS 1 bags, MCAP files and rosbag2 folders of MCAP storage are recognised and refused with a
/// message. IoError or
/// FormatError naming the path when it is none of these.
std::unique_ptr<ScanSource> open_scan_source(const std::filesystem::path& path,
                                             const DriveOptions& options);

}  // namespace ndtkit::io
