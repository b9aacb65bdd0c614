// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/side_files.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"

namespace ndtkit::io {
namespace fs = std::filesystem;
namespace {

/// Calls parse(istringstream&) -> bool on every non-comment line; checks times are monotonic.
template <typename T, typename Parse>
std::vector<T> read_rows(const fs::path& path, const char* layout, Parse&& parse) {
  std::vector<T> rows;
  if (!fs::exists(path)) return rows;
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open", path.string()));
  std::string line;
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    T row;
    if (!parse(ls, row)) {
      throw FormatError(fmt::format("{}:{}: expected '{}'", path.string(), ln, layout));
    }
    if (!rows.empty() && row.t < rows.back().t) {
      throw FormatError(fmt::format("{}:{}: time goes backwards", path.string(), ln));
    }
    rows.push_back(row);
  }
  return rows;
}

template <typename T>
auto first_after(const std::vector<T>& rows, double t) {
  return std::upper_bound(rows.begin(), rows.end(), t,
                          [](double v, const T& r) { return v < r.t; });
}

}  // namespace

const char* to_string(GnssKind kind) { return kind == GnssKind::ppk ? "ppk" : "online"; }

std::vector<GnssFix> read_gnss(const fs::path& path) {
  // A fix's weight in the pose graph is 1 / sigma^2: sigma must be a positive length.
  return read_rows<GnssFix>(
      path, "t x y z sigma (sigma > 0)", [](std::istringstream& ls, GnssFix& f) {
        return ls >> f.t >> f.position.x() >> f.position.y() >> f.position.z() >> f.sigma_m &&
               f.sigma_m > 0.0;
      });
}

std::vector<ImuSample> read_imu(const fs::path& path) {
  return read_rows<ImuSample>(
      path, "t ax ay az gx gy gz", [](std::istringstream& ls, ImuSample& s) {
        return static_cast<bool>(ls >> s.t >> s.accel.x() >> s.accel.y() >> s.accel.z() >>
                                 s.gyro.x() >> s.gyro.y() >> s.gyro.z());
      });
}

std::optional<GnssFix> nearest_fix(const std::vector<GnssFix>& fixes, double t, double max_dt_s) {
  if (fixes.empty()) return std::nullopt;
  const auto hi = first_after(fixes, t);
  const GnssFix* best = nullptr;
  if (hi != fixes.end()) best = &*hi;
  if (hi != fixes.begin()) {
    const GnssFix& lo = *(hi - 1);
    if (!best || t - lo.t <= best->t - t) best = &lo;
  }
  if (std::abs(best->t - t) > max_dt_s) return std::nullopt;
  return *best;
}

std::optional<GnssFix> interpolate_fix(const std::vector<GnssFix>& fixes, double t,
                                       double max_gap_s) {
  const auto hi = first_after(fixes, t);
  if (hi == fixes.begin() || hi == fixes.end()) {
    // Only an exact hit on the last fix is inside the data.
    if (!fixes.empty() && hi == fixes.end() && fixes.back().t == t) return fixes.back();
    return std::nullopt;
  }
  const GnssFix& a = *(hi - 1);
  const GnssFix& b = *hi;
  if (b.t - a.t > max_gap_s) return std::nullopt;
  const double w = (t - a.t) / (b.t - a.t);
  GnssFix f;
  f.t = t;
  f.position = (1.0 - w) * a.position + w * b.position;
  f.sigma_m = std::max(a.sigma_m, b.sigma_m);
  return f;
}

Eigen::Matrix3d integrate_gyro(const std::vector<ImuSample>& imu, double t0, double t1) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const auto first = first_after(imu, t0);
  for (std::size_t i = first == imu.begin() ? 0 : std::size_t(first - imu.begin()) - 1;
       i < imu.size() && imu[i].t < t1; ++i) {
    const double a = std::max(t0, imu[i].t);
    const double b = std::min(t1, i + 1 < imu.size() ? imu[i + 1].t : imu[i].t);
    if (b > a) R = R * lie::so3_exp(imu[i].gyro * (b - a));
  }
  return R;
}

GyroMotion gyro_motion(const std::vector<ImuSample>& imu, double prev_stamp, double stamp,
                       double sweep_period_s) {
  return {integrate_gyro(imu, prev_stamp, stamp),
          integrate_gyro(imu, stamp, stamp + sweep_period_s)};
}

}  // namespace ndtkit::io
