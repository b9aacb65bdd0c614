// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/kitti_writer.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <span>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"

namespace ndtkit::io {

namespace fs = std::filesystem;

namespace {

constexpr const char* kIdentityCalib =
    "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nP1: 1 0 0 0 0 1 0 0 0 0 1 0\nP2: 1 0 0 0 0 1 0 0 0 0 1 0\n"
    "P3: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 1 0 0 0 0 1 0 0 0 0 1 0\n";

void write_scan(const PointCloud& cloud, const fs::path& dir, const std::string& stem,
                const ScanSource& drive) {
  write_kitti_bin(dir / "velodyne" / (stem + ".bin"), cloud);
  if (drive.has_labels()) write_labels(dir / "labels" / (stem + ".label"), cloud.label);
  if (drive.has_point_times()) {
    write_file_atomic(
        dir / "point_times" / (stem + ".bin"),
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(cloud.time.data()),
                                      cloud.time.size() * sizeof(float)));
  }
}

void write_side_files(const ScanSource& drive, const fs::path& dir, KittiWriteReport& rep) {
  const auto ppk = drive.gnss(GnssKind::ppk), online = drive.gnss(GnssKind::online);
  if (!ppk.empty()) write_gnss(dir / "gnss_ppk.txt", ppk, "post-processed (PPK-like)");
  if (!online.empty()) write_gnss(dir / "gnss_online.txt", online, "online");
  const auto imu = drive.imu();
  if (!imu.empty()) write_imu(dir / "imu.txt", imu);
  rep.gnss_ppk = ppk.size();
  rep.gnss_online = online.size();
  rep.imu = imu.size();
}

}  // namespace

KittiWriteReport write_kitti_drive(const ScanSource& drive, const fs::path& dir,
                                   const KittiWriteOptions& o) {
  std::vector<std::size_t> frames = o.frames;
  if (frames.empty())
    for (std::size_t i = 0; i < drive.size(); ++i) frames.push_back(i);
  for (const std::size_t i : frames)
    if (i >= drive.size())
      throw InvalidArgument(fmt::format("write_kitti_drive: no scan {} in {}", i, drive.name()));
  fs::create_directories(dir / "velodyne");
  if (drive.has_labels()) fs::create_directories(dir / "labels");
  if (drive.has_point_times()) fs::create_directories(dir / "point_times");
  KittiWriteReport rep;
  std::vector<std::size_t> points(frames.size()), dropped(frames.size());
  tbb::task_arena arena(std::max(1, o.num_threads));
  const std::size_t batch = 4 * static_cast<std::size_t>(std::max(1, o.num_threads));
  for (std::size_t b0 = 0; b0 < frames.size(); b0 += batch) {
    const std::size_t b1 = std::min(frames.size(), b0 + batch);
    arena.execute([&] {
      tbb::parallel_for(b0, b1, [&](std::size_t k) {
        ReadReport rr;
        const PointCloud cloud = o.scan ? o.scan(frames[k]) : drive.scan(frames[k], &rr);
        write_scan(cloud, dir, fmt::format("{:06d}", k), drive);
        points[k] = cloud.size();
        dropped[k] = rr.dropped();
      });
    });
    if (o.progress) o.progress(b1, frames.size());
  }
  std::string times;
  std::vector<Eigen::Isometry3d> poses;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    times += fmt::format("{}\n", drive.stamp(frames[k]));
    if (drive.has_poses()) poses.push_back(drive.T_lidar0_lidar(frames[k]));
    rep.points += points[k];
    rep.dropped += dropped[k];
  }
  write_file_atomic(dir / "times.txt", times);
  if (drive.has_poses()) {
    write_kitti_poses(dir / "poses.txt", poses);
    write_file_atomic(dir / "calib.txt", std::string_view(kIdentityCalib));
  }
  write_side_files(drive, dir, rep);
  rep.scans = frames.size();
  return rep;
}

}  // namespace ndtkit::io
