// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/open_drive.hpp"

#include <fmt/format.h>

#include <fstream>
#include <string_view>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/bag_drive.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/scan_folder.hpp"

namespace ndtkit::io {

namespace {

/// What the first bytes of a file say it is.
enum class FileKind { pcap, pcapng, rosbag1, mcap, sqlite, other };

FileKind file_kind(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  std::string head(16, '\0');
  in.read(head.data(), 16);
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto starts = [&](std::string_view magic) { return head.starts_with(magic); };
  // Classic pcap in either byte order, microsecond or nanosecond stamps.
  for (std::string_view m :
       {"\xd4\xc3\xb2\xa1", "\xa1\xb2\xc3\xd4", "\x4d\x3c\xb2\xa1", "\xa1\xb2\x3c\x4d"})
    if (starts(m)) return FileKind::pcap;
  if (starts("\x0a\x0d\x0d\x0a")) return FileKind::pcapng;
  if (starts("#ROSBAG V")) return FileKind::rosbag1;
  if (starts("\x89MCAP")) return FileKind::mcap;
  if (starts(std::string_view("SQLite format 3\0", 16))) return FileKind::sqlite;
  return FileKind::other;
}

std::unique_ptr<ScanSource> bag_drive(std::unique_ptr<BagReader> bag, const DriveOptions& o) {
  BagDriveConfig c;
  c.lidar_topic = o.lidar_topic, c.gnss_topic = o.gnss_topic, c.imu_topic = o.imu_topic;
  c.geodetic_origin = o.geodetic_origin;
  c.velodyne = o.velodyne;
  c.ouster = o.ouster;
  return std::make_unique<BagDrive>(std::move(bag), c);
}

std::unique_ptr<ScanSource> open_bag(const std::filesystem::path& path, const DriveOptions& o) {
  return bag_drive(open_rosbag2(path), o);
}

/// A folder with a rosbag2 recording: metadata.yaml, or .db3 or .mcap files.
bool holds_rosbag2(const std::filesystem::path& dir) {
  if (std::filesystem::exists(dir / "metadata.yaml")) return true;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".db3" || e.path().extension() == ".mcap") return true;
  return false;
}

std::unique_ptr<ScanSource> open_file(const std::filesystem::path& path,
                                      const DriveOptions& options) {
  switch (file_kind(path)) {
    case FileKind::pcap:
    case FileKind::pcapng:
      if (!options.ouster.metadata.empty() || find_ouster_metadata(path))
        return std::make_unique<OusterPcap>(path, options.ouster);
      return std::make_unique<VelodynePcap>(path, options.velodyne);
    case FileKind::sqlite:
    case FileKind::mcap:
      return open_bag(path, options);
    case FileKind::rosbag1:
      return bag_drive(open_rosbag1(path), options);
    default:
      throw FormatError(
          fmt::format("{}: not a drive (a pcap capture, a KITTI folder or a folder of "
                      "scan files)",
                      path.string()));
  }
}

}  // namespace

std::unique_ptr<ScanSource> open_scan_source(const std::filesystem::path& path) {
  return open_scan_source(path, DriveOptions{});
}

std::unique_ptr<ScanSource> open_scan_source(const std::filesystem::path& path,
                                             const DriveOptions& options) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) throw IoError(fmt::format("{} does not exist", path.string()));
  if (!fs::is_directory(path)) return open_file(path, options);
  if (holds_rosbag2(path)) return open_bag(path, options);
  if (ScanFolder::holds_scans(path)) return std::make_unique<ScanFolder>(path);
  return std::make_unique<KittiSequence>(path);
}

}  // namespace ndtkit::io
