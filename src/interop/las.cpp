// SPDX-License-Identifier: BSD-3-Clause
// LAS 1.4 R15 (ASPRS): the public header block, point data record formats 0 to 10. Written by
// hand to the specification (interop/las.hpp says why).
#include "ndtkit/interop/las.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/semantic_kitti.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::interop {
namespace {

constexpr std::size_t kHeader14 = 375;
/// The smallest record of each point data record format 0..10 (LAS 1.4 R15 Tables 7-17).
constexpr std::array<std::uint16_t, 11> kRecordBytes = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

template <typename T>
void put(std::vector<std::uint8_t>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof(T));
}
template <typename T>
T get(const std::vector<std::uint8_t>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

void put_text(std::vector<std::uint8_t>& b, std::size_t at, const std::string& s) {
  std::memcpy(b.data() + at, s.data(), std::min<std::size_t>(s.size(), 31));
}
std::string get_text(const std::vector<std::uint8_t>& b, std::size_t at) {
  const char* p = reinterpret_cast<const char*>(b.data() + at);
  return std::string(p, strnlen(p, 32));
}

/// The public header block of LAS 1.4 for `n` points of format 6 between `lo` and `hi`.
std::vector<std::uint8_t> header(std::uint64_t n, const Eigen::Vector3d& offset,
                                 const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                 const std::string& software) {
  std::vector<std::uint8_t> h(kHeader14, 0);
  std::memcpy(h.data(), "LASF", 4);
  put<std::uint16_t>(h, 6, 0x10);  // global encoding: WKT (required for formats 6-10)
  h[24] = 1, h[25] = 4;
  put_text(h, 26, "ndtkit");
  put_text(h, 58, software);
  const auto day = std::chrono::floor<std::chrono::days>(std::chrono::system_clock::now());
  const std::chrono::year_month_day ymd(day);
  const auto jan1 = std::chrono::sys_days(ymd.year() / std::chrono::January / 1);
  put<std::uint16_t>(h, 90, std::uint16_t((day - jan1).count() + 1));
  put<std::uint16_t>(h, 92, std::uint16_t(int(ymd.year())));
  put<std::uint16_t>(h, 94, kHeader14);
  put<std::uint32_t>(h, 96, kHeader14);  // no VLRs: the points follow the header
  h[104] = 6;
  put<std::uint16_t>(h, 105, kRecordBytes[6]);
  if (n <= 0xffffffffu)
    put<std::uint32_t>(h, 107, std::uint32_t(n)), put<std::uint32_t>(h, 111, std::uint32_t(n));
  for (int k = 0; k < 3; ++k) {
    put<double>(h, 131 + 8 * k, 0.001);
    put<double>(h, 155 + 8 * k, offset[k]);
    put<double>(h, 179 + 16 * k, hi[k]);
    put<double>(h, 187 + 16 * k, lo[k]);
  }
  put<std::uint64_t>(h, 247, n);
  put<std::uint64_t>(h, 255, n);  // all first (and only) returns
  return h;
}

}  // namespace

std::uint8_t las_class_of(std::uint16_t c) {
  namespace sk = semantic_kitti;
  switch (c) {
    case 0:
      return 1;  // unclassified
    case sk::road:
    case sk::parking:
    case sk::lane_marking:
      return 11;  // road surface
    case sk::sidewalk:
    case sk::other_ground:
    case sk::terrain:
      return 2;  // ground
    case sk::vegetation:
    case sk::trunk:
      return 5;  // high vegetation
    case sk::building:
      return 6;
    case sk::pole:
      return 64;
    case sk::traffic_sign:
      return 65;
    case sk::fence:
      return 66;
    case sk::other_structure:
      return 67;
    default:
      return 68;  // other classes (vehicles, people, objects)
  }
}

void write_las(const std::filesystem::path& path, const PointCloud& cloud,
               const std::string& software) {
  cloud.check_consistent();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(0), hi = lo, sum = lo;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    lo = i ? lo.cwiseMin(p) : p, hi = i ? hi.cwiseMax(p) : p, sum += p;
  }
  const Eigen::Vector3d offset =
      cloud.empty() ? Eigen::Vector3d::Zero()
                    : Eigen::Vector3d((sum / double(cloud.size())).array().round());
  std::vector<std::uint8_t> out = header(cloud.size(), offset, lo, hi, software);
  out.resize(kHeader14 + cloud.size() * kRecordBytes[6], 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::size_t at = kHeader14 + i * kRecordBytes[6];
    for (int k = 0; k < 3; ++k) {
      const double q = std::round((double(cloud.xyz[i][k]) - offset[k]) / 0.001);
      if (!(std::abs(q) < 2147483647.0))
        throw InvalidArgument(
            fmt::format("{}: point {} is too far from the centre for LAS "
                        "millimetres",
                        path.string(), i));
      put<std::int32_t>(out, at + 4 * k, std::int32_t(q));
    }
    put<std::uint16_t>(out, at + 12, std::uint16_t(std::clamp(cloud.intensity[i], 0.0f, 65535.0f)));
    out[at + 14] = 0x11;  // return 1 of 1
    const std::uint16_t cls = cloud.has_labels() ? Label::semantic(cloud.label[i]) : 0;
    out[at + 16] = las_class_of(cls);
    out[at + 17] = cls < 256 ? std::uint8_t(cls) : 0;
    put<double>(out, at + 22, cloud.has_time() ? double(cloud.time[i]) : 0.0);
  }
  io::write_file_atomic(path, out);
}

LasPoints read_las(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> b = io::read_file_bytes(path);
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: {}", path.string(), why));
  };
  if (b.size() < 227 || std::memcmp(b.data(), "LASF", 4) != 0) fail("not a LAS file (no LASF)");
  LasPoints p;
  p.version_major = b[24], p.version_minor = b[25];
  if (p.version_major != 1 || p.version_minor > 4)
    fail(fmt::format("LAS version {}.{} (this reader reads 1.0 to 1.4)", p.version_major,
                     p.version_minor));
  const std::size_t min_header = p.version_minor <= 2 ? 227 : p.version_minor == 3 ? 235 : 375;
  const auto header_bytes = get<std::uint16_t>(b, 94);
  const auto data_at = get<std::uint32_t>(b, 96);
  if (header_bytes < min_header || b.size() < header_bytes || data_at < header_bytes)
    fail(fmt::format("header of {} B, points at {} (LAS 1.{} needs {} B)", header_bytes, data_at,
                     p.version_minor, min_header));
  const std::uint8_t format_byte = b[104];
  if (format_byte & 0xC0) fail("LAZ-compressed points (not read: decompress with laszip first)");
  p.point_format = format_byte;
  if (p.point_format > 10) fail(fmt::format("unknown point data record format {}", p.point_format));
  p.record_bytes = get<std::uint16_t>(b, 105);
  if (p.record_bytes < kRecordBytes[p.point_format])
    fail(fmt::format("records of {} B, format {} needs {}", p.record_bytes, p.point_format,
                     kRecordBytes[p.point_format]));
  p.system_identifier = get_text(b, 26), p.generating_software = get_text(b, 58);
  std::uint64_t n = get<std::uint32_t>(b, 107);
  if (p.version_minor >= 4 && header_bytes >= 255)
    n = std::max<std::uint64_t>(n, get<std::uint64_t>(b, 247));
  if (data_at > b.size() || n > (b.size() - data_at) / p.record_bytes)
    fail(fmt::format("{} points of {} B do not fit in {} B after offset {}", n, p.record_bytes,
                     b.size(), data_at));
  for (int k = 0; k < 3; ++k)
    p.scale[k] = get<double>(b, 131 + 8 * k), p.offset[k] = get<double>(b, 155 + 8 * k);
  if (!p.scale.allFinite() || !p.offset.allFinite() || (p.scale.array() == 0).any())
    fail("non-finite or zero scale or offset");
  const bool extended = p.point_format >= 6;
  const bool gps = p.point_format != 0 && p.point_format != 2;
  const std::size_t gps_at = extended ? 22 : 20;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::size_t at = data_at + i * p.record_bytes;
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k) x[k] = get<std::int32_t>(b, at + 4 * k) * p.scale[k] + p.offset[k];
    p.xyz.push_back(x);
    p.intensity.push_back(get<std::uint16_t>(b, at + 12));
    p.classification.push_back(extended ? b[at + 16] : std::uint8_t(b[at + 15] & 0x1F));
    p.user_data.push_back(b[at + 17]);
    if (gps) p.gps_time.push_back(get<double>(b, at + gps_at));
  }
  return p;
}

}  // namespace ndtkit::interop
