// SPDX-License-Identifier: BSD-3-Clause
// Trajectories in TUM (t tx ty tz qx qy qz qw) and KITTI (row-major 3x4) formats, full precision.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "ndtkit/io/geodetic.hpp"

namespace ndtkit::io {

/// poses[i] = T_frame_child at stamps[i] (e.g. T_map_lidar).
struct Trajectory {
  std::string frame = "map";
  std::string child_frame = "lidar";
  std::vector<double> stamps;  ///< seconds; may be empty for KITTI files
  std::vector<Eigen::Isometry3d> poses;
  /// Where `frame` lies on Earth, when known (an east-north-up frame of GNSS fixes); TUM files
  /// keep it in a comment line "# geodetic_origin: LAT LON ALT".
  std::optional<Geodetic> geodetic_origin;
  std::size_t size() const { return poses.size(); }
};

/// '#' lines are comments; the frames come from a first line "# T_<frame>_<child>: ..." as
/// write_tum writes it (the defaults without one), the geodetic origin from its comment line.
/// FormatError names file and line on a malformed row.
Trajectory read_tum(const std::filesystem::path& path);
void write_tum(const std::filesystem::path& path, const Trajectory& traj);

/// A TUM file written pose by pose, each line flushed when added, so that a run that dies keeps
/// every pose it finished (write_tum writes a finished trajectory atomically instead).
class TumStream {
 public:
  /// Creates (truncates) `path` with its header line; IoError when it cannot be written.
  TumStream(const std::filesystem::path& path, const std::string& frame,
            const std::string& child_frame);
  /// IoError when the line cannot be written (a full disk).
  void append(double stamp, const Eigen::Isometry3d& T);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
};

/// KITTI poses; stamps from `times` when given (must have the same length).
Trajectory read_kitti_trajectory(const std::filesystem::path& path,
                                 const std::filesystem::path& times = {});
void write_kitti_trajectory(const std::filesystem::path& path, const Trajectory& traj);

}  // namespace ndtkit::io
