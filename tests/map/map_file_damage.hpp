// SPDX-License-Identifier: BSD-3-Clause
// Damaged map files for the map file tests: bytes in and out, and the property that every
// flipped byte, every cut and a trailing byte is refused with a FormatError naming the file.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "ndtkit/core/error.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::test {

inline std::vector<char> io_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

inline void write_bytes(const std::filesystem::path& p, const std::vector<char>& b) {
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(b.data(), static_cast<std::streamsize>(b.size()));
}

/// The map file at `path`, rewritten with each byte at `positions` flipped by each of `masks`,
/// cut there, and with one byte appended: every one is refused naming the file.
inline void expect_every_damage_refused(const std::filesystem::path& path,
                                        const std::vector<std::size_t>& positions,
                                        const std::vector<unsigned char>& masks) {
  const std::vector<char> bytes = io_bytes(path);
  const auto refused = [&](const std::vector<char>& b) {
    write_bytes(path, b);
    try {
      map::read_map_file(path);
    } catch (const FormatError& e) {
      return std::string(e.what()).find(path.string()) != std::string::npos;
    }
    return false;
  };
  for (const std::size_t i : positions) {
    for (const unsigned char mask : masks) {
      auto b = bytes;
      b[i] = static_cast<char>(b[i] ^ mask);
      EXPECT_TRUE(refused(b)) << "byte " << i << " ^ " << int(mask);
    }
    EXPECT_TRUE(refused(std::vector<char>(bytes.begin(), bytes.begin() + i))) << "length " << i;
  }
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_TRUE(refused(longer));
  write_bytes(path, bytes);
}

}  // namespace ndtkit::test
