// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/recording_writer.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/geodetic.hpp"
#include "ndtkit/io/ros_messages.hpp"

namespace ndtkit::io {

namespace fs = std::filesystem;

std::size_t write_rosbag1(const ScanSource& drive, const fs::path& tmp,
                          const RecordingWriteOptions& o, const std::vector<std::size_t>& frames,
                          const std::vector<RosNavSatFix>& fixes);  // rosbag1_writer.cpp

namespace {

/// The drive's fixes of o.gnss_kind within a second of the scans' span, as NavSatFix messages
/// (none when the drive's GNSS frame is not placed on Earth).
std::vector<RosNavSatFix> navsat_fixes(const ScanSource& drive, const RecordingWriteOptions& o,
                                       const std::vector<std::size_t>& frames) {
  const std::optional<Geodetic> origin =
      o.geodetic_origin ? o.geodetic_origin : drive.geodetic_origin();
  if (!origin || frames.empty()) return {};
  const LocalEnu enu(*origin);
  const double t0 = drive.stamp(frames.front()) - 1.0, t1 = drive.stamp(frames.back()) + 1.0;
  std::vector<RosNavSatFix> out;
  for (const GnssFix& f : drive.gnss(o.gnss_kind)) {
    if (f.t < t0 || f.t > t1 || f.t < 0) continue;
    RosNavSatFix m;
    m.header.stamp_ns = std::llround(f.t * 1e9);
    m.header.frame_id = "gnss";
    m.status = 0;  // STATUS_FIX
    const Geodetic g = enu.to_geodetic(f.position);
    m.latitude_deg = g.latitude_deg, m.longitude_deg = g.longitude_deg, m.altitude_m = g.altitude_m;
    m.variance_east = m.variance_north = m.variance_up = f.sigma_m * f.sigma_m;
    out.push_back(m);
  }
  return out;
}

/// sensor_msgs/msg/PointCloud2 with its dependencies, as the ros2msg schema text MCAP carries.
constexpr const char* kPointCloud2Schema =
    "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n"
    "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"
    "================================================================================\n"
    "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    "================================================================================\n"
    "MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\n"
    "uint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\n"
    "uint8 datatype\nuint32 count\n";

/// sensor_msgs/msg/NavSatFix with its dependencies (ros2msg).
constexpr const char* kNavSatFixSchema =
    "uint8 COVARIANCE_TYPE_UNKNOWN=0\nuint8 COVARIANCE_TYPE_APPROXIMATED=1\n"
    "uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2\nuint8 COVARIANCE_TYPE_KNOWN=3\n"
    "std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\n"
    "float64 longitude\nfloat64 altitude\nfloat64[9] position_covariance\n"
    "uint8 position_covariance_type\n"
    "================================================================================\n"
    "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    "================================================================================\n"
    "MSG: sensor_msgs/NavSatStatus\nint8 STATUS_NO_FIX=-1\nint8 STATUS_FIX=0\n"
    "int8 STATUS_SBAS_FIX=1\nint8 STATUS_GBAS_FIX=2\nuint16 SERVICE_GPS=1\n"
    "uint16 SERVICE_GLONASS=2\nuint16 SERVICE_COMPASS=4\nuint16 SERVICE_GALILEO=8\n"
    "int8 status\nuint16 service\n";

/// MCAP records, to the published specification: opcode, u64 length, little-endian fields.
class McapOut {
 public:
  explicit McapOut(const fs::path& path)
      : out_(path, std::ios::binary | std::ios::trunc), path_(path) {
    if (!out_) throw IoError(fmt::format("{}: cannot open for writing", path.string()));
    out_.write("\x89MCAP0\r\n", 8);
  }
  void record(std::uint8_t op, const std::string& body) {
    out_.put(char(op));
    u64(body.size(), nullptr);
    out_.write(body.data(), std::streamsize(body.size()));
    if (!out_) throw IoError(fmt::format("{}: write failed", path_.string()));
  }
  static void u16(std::uint16_t v, std::string& s) {
    s.append(reinterpret_cast<const char*>(&v), 2);
  }
  static void u32(std::uint32_t v, std::string& s) {
    s.append(reinterpret_cast<const char*>(&v), 4);
  }
  static void str(const std::string& v, std::string& s) { u32(std::uint32_t(v.size()), s), s += v; }
  void u64(std::uint64_t v, std::string* s) {
    if (s)
      s->append(reinterpret_cast<const char*>(&v), 8);
    else
      out_.write(reinterpret_cast<const char*>(&v), 8);
  }
  void close() {
    out_.write("\x89MCAP0\r\n", 8);
    out_.close();
    if (!out_) throw IoError(fmt::format("{}: write failed", path_.string()));
  }

 private:
  std::ofstream out_;
  fs::path path_;
};

/// Schema (id) and Channel (id = schema id) records of one topic.
void mcap_channel(McapOut& m, std::uint16_t id, const char* type, const char* schema,
                  const std::string& topic) {
  std::string b;
  McapOut::u16(id, b), McapOut::str(type, b), McapOut::str("ros2msg", b);
  McapOut::u32(std::uint32_t(std::strlen(schema)), b), b += schema;
  m.record(0x03, b);  // Schema: id, name, encoding, data
  b.clear(), McapOut::u16(id, b), McapOut::u16(id, b), McapOut::str(topic, b),
      McapOut::str("cdr", b);
  McapOut::u32(0, b);
  m.record(0x04, b);  // Channel: id, schema, topic, message encoding, metadata (empty)
}

void mcap_message(McapOut& m, std::uint16_t channel, std::uint32_t sequence, std::int64_t ns,
                  const std::vector<std::uint8_t>& msg) {
  std::string b;
  McapOut::u16(channel, b), McapOut::u32(sequence, b);
  m.u64(std::uint64_t(ns), &b), m.u64(std::uint64_t(ns), &b);
  b.append(reinterpret_cast<const char*>(msg.data()), msg.size());
  m.record(0x05, b);  // Message: channel, sequence, log time, publish time, data
}

std::size_t write_mcap(const ScanSource& drive, const fs::path& tmp, const RecordingWriteOptions& o,
                       const std::vector<std::size_t>& frames,
                       const std::vector<RosNavSatFix>& fixes) {
  McapOut m(tmp);
  std::string b;
  McapOut::str("ros2", b), McapOut::str("ndtkit", b);
  m.record(0x01, b);  // Header: profile, library
  mcap_channel(m, 1, "sensor_msgs/msg/PointCloud2", kPointCloud2Schema, o.lidar_topic);
  if (!fixes.empty())
    mcap_channel(m, 2, "sensor_msgs/msg/NavSatFix", kNavSatFixSchema, o.gnss_topic);
  std::size_t next_fix = 0;
  const auto fixes_until = [&](std::int64_t ns) {
    for (; next_fix < fixes.size() && fixes[next_fix].header.stamp_ns <= ns; ++next_fix)
      mcap_message(m, 2, std::uint32_t(next_fix), fixes[next_fix].header.stamp_ns,
                   encode_nav_sat_fix(fixes[next_fix], RosEncoding::cdr));
  };
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::int64_t ns = std::llround(drive.stamp(frames[k]) * 1e9);
    if (ns < 0)
      throw InvalidArgument(
          fmt::format("{}: scan {} is stamped before 1970", drive.name(), frames[k]));
    fixes_until(ns);
    mcap_message(m, 1, std::uint32_t(k), ns,
                 encode_point_cloud2(drive.scan(frames[k]), ns, o.frame_id, RosEncoding::cdr));
    if (o.progress) o.progress(k + 1, frames.size());
  }
  fixes_until(std::numeric_limits<std::int64_t>::max());
  b.clear(), McapOut::u32(0, b);
  m.record(0x0F, b);  // DataEnd: no data section CRC
  b.clear(), m.u64(0, &b), m.u64(0, &b), McapOut::u32(0, b);
  m.record(0x02, b);  // Footer: no summary section
  m.close();
  return frames.size();
}

void sync_and_rename(const fs::path& tmp, const fs::path& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  if (fd >= 0) ::close(fd);
  std::error_code ec;
  if (!synced || (fs::rename(tmp, path, ec), ec)) {
    fs::remove(tmp, ec);
    throw IoError(fmt::format("{}: cannot put the recording in place", path.string()));
  }
}

}  // namespace

std::size_t write_recording(const ScanSource& drive, const fs::path& path,
                            const RecordingWriteOptions& o) {
  std::vector<std::size_t> frames = o.frames;
  if (frames.empty())
    for (std::size_t i = 0; i < drive.size(); ++i) frames.push_back(i);
  const fs::path tmp = temporary_path(path, o.format == RecordingFormat::mcap ? ".mcap" : ".bag");
  try {
    const std::vector<RosNavSatFix> fixes = navsat_fixes(drive, o, frames);
    const std::size_t n = o.format == RecordingFormat::mcap
                              ? write_mcap(drive, tmp, o, frames, fixes)
                              : write_rosbag1(drive, tmp, o, frames, fixes);
    sync_and_rename(tmp, path);
    return n;
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace ndtkit::io
