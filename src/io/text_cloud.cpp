// SPDX-License-Identifier: BSD-3-Clause
// Text point clouds (.xyz, .csv): a small column format with no Debian reader of its own.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/cloud_file.hpp"

namespace ndtkit::io {

namespace {

/// The tokens of a line, split at blanks, commas and semicolons.
std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  const auto sep = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == ',' || c == ';';
  };
  while (i < line.size()) {
    while (i < line.size() && sep(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !sep(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

bool number(std::string_view t, double& v) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  return ec == std::errc() && ptr == t.data() + t.size();
}

/// Column of each channel (-1 = absent): x y z intensity time label ring.
struct Columns {
  int x = 0, y = 1, z = 2, intensity = 3, time = -1, label = -1, ring = -1;
  std::size_t needed = 3;  ///< a row must hold this many values
};

Columns from_names(const std::vector<std::string_view>& names, CloudReadReport& rep) {
  Columns c{-1, -1, -1, -1, -1, -1, -1, 0};
  for (std::size_t k = 0; k < names.size(); ++k) {
    std::string n(names[k]);
    std::transform(n.begin(), n.end(), n.begin(),
                   [](unsigned char ch) { return std::tolower(ch); });
    int* slot = n == "x"                                                ? &c.x
                : n == "y"                                              ? &c.y
                : n == "z"                                              ? &c.z
                : (n == "intensity" || n == "i" || n == "reflectivity") ? &c.intensity
                : (n == "time" || n == "t" || n == "timestamp")         ? &c.time
                : n == "label"                                          ? &c.label
                : n == "ring"                                           ? &c.ring
                                                                        : nullptr;
    if (slot && *slot < 0)
      *slot = static_cast<int>(k);
    else
      rep.ignored_fields.push_back(n);
  }
  for (int col : {c.x, c.y, c.z, c.intensity, c.time, c.label, c.ring})
    c.needed = std::max<std::size_t>(c.needed, static_cast<std::size_t>(col + 1));
  return c;
}

}  // namespace

PointCloud read_text_cloud(const std::filesystem::path& path, CloudReadReport* report) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  CloudReadReport rep;
  PointCloud out;
  std::optional<Columns> cols;
  std::string line;
  std::vector<double> v;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    const std::vector<std::string_view> t = tokens(line);
    if (t.empty() || t[0].starts_with("#") || t[0].starts_with("//")) continue;
    v.assign(t.size(), 0.0);
    bool numeric = true;
    for (std::size_t k = 0; k < t.size() && numeric; ++k) numeric = number(t[k], v[k]);
    if (!cols && !numeric) {
      cols = from_names(t, rep);
      if (cols->x < 0 || cols->y < 0 || cols->z < 0)
        throw FormatError(
            fmt::format("{}:{}: the column names hold no x, y and z", path.string(), no));
      continue;
    }
    if (!cols)
      cols =
          t.size() > 3 ? Columns{0, 1, 2, 3, -1, -1, -1, 4} : Columns{0, 1, 2, -1, -1, -1, -1, 3};
    if (!numeric || t.size() < cols->needed)
      throw FormatError(fmt::format("{}:{}: a row of {} numbers is needed: '{}'", path.string(), no,
                                    cols->needed, line.substr(0, 80)));
    ++rep.points_read;
    const auto at = [&](int col) { return float(v[static_cast<std::size_t>(col)]); };
    const Vec3f p(at(cols->x), at(cols->y), at(cols->z));
    if (!p.allFinite()) {
      ++rep.dropped_non_finite;
      continue;
    }
    const auto id = [&](int col, double max, std::size_t& invalid) {
      const double x = v[static_cast<std::size_t>(col)];
      if (x >= 0 && x <= max && x == std::floor(x)) return x;
      ++invalid;
      return 0.0;
    };
    out.xyz.push_back(p);
    const float i = cols->intensity >= 0 ? at(cols->intensity) : 0.0f;
    out.intensity.push_back(std::isfinite(i) ? i : 0.0f);
    if (cols->time >= 0) out.time.push_back(at(cols->time));
    if (cols->label >= 0)
      out.label.push_back(std::uint32_t(id(cols->label, 4294967295.0, rep.invalid_labels)));
    if (cols->ring >= 0)
      out.ring.push_back(std::uint16_t(id(cols->ring, 65535.0, rep.invalid_rings)));
  }
  if (in.bad()) throw IoError(fmt::format("{}: read error", path.string()));
  if (report) *report = rep;
  return out;
}

}  // namespace ndtkit::io
