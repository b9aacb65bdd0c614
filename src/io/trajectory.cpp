// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/trajectory.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <string_view>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "text_util.hpp"

namespace ndtkit::io {
namespace fs = std::filesystem;

namespace {

constexpr std::string_view kGeodeticLine = "# geodetic_origin: ";

/// The frames of write_tum's header line "# T_<frame>_<child>: ..." (a child without '_').
void read_tum_header(const std::string& line, Trajectory& traj) {
  const std::size_t colon = line.find(':');
  if (line.rfind("# T_", 0) != 0 || colon == std::string::npos) return;
  const std::string name = line.substr(4, colon - 4);
  const std::size_t cut = name.rfind('_');
  if (cut == std::string::npos || cut == 0 || cut + 1 == name.size()) return;
  traj.frame = name.substr(0, cut), traj.child_frame = name.substr(cut + 1);
}

}  // namespace

Trajectory read_tum(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  Trajectory traj;
  std::string line;
  std::vector<double> v;
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    const auto first = line.find_first_not_of(" \t\r");
    if (ln == 1) read_tum_header(line, traj);
    if (line.rfind(kGeodeticLine, 0) == 0) {
      try {
        traj.geodetic_origin = parse_geodetic(line.substr(kGeodeticLine.size()), "geodetic_origin");
      } catch (const InvalidArgument& e) {
        throw FormatError(fmt::format("{}:{}: {}", path.string(), ln, e.what()));
      }
    }
    if (first == std::string::npos || line[first] == '#') continue;
    if (!detail::parse_doubles(line, v) || v.size() != 8) {
      throw FormatError(
          fmt::format("{}:{}: expected 8 numbers 't tx ty tz qx qy qz qw'", path.string(), ln));
    }
    for (double x : v)
      if (!std::isfinite(x))
        throw FormatError(fmt::format("{}:{}: non-finite value", path.string(), ln));
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    const double qn = q.norm();
    if (std::abs(qn - 1.0) > 1e-3) {
      throw FormatError(fmt::format("{}:{}: quaternion norm {} is not 1", path.string(), ln, qn));
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    traj.stamps.push_back(v[0]);
    traj.poses.push_back(T);
  }
  return traj;
}

namespace {

std::string tum_header(const std::string& frame, const std::string& child_frame) {
  return fmt::format("# T_{}_{}: timestamp tx ty tz qx qy qz qw\n", frame, child_frame);
}

/// One TUM row at full precision, appended to `s`.
void append_tum_row(std::string& s, double stamp, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  const double vals[8] = {stamp, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
  for (int k = 0; k < 8; ++k) {
    detail::append_double(s, vals[k]);
    s += k == 7 ? '\n' : ' ';
  }
}

}  // namespace

void write_tum(const fs::path& path, const Trajectory& traj) {
  if (traj.stamps.size() != traj.poses.size()) {
    throw InvalidArgument(fmt::format("{}: TUM needs one stamp per pose ({} vs {})", path.string(),
                                      traj.stamps.size(), traj.poses.size()));
  }
  std::string s = tum_header(traj.frame, traj.child_frame);
  if (traj.geodetic_origin)
    s += std::string(kGeodeticLine) + to_string(*traj.geodetic_origin) + "\n";
  for (std::size_t i = 0; i < traj.size(); ++i) append_tum_row(s, traj.stamps[i], traj.poses[i]);
  write_file_atomic(path, s);
}

TumStream::TumStream(const fs::path& path, const std::string& frame, const std::string& child_frame)
    : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_ || !(out_ << tum_header(frame, child_frame)) || !out_.flush()) {
    throw IoError(fmt::format("{}: cannot open for writing", path.string()));
  }
}

void TumStream::append(double stamp, const Eigen::Isometry3d& T) {
  std::string s;
  append_tum_row(s, stamp, T);
  if (!(out_ << s) || !out_.flush()) {
    throw IoError(fmt::format("{}: cannot write (disk full?)", path_.string()));
  }
}

Trajectory read_kitti_trajectory(const fs::path& path, const fs::path& times) {
  Trajectory traj;
  traj.poses = read_kitti_poses(path);
  if (!times.empty()) {
    traj.stamps = read_kitti_times(times);
    if (traj.stamps.size() != traj.poses.size()) {
      throw FormatError(fmt::format("{}: {} timestamps for {} poses in {}", times.string(),
                                    traj.stamps.size(), traj.poses.size(), path.string()));
    }
  }
  return traj;
}

void write_kitti_trajectory(const fs::path& path, const Trajectory& traj) {
  write_kitti_poses(path, traj.poses);
}

}  // namespace ndtkit::io
