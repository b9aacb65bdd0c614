// SPDX-License-Identifier: BSD-3-Clause
// Internal helpers for whitespace-separated numeric text files.
#pragma once

#include <charconv>
#include <string>
#include <string_view>
#include <vector>

namespace ndtkit::io::detail {

/// Parses every whitespace-separated number in `line`; returns false on a malformed token.
inline bool parse_doubles(std::string_view line, std::vector<double>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    if (i >= line.size()) break;
    double v = 0.0;
    const char* begin = line.data() + i;
    const char* end = line.data() + line.size();
    if (*begin == '+') ++begin;  // from_chars rejects a leading '+'
    const auto [ptr, ec] = std::from_chars(begin, end, v);
    if (ec != std::errc() || (ptr != end && *ptr != ' ' && *ptr != '\t' && *ptr != '\r')) {
      return false;
    }
    out.push_back(v);
    i = static_cast<std::size_t>(ptr - line.data());
  }
  return true;
}

/// Shortest text that reads back to exactly `v` (full precision).
inline void append_double(std::string& s, double v) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  s.append(buf, ptr);
}

}  // namespace ndtkit::io::detail
