// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/cloud_file.hpp"

#include <fmt/format.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <locale>
#include <sstream>
#include <string_view>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::io {
namespace fs = std::filesystem;
namespace {

/// Reads field `f` of point `i` as a double, whatever its stored type.
double field_value(const pcl::PCLPointCloud2& c, const pcl::PCLPointField& f, std::size_t i) {
  const std::uint8_t* p = c.data.data() + i * c.point_step + f.offset;
  switch (f.datatype) {
    case pcl::PCLPointField::INT8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case pcl::PCLPointField::UINT8: {
      std::uint8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& c,
                                     std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (const auto& f : c.fields)
      if (f.name == n) return &f;
  return nullptr;
}

/// Bytes of one value of a PCL field type; 0 for none.
std::size_t type_bytes(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

/// The layout PCL parsed, checked where it is read: a field's type must fit inside the point (a
/// PCD without a TYPE line gave an 8-byte SIZE to a 4-byte type, and one of 1 byte was read as 4).
void check_field(const pcl::PCLPointCloud2& c, const pcl::PCLPointField* f, const fs::path& path) {
  if (!f) return;
  const std::size_t bytes = type_bytes(f->datatype);
  if (bytes == 0 || std::size_t{f->offset} + bytes > c.point_step) {
    throw FormatError(fmt::format("{}: field {} ({} B at offset {}) does not fit a point of {} B",
                                  path.string(), f->name, bytes, f->offset, c.point_step));
  }
}

PointCloud from_pcl(const pcl::PCLPointCloud2& c, const fs::path& path, CloudReadReport* report) {
  const std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  if (c.data.size() < n * c.point_step) {
    throw FormatError(fmt::format("{}: data holds {} B for {} points of {} B: truncated file",
                                  path.string(), c.data.size(), n, c.point_step));
  }
  const auto* fx = find_field(c, {"x"});
  const auto* fy = find_field(c, {"y"});
  const auto* fz = find_field(c, {"z"});
  if (!fx || !fy || !fz) throw FormatError(fmt::format("{}: no x, y, z fields", path.string()));
  const auto* fi = find_field(c, {"intensity", "scalar_intensity", "scalar_Intensity"});
  const auto* fl = find_field(c, {"label"});
  const auto* ft = find_field(c, {"time", "t", "timestamp"});
  const auto* fr = find_field(c, {"ring"});
  for (const pcl::PCLPointField* f : {fx, fy, fz, fi, fl, ft, fr}) check_field(c, f, path);
  CloudReadReport rep;
  rep.points_read = n;
  for (const auto& f : c.fields) {
    const bool used = &f == fx || &f == fy || &f == fz || &f == fi || &f == fl || &f == ft ||
                      &f == fr || f.name == "_";
    if (!used) rep.ignored_fields.push_back(f.name);
  }
  PointCloud out;
  out.reserve(n, fl != nullptr, ft != nullptr, fr != nullptr);
  // An integer id in [0, max], else 0 and counted (a cast of anything else is undefined).
  const auto id = [](double v, double max, std::size_t& invalid) {
    if (v >= 0.0 && v <= max && v == std::floor(v)) return v;
    ++invalid;
    return 0.0;
  };
  for (std::size_t i = 0; i < n; ++i) {
    // Finite as stored: a FLOAT64 beyond float range would become inf.
    const Eigen::Vector3f p(float(field_value(c, *fx, i)), float(field_value(c, *fy, i)),
                            float(field_value(c, *fz, i)));
    if (!p.allFinite()) {
      ++rep.dropped_non_finite;
      continue;
    }
    out.xyz.push_back(p);
    const float in = fi ? float(field_value(c, *fi, i)) : 0.0f;
    out.intensity.push_back(std::isfinite(in) ? in : 0.0f);
    if (fl) {
      out.label.push_back(
          static_cast<std::uint32_t>(id(field_value(c, *fl, i), 4294967295.0, rep.invalid_labels)));
    }
    if (ft) out.time.push_back(float(field_value(c, *ft, i)));
    if (fr) {
      out.ring.push_back(
          static_cast<std::uint16_t>(id(field_value(c, *fr, i), 65535.0, rep.invalid_rings)));
    }
  }
  if (report) *report = rep;
  return out;
}

void check_readable(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
}

std::size_t values_per_point(const std::vector<std::size_t>& counts, std::size_t n_fields) {
  if (counts.empty()) return n_fields;
  std::size_t n = 0;
  for (const std::size_t c : counts) n += c;
  return n;
}

/// ASCII data cut short: PCL reads a cut last line as a point or element ("possibly
/// malformed"), its missing values as 0 and a cut number as a shorter one. A cut anywhere but at
/// a line end leaves data that does not end with a newline (refused here); one at a line end
/// leaves too few lines, which PCL refuses. `values` > 0: the last line must hold that many
/// values (a PCD point). `body`: where the data starts (-1: nowhere, the header ends the file).
template <typename Fail>
void check_ascii_end(std::ifstream& in, std::streamoff body, std::uintmax_t size,
                     std::size_t values, const Fail& fail) {
  // No data: POINTS 0, or the reader finds too few points.
  if (body < 0 || static_cast<std::uintmax_t>(body) >= size) return;
  const std::uintmax_t data_bytes = size - static_cast<std::uintmax_t>(body);
  const std::size_t tail = static_cast<std::size_t>(std::min<std::uintmax_t>(data_bytes, 65536));
  std::string buf(tail, '\0');
  in.clear();
  in.seekg(static_cast<std::streamoff>(size - tail));
  if (!in.read(buf.data(), static_cast<std::streamsize>(tail))) fail("cannot read the data");
  if (buf.back() != '\n') fail("ASCII data does not end with a newline: the last point may be cut");
  const std::size_t end = buf.find_last_not_of(" \t\r\n");
  if (values == 0 || end == std::string::npos) return;
  const std::size_t nl = buf.find_last_of('\n', end);
  const std::size_t start = nl == std::string::npos ? 0 : nl + 1;
  std::istringstream last(buf.substr(start, end + 1 - start));
  std::size_t n = 0;
  for (std::string v; last >> v;) ++n;
  if (n != values) {
    fail(fmt::format("the last ASCII point has {} values, not {}: truncated", n, values));
  }
}

/// PCL's PCD reader goes on reading header keywords (FIELDS, or its alias COLUMNS, as a prefix)
/// in the ASCII data, and then parses a layout other than the one checked: every data line must
/// start like a number.
template <typename Fail>
void check_ascii_numbers(std::ifstream& in, std::streamoff body, const Fail& fail) {
  if (body < 0) return;
  in.clear();
  in.seekg(body);
  std::string line;
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    const std::size_t k = line.find_first_not_of(" \t\r");
    if (k == std::string::npos) continue;
    const char ch = line[k];
    const bool number = std::isdigit(static_cast<unsigned char>(ch)) || ch == '-' || ch == '+' ||
                        ch == '.' || ch == 'n' || ch == 'N' || ch == 'i' || ch == 'I';
    if (!number) fail(fmt::format("data line {} is not numbers: '{}'", ln, line.substr(k, 20)));
  }
}

/// PCL's PCD reader goes on reading lines after DATA while they are empty, comments or start with
/// a header keyword (it stops at the first other line), also in binary data: a binary body whose
/// first line reads "COLUMNS..." redefined the fields and asked for 2^61 bytes. Such a body is
/// refused here; the data start PCL uses stays the line after DATA.
template <typename Fail>
void check_no_keyword_after_data(std::ifstream& in, std::streamoff body, const Fail& fail) {
  static constexpr std::array<std::string_view, 11> kKeys = {
      "VERSION", "FIELDS", "COLUMNS",   "SIZE",   "TYPE", "COUNT",
      "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  if (body < 0) return;
  in.clear();
  in.seekg(body);
  std::string line;
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    ls.imbue(std::locale::classic());
    std::string token;
    ls >> token;
    if (!token.empty() && token[0] == '#') continue;
    for (const std::string_view key : kKeys) {
      if (token.starts_with(key)) {
        fail(
            fmt::format("data line {} starts with the header keyword {} (PCL would read it as "
                        "header)",
                        ln, key));
      }
    }
    return;
  }
}

/// PCL's PCD reader crashes on some malformed headers, so the header is checked here first:
/// the required keys, consistent field counts and, for binary data, enough bytes for the points.
void check_pcd_header(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: not a valid PCD file: {}", path.string(), why));
  };
  std::string line;
  std::size_t n_fields = 0, point_bytes = 0, points = 0, width = 0, height = 1;
  std::vector<std::size_t> sizes, counts;
  std::vector<std::string> types;
  bool have_fields = false, have_width = false;
  std::string data;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    std::vector<std::string> vals;
    for (std::string v; ls >> v;) vals.push_back(v);
    const auto num = [&](const std::string& v) {
      std::size_t x = 0;
      const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
      if (ec != std::errc() || p != v.data() + v.size()) fail(key + " value '" + v + "'");
      return x;
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "TYPE") {
      types = vals;
      continue;
    }
    if (key == "FIELDS") {
      n_fields = vals.size();
      have_fields = true;
    } else if (key == "SIZE") {
      for (auto& v : vals) sizes.push_back(num(v));
    } else if (key == "COUNT") {
      for (auto& v : vals) counts.push_back(num(v));
    } else if (key == "WIDTH" && vals.size() == 1) {
      width = num(vals[0]);
      have_width = true;
    } else if (key == "HEIGHT" && vals.size() == 1) {
      height = num(vals[0]);
    } else if (key == "POINTS" && vals.size() == 1) {
      points = num(vals[0]);
    } else if (key == "DATA" && vals.size() == 1) {
      data = vals[0];
      break;
    } else
      fail("unexpected header line '" + line.substr(0, 40) + "'");
  }
  if (!have_fields || n_fields == 0) fail("no FIELDS line");
  if (sizes.size() != n_fields) fail("SIZE does not match FIELDS");
  if (!counts.empty() && counts.size() != n_fields) fail("COUNT does not match FIELDS");
  // Each field's type and size as PCL will take them: without a TYPE line PCL reads 4-byte floats
  // whatever the SIZE says.
  if (types.size() != n_fields) fail("TYPE does not match FIELDS");
  for (std::size_t i = 0; i < n_fields; ++i) {
    const bool ok = (types[i] == "F" && (sizes[i] == 4 || sizes[i] == 8)) ||
                    ((types[i] == "I" || types[i] == "U") &&
                     (sizes[i] == 1 || sizes[i] == 2 || sizes[i] == 4 || sizes[i] == 8));
    if (!ok) fail(fmt::format("field {}: TYPE {} of SIZE {}", i + 1, types[i], sizes[i]));
  }
  if (!have_width) fail("no WIDTH line");
  if (data != "ascii" && data != "binary" && data != "binary_compressed")
    fail("no valid DATA line");
  if (points != width * height) fail("POINTS differs from WIDTH x HEIGHT");
  for (std::size_t i = 0; i < n_fields; ++i)
    point_bytes += sizes[i] * (counts.empty() ? 1 : counts[i]);
  const std::streamoff body = in.tellg();
  const std::uintmax_t size = fs::file_size(path);
  if (data == "binary" && size - body < points * point_bytes) {
    fail(fmt::format("binary data holds {} B for {} points of {} B: truncated", size - body, points,
                     point_bytes));
  }
  if (data == "ascii") {
    check_ascii_end(in, body, size, values_per_point(counts, n_fields), fail);
    check_ascii_numbers(in, body, fail);
  }
  check_no_keyword_after_data(in, body, fail);
  if (data == "binary_compressed") {
    in.clear();
    in.seekg(body);
    std::uint32_t sz[2] = {0, 0};
    if (!in.read(reinterpret_cast<char*>(sz), 8) || size - body - 8 < sz[0]) {
      fail("compressed data truncated");
    }
    if (sz[1] != points * point_bytes) fail("compressed data size does not match the points");
  }
}

/// The bytes one item of a PLY property type takes; 0 for an unknown type.
std::size_t ply_type_bytes(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" ||
      t == "float32") {
    return 4;
  }
  if (t == "double" || t == "float64") return 8;
  return 0;
}

/// PCL's PLY parser loops over an element's count even when it has no properties (a hang for
/// 1e12) and allocates a point cloud for a vertex count before reading a byte (85 GB): every
/// element with items must have properties, and the smallest size of its items (a list's count
/// only; an ASCII item is at least two bytes) must fit in the bytes after the header.
void check_ply_counts(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const auto fail = [&](const std::string& why) {
    throw FormatError(fmt::format("{}: not a valid PLY file: {}", path.string(), why));
  };
  bool ascii = false;
  std::string name;
  double count = 0.0, item_bytes = 0.0, need = 0.0;
  std::size_t properties = 0;
  const auto close = [&] {
    if (count > 0 && properties == 0) fail(fmt::format("element {} has no properties", name));
    need += count * (ascii ? 2.0 : item_bytes);
  };
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // PCL's parser takes a keyword after blanks but its callbacks split the raw line: a blank
    // before obj_info failed an assertion inside PCL (an abort in the Release build too).
    if (!line.empty() && std::isspace(static_cast<unsigned char>(line[0]))) {
      fail("a header line starts with blanks: '" + line.substr(0, 40) + "'");
    }
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      std::string f;
      ls >> f;
      ascii = f == "ascii";
    } else if (key == "element") {
      if (!name.empty()) close();
      ls >> name >> count;
      if (!ls || count < 0) fail("element line '" + line.substr(0, 40) + "'");
      item_bytes = 0.0;
      properties = 0;
    } else if (key == "property") {
      std::string type;
      ls >> type;
      if (type == "list") ls >> type;  // the count's type: a list takes at least its count
      item_bytes += static_cast<double>(ply_type_bytes(type));
      ++properties;
    } else if (key == "end_header") {
      if (!name.empty()) close();
      const double data =
          static_cast<double>(fs::file_size(path)) - static_cast<double>(in.tellg());
      if (need > data) {
        fail(fmt::format("its elements need at least {:.0f} B, the data holds {:.0f} B", need,
                         data));
      }
      return;
    }
  }
  // Without it PCL's parser still walks the elements it was told of (a 94-byte file with
  // 4294967285 vertices of no property took 20 s).
  fail("no end_header line");
}

/// An ASCII PLY cut short (check_ascii_end; its elements may be of several kinds, so only the
/// final newline is checked).
void check_ply_ascii_end(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  bool ascii = false;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("format ascii", 0) == 0) ascii = true;
    if (line == "end_header") break;
  }
  if (!ascii || !in) return;  // binary, or no header end (PCL refuses it)
  check_ascii_end(in, in.tellg(), fs::file_size(path), 0, [&](const std::string& why) {
    throw FormatError(fmt::format("{}: not a valid PLY file: {}", path.string(), why));
  });
}

}  // namespace

PointCloud read_pcd(const fs::path& path, CloudReadReport* report) {
  check_readable(path);
  check_pcd_header(path);
  pcl::PCLPointCloud2 c;
  pcl::PCDReader reader;
  if (reader.read(path.string(), c) < 0) {
    throw FormatError(
        fmt::format("{}: not a readable PCD file (bad header or truncated data)", path.string()));
  }
  return from_pcl(c, path, report);
}

PointCloud read_ply(const fs::path& path, CloudReadReport* report) {
  check_readable(path);
  check_ply_counts(path);
  check_ply_ascii_end(path);
  pcl::PCLPointCloud2 c;
  pcl::PLYReader reader;
  if (reader.read(path.string(), c) < 0) {
    throw FormatError(
        fmt::format("{}: not a readable PLY file (bad header or truncated data)", path.string()));
  }
  return from_pcl(c, path, report);
}

PointCloud read_cloud(const fs::path& path, CloudReadReport* report) {
  const std::string ext = path.extension().string();
  if (ext == ".pcd") return read_pcd(path, report);
  if (ext == ".ply") return read_ply(path, report);
  if (ext == ".bin") return read_kitti_bin(path, report);
  if (ext == ".xyz" || ext == ".csv") return read_text_cloud(path, report);
  throw FormatError(fmt::format(
      "{}: unknown point cloud extension '{}' (.pcd, .ply, .bin, .xyz, .csv)", path.string(), ext));
}

namespace {

pcl::PCLPointCloud2 to_pcl(const PointCloud& cloud) {
  cloud.check_consistent();
  pcl::PCLPointCloud2 c;
  const auto add = [&](const char* name, std::uint8_t type, std::uint32_t size) {
    pcl::PCLPointField f;
    f.name = name;
    f.offset = c.point_step;
    f.datatype = type;
    f.count = 1;
    c.fields.push_back(f);
    c.point_step += size;
  };
  add("x", pcl::PCLPointField::FLOAT32, 4);
  add("y", pcl::PCLPointField::FLOAT32, 4);
  add("z", pcl::PCLPointField::FLOAT32, 4);
  add("intensity", pcl::PCLPointField::FLOAT32, 4);
  if (cloud.has_labels()) add("label", pcl::PCLPointField::UINT32, 4);
  if (cloud.has_time()) add("time", pcl::PCLPointField::FLOAT32, 4);
  if (cloud.has_ring()) add("ring", pcl::PCLPointField::UINT16, 2);
  c.width = static_cast<std::uint32_t>(cloud.size());
  c.height = 1;
  c.is_dense = true;
  c.row_step = c.point_step * c.width;
  c.data.resize(static_cast<std::size_t>(c.row_step));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::uint8_t* p = c.data.data() + i * c.point_step;
    std::memcpy(p, cloud.xyz[i].data(), 12);
    std::memcpy(p + 12, &cloud.intensity[i], 4);
    std::uint32_t at = 16;
    if (cloud.has_labels()) {
      std::memcpy(p + at, &cloud.label[i], 4);
      at += 4;
    }
    if (cloud.has_time()) {
      std::memcpy(p + at, &cloud.time[i], 4);
      at += 4;
    }
    if (cloud.has_ring()) std::memcpy(p + at, &cloud.ring[i], 2);
  }
  return c;
}

/// PCL writes in place; we write beside the target and rename for atomicity.
template <typename WriteFn>
void write_via_temp(const fs::path& path, WriteFn&& write) {
  const fs::path tmp = temporary_path(path, path.extension().string());
  if (write(tmp.string()) < 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw IoError(fmt::format("{}: write failed", path.string()));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(fmt::format("{}: cannot rename into place: {}", path.string(), ec.message()));
  }
}

}  // namespace

void write_pcd(const fs::path& path, const PointCloud& cloud, PcdEncoding encoding) {
  const pcl::PCLPointCloud2 c = to_pcl(cloud);
  write_via_temp(path, [&](const std::string& tmp) {
    pcl::PCDWriter w;
    switch (encoding) {
      case PcdEncoding::ascii:
        return w.writeASCII(tmp, c, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), 9);
      case PcdEncoding::binary:
        return w.writeBinary(tmp, c);
      case PcdEncoding::binary_compressed:
        return w.writeBinaryCompressed(tmp, c);
    }
    return -1;
  });
}

void write_ply(const fs::path& path, const PointCloud& cloud) {
  const pcl::PCLPointCloud2 c = to_pcl(cloud);
  write_via_temp(path, [&](const std::string& tmp) {
    pcl::PLYWriter w;
    return w.writeBinary(tmp, c);
  });
}

void write_id_ply(const fs::path& path, const std::vector<Eigen::Vector3f>& xyz,
                  const std::vector<std::int32_t>& ids) {
  if (xyz.size() != ids.size()) {
    throw InvalidArgument(path.string() + ": write_id_ply: xyz and ids differ in length");
  }
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nproperty int id\nend_header\n",
      xyz.size());
  const std::size_t header = out.size();
  constexpr std::size_t kRecord = 3 * 4 + 3 + 4;
  out.resize(header + xyz.size() * kRecord);
  char* at = out.data() + header;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    std::memcpy(at, xyz[i].data(), 12);
    std::uint8_t rgb[3] = {128, 128, 128};
    if (ids[i] >= 0) {  // golden-ratio hue walk: neighbouring ids get distinct colours
      std::uint32_t h = static_cast<std::uint32_t>(ids[i]) * 2654435761u;
      rgb[0] = static_cast<std::uint8_t>(64 + (h & 0xBF));
      rgb[1] = static_cast<std::uint8_t>(64 + ((h >> 8) & 0xBF));
      rgb[2] = static_cast<std::uint8_t>(64 + ((h >> 16) & 0xBF));
    }
    std::memcpy(at + 12, rgb, 3);
    std::memcpy(at + 15, &ids[i], 4);
    at += kRecord;
  }
  write_file_atomic(path, std::string_view(out));
}

}  // namespace ndtkit::io
