// SPDX-License-Identifier: BSD-3-Clause
// Crash-safe file output: write to a temporary file beside the target, fsync, then rename.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ndtkit::io {

/// Replaces `path` atomically with `bytes`. On failure the old file (if any) is untouched and
/// IoError names the path and the system error.
void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void write_file_atomic(const std::filesystem::path& path, std::string_view text);

/// Reads a whole file; IoError names the path when it cannot be read.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);

}  // namespace ndtkit::io
