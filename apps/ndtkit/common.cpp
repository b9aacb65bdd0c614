// SPDX-License-Identifier: BSD-3-Clause
#include "common.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "ndtkit/core/threads.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::app {

namespace {

/// "" if a file can be created in the folder `dir` (tried: a probe file made and removed, so a
/// read-only mount or a folder of another user is found before any work), else why not. The
/// temporaries that dead writers left there are removed first (io/atomic_file.hpp).
std::string writable(const std::filesystem::path& dir) {
  io::remove_dead_temporaries(dir);
  const std::filesystem::path probe = io::temporary_path(dir / ".ndtkit-write-probe");
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return "folder " + dir.string() + " is not writable: " + std::strerror(errno);
  ::close(fd);
  ::unlink(probe.c_str());
  return {};
}

}  // namespace

CLI::Validator output_file() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const std::filesystem::path p(s);
        if (std::filesystem::is_directory(p)) return s + " is a folder, not a file";
        const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
        if (!std::filesystem::is_directory(dir))
          return "folder " + dir.string() + " does not exist";
        return writable(dir);
      },
      "FILE");
}

CLI::Validator output_dir() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        std::filesystem::path p = std::filesystem::absolute(s);
        if (std::filesystem::exists(p) && !std::filesystem::is_directory(p)) {
          return s + " is a file, not a folder";
        }
        // A folder not there yet is created in the nearest one that is.
        while (!std::filesystem::exists(p) && p.has_parent_path() && p != p.parent_path())
          p = p.parent_path();
        if (!std::filesystem::is_directory(p)) return p.string() + " is a file, not a folder";
        return writable(p);
      },
      "DIR");
}

void add_common(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--config", o.config_path, "YAML configuration (see 'ndtkit config dump')");
  cmd.add_flag("--json", o.json, "print machine-readable JSON on stdout");
  cmd.add_option("--threads", o.threads, "threads (default: the configuration's num_threads)")
      ->check(CLI::Range(1, kMaxThreads));
}

void add_lidar_options(CLI::App& cmd, std::string& lidar, int& columns) {
  cmd.add_option("--lidar", lidar, "vls128 or hdl64 (default " + lidar + ")")
      ->check(CLI::IsMember({"vls128", "hdl64"}));
  cmd.add_option("--columns", columns,
                 "lidar columns per revolution (default " + std::to_string(columns) + ")");
}

void add_poses_option(CLI::App& cmd, PosesOption& o, const std::string& what) {
  cmd.add_option("--poses", o.file, "lidar poses of every scan (" + what + "; default: poses.txt)");
  cmd.add_option("--poses-format", o.format,
                 "tum (default) or kitti (lidar poses, as georef writes)")
      ->check(CLI::IsMember({"tum", "kitti"}));
}

void add_drive_options(CLI::App& cmd, DriveOption& o) {
  cmd.add_option(
      "--lidar-model", o.lidar_model,
      "the sensor of a capture (vlp16, hdl32e, vlp32c, vls128) when its packets do not say it "
      "right");
  cmd.add_option("--lidar-calibration", o.lidar_calibration,
                 "the sensor's calibration: Velodyne: the ROS driver's YAML laser table; Ouster: "
                 "the sensor's metadata .json (found beside a capture when not given)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--lidar-scan-phase", o.lidar_scan_phase_deg,
                 "Velodyne: cut the sweeps where the azimuth passes this angle, deg (default 0: "
                 "ahead; 180: behind, for a sensor set to a forward field of view)")
      ->check(CLI::Range(0.0, 360.0));
  cmd.add_option("--lidar-topic", o.lidar_topic,
                 "a recording's lidar topic (PointCloud2, Velodyne or Ouster packets; default: the "
                 "only one)");
  cmd.add_option("--gnss-topic", o.gnss_topic,
                 "a recording's NavSatFix topic (default: the only one)");
  cmd.add_option("--imu-topic", o.imu_topic, "a recording's Imu topic (default: the only one)");
  cmd.add_option("--geodetic-origin", o.geodetic_origin,
                 "\"LAT LON ALT\" (deg, deg, m): the origin of the east-north-up frame a "
                 "recording's NavSatFix fixes are put in (default: its first fix; localize: the "
                 "map's own origin when it has one)");
}

}  // namespace ndtkit::app
