// SPDX-License-Identifier: BSD-3-Clause
// Any drive written out in the KITTI / SemanticKITTI layout that io::KittiSequence reads back.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <vector>

#include "ndtkit/io/scan_source.hpp"

namespace ndtkit::io {

/// What write_kitti_drive wrote.
struct KittiWriteReport {
  std::size_t scans = 0, points = 0, dropped = 0;  ///< dropped: what the reader dropped
  std::size_t gnss_ppk = 0, gnss_online = 0, imu = 0;
};

struct KittiWriteOptions {
  std::vector<std::size_t> frames;  ///< the scans to write, in order; empty: all
  int num_threads = 1;
  /// Produces scan i (default: the source's scan()); the simulator passes one that keeps its
  /// ray statistics. Called from several threads at once.
  std::function<PointCloud(std::size_t)> scan;
  std::function<void(std::size_t done, std::size_t total)> progress;
};

/// Writes velodyne/NNNNNN.bin (renumbered from 0), labels/ when the drive has labels,
/// point_times/ when it has per-point times, times.txt (every scan's stamp), poses.txt with an
/// identity calib.txt when it has reference poses (the lidar poses, T_lidar0_lidar), and the side
/// files gnss_ppk.txt, gnss_online.txt and imu.txt of the streams it holds. Every file atomically.
KittiWriteReport write_kitti_drive(const ScanSource& drive, const std::filesystem::path& dir,
                                   const KittiWriteOptions& options = {});

}  // namespace ndtkit::io
