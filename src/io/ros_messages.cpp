// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/ros_messages.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {

namespace {

/// Reads the fields of one message in order. CDR: a 4-byte encapsulation header (its second byte
/// 1 for little endian), every primitive aligned to its size counted from after that header,
/// strings with their NUL counted. ROS 1: little endian, packed, strings without a NUL.
class Reader {
 public:
  Reader(std::span<const std::uint8_t> bytes, RosEncoding enc, const std::string& what)
      : b_(bytes), enc_(enc), what_(what) {
    if (enc_ == RosEncoding::cdr) {
      if (b_.size() < 4) fail("shorter than its CDR header");
      if (b_[1] != 1)
        fail(fmt::format("CDR encapsulation 0x{:02x}{:02x}: only little-endian CDR is read", b_[0],
                         b_[1]));
      base_ = at_ = 4;
    }
  }

  template <typename T>
  T get() {
    align(sizeof(T));
    need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string string() {
    const std::uint32_t n = get<std::uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(b_.data() + at_), n);
    at_ += n;
    if (enc_ == RosEncoding::cdr) {
      if (s.empty() || s.back() != '\0') fail("a string without its NUL");
      s.pop_back();
    }
    return s;
  }
  /// A sequence's element count, checked against the bytes left (each element at least
  /// `min_bytes`).
  std::size_t count(std::size_t min_bytes) {
    const std::uint32_t n = get<std::uint32_t>();
    if (min_bytes && n > (b_.size() - at_) / min_bytes)
      fail(fmt::format("a sequence of {} elements", n));
    return n;
  }
  std::span<const std::uint8_t> bytes(std::size_t n) {
    need(n);
    const auto s = b_.subspan(at_, n);
    at_ += n;
    return s;
  }
  RosHeader header() {
    RosHeader h;
    if (enc_ == RosEncoding::ros1) (void)get<std::uint32_t>();  // seq
    h.stamp_ns = stamp();
    h.frame_id = string();
    return h;
  }
  std::int64_t stamp() {
    const auto sec = get<std::int32_t>();
    const auto nsec = get<std::uint32_t>();
    return std::int64_t{sec} * 1'000'000'000 + nsec;
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw FormatError(fmt::format("{}: {} (at byte {})", what_, why, at_));
  }

 private:
  void align(std::size_t n) {
    if (enc_ == RosEncoding::cdr) at_ = base_ + (at_ - base_ + n - 1) / n * n;
  }
  void need(std::size_t n) const {
    if (at_ > b_.size() || n > b_.size() - at_) fail("cut short");
  }

  std::span<const std::uint8_t> b_;
  RosEncoding enc_;
  const std::string& what_;
  std::size_t base_ = 0, at_ = 0;
};

/// Writes fields as Reader reads them.
class Writer {
 public:
  explicit Writer(RosEncoding enc) : enc_(enc) {
    if (enc_ == RosEncoding::cdr) b_ = {0, 1, 0, 0};
  }
  template <typename T>
  void put(T v) {
    if (enc_ == RosEncoding::cdr)
      while ((b_.size() - 4) % sizeof(T)) b_.push_back(0);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    b_.insert(b_.end(), p, p + sizeof(T));
  }
  void string(const std::string& s) {
    const bool nul = enc_ == RosEncoding::cdr;
    put(static_cast<std::uint32_t>(s.size() + (nul ? 1 : 0)));
    b_.insert(b_.end(), s.begin(), s.end());
    if (nul) b_.push_back(0);
  }
  void header(std::int64_t stamp_ns, const std::string& frame) {
    if (enc_ == RosEncoding::ros1) put<std::uint32_t>(0);
    put(static_cast<std::int32_t>(stamp_ns / 1'000'000'000));
    put(static_cast<std::uint32_t>(stamp_ns % 1'000'000'000));
    string(frame);
  }
  std::vector<std::uint8_t>& bytes() { return b_; }

 private:
  RosEncoding enc_;
  std::vector<std::uint8_t> b_;
};

/// sensor_msgs/PointField.
struct Field {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t type = 0;  ///< 1..8: INT8 UINT8 INT16 UINT16 INT32 UINT32 FLOAT32 FLOAT64
  std::uint32_t count = 1;
};

std::size_t type_size(std::uint8_t t) {
  static constexpr std::size_t sizes[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
  return t <= 8 ? sizes[t] : 0;
}

double value(const std::uint8_t* p, std::uint8_t t) {
  const auto load = [&](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (t) {
    case 1:
      return load(std::int8_t{});
    case 2:
      return load(std::uint8_t{});
    case 3:
      return load(std::int16_t{});
    case 4:
      return load(std::uint16_t{});
    case 5:
      return load(std::int32_t{});
    case 6:
      return load(std::uint32_t{});
    case 7:
      return load(float{});
    default:
      return load(double{});
  }
}

/// v as a float; NaN when it is not finite or beyond float's range (a cast would be undefined).
float narrow(double v) {
  return std::isfinite(v) && std::abs(v) <= double(std::numeric_limits<float>::max())
             ? static_cast<float>(v)
             : std::numeric_limits<float>::quiet_NaN();
}

const Field* find(const std::vector<Field>& fields, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (const Field& f : fields)
      if (f.name == n) return &f;
  return nullptr;
}

/// Per-point times in seconds relative to the header stamp (see RosCloud).
double point_time_s(double v, const Field& f, std::int64_t header_ns) {
  const bool integer = f.type <= 6;
  double s = integer ? v * 1e-9 : v;
  if (s > 86400.0) s -= static_cast<double>(header_ns) * 1e-9;  // since 1970
  return s;
}

}  // namespace

RosType ros_type(const std::string& t) {
  std::string n = t;
  if (const auto k = n.find("/msg/"); k != std::string::npos) n.erase(k, 4);
  if (n == "sensor_msgs/PointCloud2") return RosType::point_cloud2;
  if (n == "sensor_msgs/NavSatFix") return RosType::nav_sat_fix;
  if (n == "sensor_msgs/Imu") return RosType::imu;
  if (n == "velodyne_msgs/VelodyneScan") return RosType::velodyne_scan;
  if (n == "ouster_ros/PacketMsg" || n == "ouster_sensor_msgs/PacketMsg" ||
      n == "ouster_msgs/PacketMsg")
    return RosType::ouster_packet;
  if (n == "std_msgs/String") return RosType::string;
  if (n == "tf2_msgs/TFMessage" || n == "tf/tfMessage") return RosType::tf_message;
  return RosType::other;
}

RosCloud decode_point_cloud2(std::span<const std::uint8_t> bytes, RosEncoding enc,
                             const std::string& what) {
  Reader r(bytes, enc, what);
  RosCloud out;
  out.header = r.header();
  const std::uint32_t height = r.get<std::uint32_t>(), width = r.get<std::uint32_t>();
  std::vector<Field> fields(r.count(13));
  for (Field& f : fields) {
    f.name = r.string();
    f.offset = r.get<std::uint32_t>();
    f.type = r.get<std::uint8_t>();
    f.count = r.get<std::uint32_t>();
  }
  const bool big_endian = r.get<std::uint8_t>() != 0;
  const std::uint32_t point_step = r.get<std::uint32_t>(), row_step = r.get<std::uint32_t>();
  const std::span<const std::uint8_t> data = r.bytes(r.count(1));
  (void)r.get<std::uint8_t>();  // is_dense: the message is whole
  if (big_endian) r.fail("a big-endian point layout");
  const std::uint64_t n = std::uint64_t{height} * width;
  if (n && (point_step == 0 || std::uint64_t{row_step} < std::uint64_t{width} * point_step ||
            std::uint64_t{row_step} * height > data.size()))
    r.fail(fmt::format("{} x {} points of {} B in rows of {} B do not fit {} B of data", height,
                       width, point_step, row_step, data.size()));
  for (const Field& f : fields)
    if (type_size(f.type) == 0 || f.offset + type_size(f.type) > point_step)
      r.fail(fmt::format("field {} (type {}, offset {}) outside a point of {} B", f.name, f.type,
                         f.offset, point_step));
  const Field *fx = find(fields, {"x"}), *fy = find(fields, {"y"}), *fz = find(fields, {"z"});
  if (!fx || !fy || !fz) r.fail("no x, y, z fields");
  const Field* fi = find(fields, {"intensity", "reflectivity"});
  const Field* fr = find(fields, {"ring", "channel"});
  const Field* ft = find(fields, {"t", "time", "timestamp", "offset_time", "time_stamp"});
  const Field* fl = find(fields, {"label"});
  for (const Field& f : fields)
    if (&f != fx && &f != fy && &f != fz && &f != fi && &f != fr && &f != ft)
      out.ignored_fields.push_back(f.name);
  PointCloud& c = out.cloud;
  c.reserve(n, fl != nullptr, ft != nullptr, fr != nullptr);
  std::vector<double> t;
  for (std::uint32_t row = 0; row < height; ++row) {
    for (std::uint32_t col = 0; col < width; ++col) {
      const std::uint8_t* p =
          data.data() + std::size_t{row} * row_step + std::size_t{col} * point_step;
      const Vec3f xyz(narrow(value(p + fx->offset, fx->type)),
                      narrow(value(p + fy->offset, fy->type)),
                      narrow(value(p + fz->offset, fz->type)));
      if (!xyz.allFinite() || xyz == Vec3f::Zero()) {  // Ouster and others pad with zeros
        ++out.dropped_non_finite;
        continue;
      }
      c.xyz.push_back(xyz);
      const float in = fi ? narrow(value(p + fi->offset, fi->type)) : 0.0f;
      c.intensity.push_back(std::isfinite(in) ? in : 0.0f);
      if (fl) {  // a label that is no label id reads as 0, unlabelled
        const double l = value(p + fl->offset, fl->type);
        c.label.push_back(l >= 0.0 && l <= 4294967295.0 ? static_cast<std::uint32_t>(l) : 0);
      }
      if (fr) {  // a ring that is no ring number reads as 0
        const double ring = value(p + fr->offset, fr->type);
        c.ring.push_back(ring >= 0.0 && ring <= 65535.0 ? static_cast<std::uint16_t>(ring) : 0);
      }
      if (ft) t.push_back(point_time_s(value(p + ft->offset, ft->type), *ft, out.header.stamp_ns));
    }
  }
  for (double& v : t)
    if (!std::isfinite(v) || std::abs(v) > 1e9) v = 0.0;  // no time within a sweep
  const double t0 = t.empty() ? 0.0 : *std::min_element(t.begin(), t.end());
  out.stamp_ns = out.header.stamp_ns + static_cast<std::int64_t>(std::llround(t0 * 1e9));
  for (double v : t) {
    const float dt = narrow(v - t0);
    c.time.push_back(std::isfinite(dt) ? dt : 0.0f);
  }
  return out;
}

std::vector<std::uint8_t> encode_point_cloud2(const PointCloud& c, std::int64_t stamp_ns,
                                              const std::string& frame_id, RosEncoding enc) {
  c.check_consistent();
  if (stamp_ns < 0) throw InvalidArgument("encode_point_cloud2: a stamp before 1970");
  Writer w(enc);
  w.header(stamp_ns, frame_id);
  w.put<std::uint32_t>(1), w.put(static_cast<std::uint32_t>(c.size()));
  struct Out {
    const char* name;
    std::uint32_t offset;
    std::uint8_t type;
  };
  std::vector<Out> fields = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 12, 7}};
  std::uint32_t step = 16;
  if (c.has_ring()) fields.push_back({"ring", step, 4}), step += 2;
  const std::uint32_t label_at = (step + 3) / 4 * 4;
  if (c.has_labels()) step = label_at + 4, fields.push_back({"label", label_at, 6});
  if (c.has_time()) step = (step + 3) / 4 * 4, fields.push_back({"time", step, 7}), step += 4;
  w.put(static_cast<std::uint32_t>(fields.size()));
  for (const Out& f : fields)
    w.string(f.name), w.put(f.offset), w.put(f.type), w.put<std::uint32_t>(1);
  w.put<std::uint8_t>(0), w.put(step), w.put(static_cast<std::uint32_t>(step * c.size()));
  w.put(static_cast<std::uint32_t>(step * c.size()));
  std::vector<std::uint8_t>& b = w.bytes();
  for (std::size_t i = 0; i < c.size(); ++i) {
    const std::size_t at = b.size();
    b.resize(at + step, 0);
    std::memcpy(&b[at], c.xyz[i].data(), 12);
    std::memcpy(&b[at + 12], &c.intensity[i], 4);
    if (c.has_ring()) std::memcpy(&b[at + 16], &c.ring[i], 2);
    if (c.has_labels()) std::memcpy(&b[at + label_at], &c.label[i], 4);
    if (c.has_time()) std::memcpy(&b[at + step - 4], &c.time[i], 4);
  }
  w.put<std::uint8_t>(1);
  return std::move(b);
}

std::vector<std::uint8_t> encode_nav_sat_fix(const RosNavSatFix& f, RosEncoding enc) {
  if (f.header.stamp_ns < 0) throw InvalidArgument("encode_nav_sat_fix: a stamp before 1970");
  Writer w(enc);
  w.header(f.header.stamp_ns, f.header.frame_id);
  w.put(static_cast<std::int8_t>(f.status));
  w.put<std::uint16_t>(1);  // SERVICE_GPS
  w.put(f.latitude_deg), w.put(f.longitude_deg), w.put(f.altitude_m);
  const double cov[9] = {f.variance_east, 0, 0, 0, f.variance_north, 0, 0, 0, f.variance_up};
  for (double v : cov) w.put(v);
  w.put<std::uint8_t>(2);  // COVARIANCE_TYPE_DIAGONAL_KNOWN
  return std::move(w.bytes());
}

RosNavSatFix decode_nav_sat_fix(std::span<const std::uint8_t> bytes, RosEncoding enc,
                                const std::string& what) {
  Reader r(bytes, enc, what);
  RosNavSatFix f;
  f.header = r.header();
  f.status = r.get<std::int8_t>();
  (void)r.get<std::uint16_t>();  // service
  f.latitude_deg = r.get<double>();
  f.longitude_deg = r.get<double>();
  f.altitude_m = r.get<double>();
  double cov[9];
  for (double& v : cov) v = r.get<double>();
  f.variance_east = cov[0], f.variance_north = cov[4], f.variance_up = cov[8];
  (void)r.get<std::uint8_t>();  // covariance type
  return f;
}

RosImu decode_imu(std::span<const std::uint8_t> bytes, RosEncoding enc, const std::string& what) {
  Reader r(bytes, enc, what);
  RosImu m;
  m.header = r.header();
  for (int k = 0; k < 4 + 9; ++k) (void)r.get<double>();  // orientation and its covariance
  for (double& v : m.gyro) v = r.get<double>();
  for (int k = 0; k < 9; ++k) (void)r.get<double>();
  for (double& v : m.accel) v = r.get<double>();
  for (int k = 0; k < 9; ++k) (void)r.get<double>();
  return m;
}

RosPackets decode_velodyne_scan(std::span<const std::uint8_t> bytes, RosEncoding enc,
                                const std::string& what) {
  Reader r(bytes, enc, what);
  RosPackets out;
  out.header = r.header();
  const std::size_t n = r.count(1206);
  for (std::size_t i = 0; i < n; ++i) {
    out.stamp_ns.push_back(r.stamp());
    const auto p = r.bytes(1206);  // uint8[1206]: a fixed array, no length
    out.payloads.emplace_back(p.begin(), p.end());
  }
  return out;
}

std::vector<std::uint8_t> decode_packet_msg(std::span<const std::uint8_t> bytes, RosEncoding enc,
                                            const std::string& what) {
  Reader r(bytes, enc, what);
  const auto p = r.bytes(r.count(1));  // uint8[] buf
  return {p.begin(), p.end()};
}

std::vector<FrameTransform> decode_tf_message(std::span<const std::uint8_t> bytes, RosEncoding enc,
                                              const std::string& what) {
  Reader r(bytes, enc, what);
  std::vector<FrameTransform> out(r.count(72));  // stamp, two strings, 7 doubles
  for (FrameTransform& t : out) {
    t.parent = r.header().frame_id;
    t.child = r.string();
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) p[k] = r.get<double>();
    double q[4];  // x y z w
    for (double& v : q) v = r.get<double>();
    const Eigen::Quaterniond rot(q[3], q[0], q[1], q[2]);
    if (!p.allFinite() || !std::isfinite(rot.norm()) || std::abs(rot.norm() - 1.0) > 1e-3)
      r.fail(fmt::format("transform {} -> {}: not a rigid transform", t.parent, t.child));
    t.T_parent_child = Eigen::Translation3d(p) * rot.normalized();
  }
  return out;
}

std::string decode_string(std::span<const std::uint8_t> bytes, RosEncoding enc,
                          const std::string& what) {
  Reader r(bytes, enc, what);
  return r.string();
}

}  // namespace ndtkit::io
