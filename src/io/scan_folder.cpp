// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/scan_folder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/cloud_file.hpp"

namespace ndtkit::io {

namespace fs = std::filesystem;

namespace {

const std::set<std::string> kScanExtensions = {".bin", ".pcd", ".ply", ".xyz", ".csv"};

/// Name order with digit runs compared as numbers.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) &&
        std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      std::string_view da(a.data() + i, ie - i), db(b.data() + j, je - j);
      while (da.size() > 1 && da[0] == '0') da.remove_prefix(1);
      while (db.size() > 1 && db[0] == '0') db.remove_prefix(1);
      if (da.size() != db.size()) return da.size() < db.size();
      if (da != db) return da < db;
      i = ie, j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

/// A stamp in seconds from a name or a line: a decimal number is seconds; an integer of 10, 13,
/// 16 or 19 digits is seconds, ms, us or ns (`index_ok`: other integers are no stamp).
std::optional<double> stamp_of(std::string_view t, bool index_ok) {
  const bool integer = !t.empty() && std::all_of(t.begin(), t.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c));
  });
  if (integer) {
    const double v = std::stod(std::string(t));
    if (t.size() >= 19) return v * 1e-9;
    if (t.size() >= 16) return v * 1e-6;
    if (t.size() == 13) return v * 1e-3;
    if (t.size() == 10 || !index_ok) return v;
    return std::nullopt;
  }
  double v = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::vector<double> read_stamp_file(const fs::path& file, std::size_t n) {
  std::ifstream in(file);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", file.string()));
  std::vector<double> t;
  std::string line;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    const std::size_t a = line.find_first_not_of(" \t\r"), b = line.find_last_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    const std::optional<double> s = stamp_of(std::string_view(line).substr(a, b - a + 1), false);
    if (!s)
      throw FormatError(
          fmt::format("{}:{}: '{}' is no stamp", file.string(), no, line.substr(0, 40)));
    if (!t.empty() && *s <= t.back())
      throw FormatError(fmt::format("{}:{}: the stamps must increase", file.string(), no));
    t.push_back(*s);
  }
  if (t.size() != n)
    throw FormatError(fmt::format("{}: {} stamps for {} scans", file.string(), t.size(), n));
  return t;
}

/// Stamps from the names when every name is one and they increase.
std::vector<double> stamps_from_names(const std::vector<fs::path>& scans) {
  std::vector<double> t;
  for (const fs::path& p : scans) {
    const std::optional<double> s = stamp_of(p.stem().string(), true);
    if (!s || (!t.empty() && *s <= t.back())) return {};
    t.push_back(*s);
  }
  return t;
}

}  // namespace

bool ScanFolder::holds_scans(const fs::path& dir) {
  if (!fs::is_directory(dir) || fs::exists(dir / "velodyne")) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && kScanExtensions.count(e.path().extension().string())) return true;
  return false;
}

ScanFolder::ScanFolder(fs::path dir) : dir_(std::move(dir)) {
  std::set<std::string> kinds;
  for (const auto& e : fs::directory_iterator(dir_)) {
    const std::string ext = e.path().extension().string();
    if (!e.is_regular_file() || !kScanExtensions.count(ext)) continue;
    kinds.insert(ext);
    scans_.push_back(e.path());
  }
  if (scans_.empty())
    throw FormatError(fmt::format(
        "{}: no scan files (.bin, .pcd, .ply, .xyz, .csv) and no velodyne/ folder", dir_.string()));
  if (kinds.size() > 1)
    throw FormatError(fmt::format("{}: scans of several kinds ({}): keep one kind per folder",
                                  dir_.string(), fmt::join(kinds, ", ")));
  std::sort(scans_.begin(), scans_.end(), [](const fs::path& a, const fs::path& b) {
    return natural_less(a.filename().string(), b.filename().string());
  });
  for (const char* name : {"times.txt", "timestamps.txt"}) {
    if (!fs::exists(dir_ / name)) continue;
    stamps_ = read_stamp_file(dir_ / name, scans_.size());
    stamps_from_ = name;
    break;
  }
  if (stamps_.empty()) {
    stamps_ = stamps_from_names(scans_);
    stamps_from_ = stamps_.empty() ? "none (0.1 s apart)" : "file names";
  }
  const PointCloud first = scan(0);
  has_labels_ = first.has_labels();
  has_point_times_ = first.has_time();
}

PointCloud ScanFolder::scan(std::size_t i, ReadReport* report) const {
  CloudReadReport rep;
  PointCloud c = read_cloud(scans_.at(i), &rep);
  if (i > 0 && (c.has_labels() != has_labels_ || c.has_time() != has_point_times_))
    throw FormatError(
        fmt::format("{}: its channels (labels, times) differ from the folder's first scan",
                    scans_[i].string()));
  if (report) *report = rep;
  return c;
}

std::optional<double> ScanFolder::recorded_stamp(std::size_t i) const {
  if (stamps_.empty()) return std::nullopt;
  return stamps_.at(i);
}

const Eigen::Isometry3d& ScanFolder::T_lidar0_lidar(std::size_t) const {
  throw InvalidArgument(
      fmt::format("{}: a scan folder holds no reference poses (give --poses)", dir_.string()));
}

std::vector<GnssFix> ScanFolder::gnss(GnssKind kind, Need need) const {
  return read_folder_gnss(dir_, kind, need);
}

std::vector<ImuSample> ScanFolder::imu(Need need) const { return read_folder_imu(dir_, need); }

DriveSummary ScanFolder::summary() const {
  DriveSummary d{"scan folder", {}, {}, {}, {}};
  d.facts = {{"scan_format", scans_.front().extension().string().substr(1)},
             {"stamps", stamps_from_}};
  return d;
}

}  // namespace ndtkit::io
