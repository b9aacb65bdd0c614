// SPDX-License-Identifier: BSD-3-Clause
// Locating the real data for tests: $NDTKIT_DATA, else ../shared/data beside the checkout.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include "ndtkit/core/error.hpp"

namespace ndtkit::test {

inline std::filesystem::path data_dir() {
  if (const char* v = std::getenv("NDTKIT_DATA"); v && std::filesystem::is_directory(v)) return v;
  if (std::filesystem::is_directory(NDTKIT_DATA_DEFAULT)) return NDTKIT_DATA_DEFAULT;
  return {};
}

/// Path of a real-data item, or skips the test when the data is absent.
#define NDTKIT_REQUIRE_DATA(var, rel)                                      \
  const std::filesystem::path var = ::ndtkit::test::data_dir() / (rel);    \
  if (::ndtkit::test::data_dir().empty() || !std::filesystem::exists(var)) \
  GTEST_SKIP() << "real data not found (set NDTKIT_DATA): " << (rel)

/// The message of the ndtkit::Error `fn` throws, or "" when it throws none.
template <typename Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const ndtkit::Error& e) {
    return e.what();
  }
  return "";
}

/// A fresh temporary directory for one test, removed with everything in it when the object goes
/// out of scope (also when an assertion returns early), so test runs leave nothing in /tmp.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("ndtkit_test_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;  // a destructor must not throw; a leftover directory is harmless
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  operator const std::filesystem::path&() const { return path_; }  // NOLINT: used as a path
  std::filesystem::path operator/(const std::filesystem::path& rel) const { return path_ / rel; }

 private:
  std::filesystem::path path_;
};

}  // namespace ndtkit::test
