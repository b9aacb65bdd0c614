// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/kitti.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "text_util.hpp"

namespace ndtkit::io {
namespace fs = std::filesystem;

namespace {

/// The one parser of KITTI .bin bytes: `labels` (empty = none) must have one entry per raw point;
/// non-finite and out-of-range points are dropped together with their label and counted, and
/// `kept` (when given) receives the raw index of every point kept.
PointCloud parse_bin(const fs::path& path, const std::vector<std::uint32_t>& labels,
                     ReadReport* report, std::vector<std::uint32_t>* kept = nullptr) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path);
  if (bytes.size() % 16 != 0) {
    throw FormatError(
        fmt::format("{}: size {} B is not a multiple of 16 B (x y z i float32): "
                    "truncated file",
                    path.string(), bytes.size()));
  }
  const std::size_t n = bytes.size() / 16;
  const bool labelled = !labels.empty();
  PointCloud cloud;
  cloud.reserve(n, labelled);
  ReadReport rep;
  rep.points_read = n;
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, 16);
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
      ++rep.dropped_non_finite;
      continue;
    }
    const double r2 = double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2];
    if (r2 > kMaxReturnRange_m * kMaxReturnRange_m) {
      ++rep.dropped_out_of_range;
      continue;
    }
    if (kept) kept->push_back(static_cast<std::uint32_t>(i));
    cloud.xyz.emplace_back(v[0], v[1], v[2]);
    cloud.intensity.push_back(std::isfinite(v[3]) ? v[3] : 0.0f);
    if (labelled) cloud.label.push_back(labels[i]);
  }
  if (report) *report = rep;
  return cloud;
}

}  // namespace

PointCloud read_kitti_bin(const fs::path& path, ReadReport* report) {
  return parse_bin(path, {}, report);
}

void write_kitti_bin(const fs::path& path, const PointCloud& cloud) {
  cloud.check_consistent();
  std::vector<std::uint8_t> bytes(cloud.size() * 16);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float v[4] = {cloud.xyz[i].x(), cloud.xyz[i].y(), cloud.xyz[i].z(), cloud.intensity[i]};
    std::memcpy(bytes.data() + 16 * i, v, 16);
  }
  write_file_atomic(path, bytes);
}

std::vector<std::uint32_t> read_labels(const fs::path& path) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path);
  if (bytes.size() % 4 != 0) {
    throw FormatError(fmt::format("{}: size {} B is not a multiple of 4 B: truncated label file",
                                  path.string(), bytes.size()));
  }
  std::vector<std::uint32_t> labels(bytes.size() / 4);
  if (!labels.empty()) std::memcpy(labels.data(), bytes.data(), bytes.size());
  return labels;
}

void write_labels(const fs::path& path, const std::vector<std::uint32_t>& labels) {
  write_file_atomic(
      path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(labels.data()),
                                          labels.size() * 4));
}

namespace {

/// The labels of `bin` from `label`, checked against the point count.
std::vector<std::uint32_t> labels_of(const fs::path& bin, const fs::path& label) {
  std::vector<std::uint32_t> labels = read_labels(label);
  std::error_code ec;
  const auto bin_bytes = fs::file_size(bin, ec);
  if (ec) throw IoError(fmt::format("{}: cannot open for reading", bin.string()));
  if (bin_bytes % 16 == 0 && labels.size() != bin_bytes / 16) {
    throw FormatError(fmt::format("{}: {} labels for {} points in {}", label.string(),
                                  labels.size(), bin_bytes / 16, bin.string()));
  }
  return labels;
}

}  // namespace

PointCloud read_labelled_scan(const fs::path& bin, const fs::path& label, ReadReport* report) {
  return parse_bin(bin, labels_of(bin, label), report);
}

namespace {

std::vector<std::string> read_lines(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

bool blank(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isspace((unsigned char)c); });
}

/// A row-major 3x4 [R|t]; `where` (file:line) names it when R is not a rotation. The
/// tolerance matches read_tum's quaternion norm check; R is kept as written, not
/// re-orthonormalised.
Eigen::Isometry3d from_3x4(const double* v, const std::string& where) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v[4 * r + c];
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(off <= 1e-3) || R.determinant() <= 0.0) {
    throw FormatError(
        fmt::format("{}: the 3x3 part is not a rotation (max |RᵀR − I| = {:.3g}, "
                    "det = {:.3g})",
                    where, off, R.determinant()));
  }
  return Eigen::Isometry3d(M);
}

}  // namespace

std::vector<Eigen::Isometry3d> read_kitti_poses(const fs::path& path) {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<double> v;
  const auto lines = read_lines(path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (blank(lines[i])) continue;
    if (!detail::parse_doubles(lines[i], v) || v.size() != 12) {
      throw FormatError(
          fmt::format("{}:{}: expected 12 numbers (row-major 3x4 pose)", path.string(), i + 1));
    }
    if (!std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
      throw FormatError(fmt::format("{}:{}: non-finite value in pose", path.string(), i + 1));
    }
    poses.push_back(from_3x4(v.data(), fmt::format("{}:{}", path.string(), i + 1)));
  }
  return poses;
}

void write_kitti_poses(const fs::path& path, const std::vector<Eigen::Isometry3d>& poses) {
  std::string s;
  for (const auto& T : poses) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        detail::append_double(s, T.matrix()(r, c));
        s += (r == 2 && c == 3) ? '\n' : ' ';
      }
  }
  write_file_atomic(path, s);
}

Eigen::Isometry3d read_kitti_calib_tr(const fs::path& path) {
  std::vector<double> v;
  for (const auto& line : read_lines(path)) {
    if (line.rfind("Tr:", 0) != 0) continue;
    if (!detail::parse_doubles(std::string_view(line).substr(3), v) || v.size() != 12) {
      throw FormatError(fmt::format("{}: 'Tr:' needs 12 numbers", path.string()));
    }
    return from_3x4(v.data(), fmt::format("{}: 'Tr:'", path.string()));
  }
  throw FormatError(fmt::format("{}: no 'Tr:' line (T_cam0_velo)", path.string()));
}

std::vector<double> read_kitti_times(const fs::path& path) {
  std::vector<double> times, v;
  const auto lines = read_lines(path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (blank(lines[i])) continue;
    if (!detail::parse_doubles(lines[i], v) || v.size() != 1 || !std::isfinite(v[0])) {
      throw FormatError(fmt::format("{}:{}: expected one timestamp", path.string(), i + 1));
    }
    times.push_back(v[0]);
  }
  return times;
}

KittiSequence::KittiSequence(fs::path dir) : dir_(std::move(dir)) {
  const fs::path velo = dir_ / "velodyne";
  if (!fs::is_directory(velo)) {
    throw IoError(fmt::format("{}: not a sequence directory (no velodyne/ folder)", dir_.string()));
  }
  for (const auto& e : fs::directory_iterator(velo)) {
    if (e.path().extension() == ".bin") scans_.push_back(e.path());
  }
  std::sort(scans_.begin(), scans_.end());
  if (scans_.empty()) throw FormatError(fmt::format("{}: no .bin scans", velo.string()));
  has_labels_ = fs::is_directory(dir_ / "labels");
  if (has_labels_) {
    for (const auto& s : scans_) {
      const fs::path l = dir_ / "labels" / s.filename().replace_extension(".label");
      if (!fs::exists(l)) throw FormatError(fmt::format("{}: missing label file", l.string()));
    }
  }
  has_point_times_ = fs::is_directory(dir_ / "point_times");
  if (fs::exists(dir_ / "poses.txt")) {
    const auto P = read_kitti_poses(dir_ / "poses.txt");
    if (P.size() != scans_.size()) {
      throw FormatError(fmt::format("{}: {} poses for {} scans", (dir_ / "poses.txt").string(),
                                    P.size(), scans_.size()));
    }
    const Eigen::Isometry3d Tr = read_kitti_calib_tr(dir_ / "calib.txt");
    const Eigen::Isometry3d Tr_inv = Tr.inverse();
    // Poses in the first lidar frame: inv(Tr) * P_k * Tr (KITTI GT is in camera frame).
    for (const auto& Pk : P) T_lidar0_lidar_.push_back(Tr_inv * Pk * Tr);
  }
  if (fs::exists(dir_ / "times.txt")) {
    times_ = read_kitti_times(dir_ / "times.txt");
    if (times_.size() != scans_.size()) {
      throw FormatError(fmt::format("{}: {} timestamps for {} scans", (dir_ / "times.txt").string(),
                                    times_.size(), scans_.size()));
    }
  }
}

const Eigen::Isometry3d& KittiSequence::T_lidar0_lidar(std::size_t i) const {
  if (!has_poses()) throw InvalidArgument(fmt::format("{}: sequence has no poses", dir_.string()));
  return T_lidar0_lidar_.at(i);
}

std::optional<double> KittiSequence::recorded_stamp(std::size_t i) const {
  if (i >= scans_.size()) throw InvalidArgument(fmt::format("{}: no scan {}", dir_.string(), i));
  if (times_.empty()) return std::nullopt;
  return times_[i];
}

std::vector<GnssFix> KittiSequence::gnss(GnssKind kind, Need need) const {
  return read_folder_gnss(dir_, kind, need);
}

std::vector<ImuSample> KittiSequence::imu(Need need) const { return read_folder_imu(dir_, need); }

PointCloud KittiSequence::scan(std::size_t i, ReadReport* report) const {
  const fs::path& bin = scans_.at(i);
  ReadReport rep;
  std::vector<std::uint32_t> kept;  // raw indexes of the kept points: their times
  PointCloud c = parse_bin(
      bin,
      has_labels_ ? labels_of(bin, dir_ / "labels" / bin.filename().replace_extension(".label"))
                  : std::vector<std::uint32_t>{},
      &rep, has_point_times_ ? &kept : nullptr);
  if (report) *report = rep;
  c.frame = "lidar";
  if (has_point_times_) {
    const fs::path tp = dir_ / "point_times" / bin.filename();
    const std::vector<std::uint8_t> bytes = read_file_bytes(tp);
    const std::size_t raw = rep.points_read;
    if (bytes.size() != 4 * raw) {
      throw FormatError(fmt::format("{}: {} B of point times for {} points in {}", tp.string(),
                                    bytes.size(), raw, bin.string()));
    }
    c.time.resize(c.size());
    std::size_t bad_times = 0;
    for (std::size_t k = 0; k < kept.size(); ++k) {
      std::memcpy(&c.time[k], bytes.data() + 4 * std::size_t{kept[k]}, 4);
      bad_times += !std::isfinite(c.time[k]);
    }
    if (bad_times > 0) {  // a point without a time cannot be deskewed: dropped as non-finite
      std::vector<std::uint8_t> keep(c.size());
      for (std::size_t k = 0; k < c.size(); ++k) keep[k] = std::isfinite(c.time[k]);
      c = select(c, keep);
      rep.dropped_non_finite += bad_times;
      if (report) *report = rep;
    }
  }
  return c;
}

std::vector<std::size_t> parse_frame_range(const std::string& spec, std::size_t n) {
  std::vector<long long> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t colon = spec.find(':', start);
    const std::string tok = spec.substr(start, colon == std::string::npos ? colon : colon - start);
    long long v = -1;
    if (!tok.empty()) {
      const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (ec != std::errc() || p != tok.data() + tok.size() || v < 0) {
        throw InvalidArgument(
            fmt::format("frames '{}': '{}' is not a non-negative integer", spec, tok));
      }
    }
    parts.push_back(v);
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  if (parts.size() < 2 || parts.size() > 3) {
    throw InvalidArgument(fmt::format("frames '{}': expected A:B or A:B:STEP", spec));
  }
  const std::size_t a = parts[0] < 0 ? 0 : static_cast<std::size_t>(parts[0]);
  const std::size_t b = parts[1] < 0 ? n : std::min<std::size_t>(parts[1], n);
  const long long step = parts.size() == 3 ? parts[2] : 1;
  if (step < 1) throw InvalidArgument(fmt::format("frames '{}': step must be >= 1", spec));
  std::vector<std::size_t> out;
  for (std::size_t i = a; i < b; i += static_cast<std::size_t>(step)) out.push_back(i);
  if (out.empty()) {
    throw InvalidArgument(fmt::format("frames '{}': selects no scan of {}", spec, n));
  }
  return out;
}

}  // namespace ndtkit::io
