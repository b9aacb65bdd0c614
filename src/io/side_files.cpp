// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/side_files.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "text_util.hpp"

namespace ndtkit::io {
namespace fs = std::filesystem;
namespace {

/// Calls check(values, row) -> problem ("" = fine) on the `columns` numbers of every non-comment
/// line (exactly that many, each finite, separated by blanks); stamps must increase.
template <typename T, typename Check>
std::vector<T> read_rows(const fs::path& path, const char* layout, std::size_t columns,
                         Check&& check) {
  std::vector<T> rows;
  if (!fs::exists(path)) return rows;
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open", path.string()));
  std::string line;
  std::vector<double> v;
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    if (!detail::parse_doubles(line, v) || v.size() != columns) {
      throw FormatError(
          fmt::format("{}:{}: expected the {} numbers '{}'", path.string(), ln, columns, layout));
    }
    if (!std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
      throw FormatError(fmt::format("{}:{}: non-finite value", path.string(), ln));
    }
    T row;
    if (const std::string problem = check(v, row); !problem.empty()) {
      throw FormatError(fmt::format("{}:{}: {}", path.string(), ln, problem));
    }
    if (!rows.empty() && !(row.t > rows.back().t)) {
      throw FormatError(fmt::format("{}:{}: time {} does not increase (previous row {})",
                                    path.string(), ln, row.t, rows.back().t));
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
  return read_rows<GnssFix>(
      path, "t x y z sigma", 5, [](const std::vector<double>& v, GnssFix& f) -> std::string {
        f.t = v[0];
        f.position = Eigen::Vector3d(v[1], v[2], v[3]);
        f.sigma_m = v[4];
        if (f.position.lpNorm<Eigen::Infinity>() > kMaxGnssCoordinate_m) {
          return fmt::format("position ({}, {}, {}) beyond {:.0e} m", v[1], v[2], v[3],
                             kMaxGnssCoordinate_m);
        }
        // A fix's weight in the pose graph is 1 / sigma^2: sigma must be a positive length.
        if (!(f.sigma_m > 0.0 && f.sigma_m <= kMaxGnssSigma_m)) {
          return fmt::format("sigma {} m is not in (0, {:.0f}]", f.sigma_m, kMaxGnssSigma_m);
        }
        return {};
      });
}

std::vector<ImuSample> read_imu(const fs::path& path) {
  return read_rows<ImuSample>(
      path, "t ax ay az gx gy gz", 7,
      [](const std::vector<double>& v, ImuSample& s) -> std::string {
        s.t = v[0];
        s.accel = Eigen::Vector3d(v[1], v[2], v[3]);
        s.gyro = Eigen::Vector3d(v[4], v[5], v[6]);
        if (s.accel.lpNorm<Eigen::Infinity>() > kMaxAccel_mps2) {
          return fmt::format("acceleration ({}, {}, {}) beyond {:.0f} m/s^2", v[1], v[2], v[3],
                             kMaxAccel_mps2);
        }
        if (s.gyro.lpNorm<Eigen::Infinity>() > kMaxGyro_radps) {
          return fmt::format("angular rate ({}, {}, {}) beyond {:.0f} rad/s", v[4], v[5], v[6],
                             kMaxGyro_radps);
        }
        return {};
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

std::size_t despike_gyro(std::vector<ImuSample>& imu, double max_jump_radps) {
  std::size_t replaced = 0;
  Eigen::Vector3d before = imu.empty() ? Eigen::Vector3d::Zero() : imu.front().gyro;
  for (std::size_t i = 1; i + 1 < imu.size(); ++i) {
    const Eigen::Vector3d w = imu[i].gyro;  // the neighbours as read, not as replaced
    const Eigen::Vector3d& after = imu[i + 1].gyro;
    Eigen::Vector3d median;
    for (int k = 0; k < 3; ++k) {
      median[k] =
          std::max(std::min(before[k], w[k]), std::min(std::max(before[k], w[k]), after[k]));
    }
    if ((w - median).cwiseAbs().maxCoeff() > max_jump_radps) {
      imu[i].gyro = median;
      ++replaced;
    }
    before = w;
  }
  return replaced;
}

GyroMotion gyro_motion(const std::vector<ImuSample>& imu, double prev_stamp, double stamp,
                       double sweep_period_s) {
  return {integrate_gyro(imu, prev_stamp, stamp),
          integrate_gyro(imu, stamp, stamp + sweep_period_s)};
}

void write_gnss(const fs::path& path, const std::vector<GnssFix>& fixes, const std::string& what) {
  std::string s = fmt::format("# {} GNSS solution, drive frame: t_s x_m y_m z_m sigma_m\n", what);
  for (const GnssFix& f : fixes)
    s += fmt::format("{} {} {} {} {}\n", f.t, f.position.x(), f.position.y(), f.position.z(),
                     f.sigma_m);
  write_file_atomic(path, s);
}

void write_imu(const fs::path& path, const std::vector<ImuSample>& samples) {
  std::string s =
      "# IMU in the lidar frame: t_s ax ay az (m/s^2, gravity included) gx gy gz (rad/s)\n";
  for (const ImuSample& m : samples) {
    s += fmt::format("{} {} {} {} {} {} {}\n", m.t, m.accel.x(), m.accel.y(), m.accel.z(),
                     m.gyro.x(), m.gyro.y(), m.gyro.z());
  }
  write_file_atomic(path, s);
}

namespace {

fs::path side_file(const fs::path& dir, const std::string& name, Need need,
                   const std::string& what) {
  const fs::path file = dir / name;
  if (need == Need::required && !fs::exists(file)) {
    throw IoError(fmt::format("{} does not exist (the drive's {})", file.string(), what));
  }
  return file;
}

}  // namespace

std::vector<GnssFix> read_folder_gnss(const fs::path& dir, GnssKind kind, Need need) {
  const std::string k = to_string(kind);
  return read_gnss(side_file(dir, "gnss_" + k + ".txt", need, k + " GNSS fixes"));
}

std::vector<ImuSample> read_folder_imu(const fs::path& dir, Need need) {
  return read_imu(side_file(dir, "imu.txt", need, "IMU samples"));
}

}  // namespace ndtkit::io
