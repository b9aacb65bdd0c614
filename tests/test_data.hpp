// SPDX-License-Identifier: BSD-3-Clause
// Locating the real data for tests: $NDTKIT_DATA, else ../shared/data beside the checkout.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

namespace ndtkit::test {

inline std::filesystem::path data_dir() {
  if (const char* v = std::getenv("NDTKIT_DATA"); v && std::filesystem::is_directory(v)) return v;
  if (std::filesystem::is_directory(NDTKIT_DATA_DEFAULT)) return NDTKIT_DATA_DEFAULT;
  return {};
}

/// Path of a real-data item, or skips the test when the data is absent.
#define NDTKIT_REQUIRE_DATA(var, rel)                                                    \
  const std::filesystem::path var = ::ndtkit::test::data_dir() / (rel);               \
  if (::ndtkit::test::data_dir().empty() || !std::filesystem::exists(var))            \
  GTEST_SKIP() << "real data not found (set NDTKIT_DATA): " << (rel)

/// A fresh temporary directory for one test.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() /
                 ("ndtkit_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace ndtkit::test
