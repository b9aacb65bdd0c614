// SPDX-License-Identifier: BSD-3-Clause
// What every fuzz target shares: the readers take paths, so each input is written to one file of
// this process and read from there; ndtkit's typed errors (core/error.hpp) are the expected way
// to refuse an input, anything else (a signal, a sanitizer report, another exception, a hang)
// is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "ndtkit/core/error.hpp"

namespace ndtkit::fuzz {

/// A file for this process's inputs, in the temporary folder, named `name` (its extension is
/// what the reader sees).
inline std::filesystem::path input_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("ndtkit_fuzz_" + std::to_string(::getpid()) + "_" + name);
}

/// Writes `size` bytes of `data` to `path` (replacing it) and returns the path.
inline const std::filesystem::path& write_input(const std::filesystem::path& path,
                                                const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

/// Runs `read`; an ndtkit::Error is a refusal, which is fine.
template <typename F>
void refuse_or_read(F&& read) {
  try {
    read();
  } catch (const ndtkit::Error&) {
  }
}

/// The first byte of an input chooses among `n` readers; the rest is the file.
struct Split {
  unsigned which = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};
inline Split split(const std::uint8_t* data, std::size_t size, unsigned n) {
  if (size == 0) return {0, data, 0};
  return {static_cast<unsigned>(data[0] % n), data + 1, size - 1};
}

}  // namespace ndtkit::fuzz
