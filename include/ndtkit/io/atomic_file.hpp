// SPDX-License-Identifier: BSD-3-Clause
// Crash-safe output: a file is written to a temporary file beside the target, synced, then
// renamed over it; a directory output is written into a new folder beside the target that then
// takes its place in one rename. Killed at any moment, the target holds the old output or the
// new one, never a mix. What a killed writer leaves beside its target (its temporaries carry the
// writer's process id and host) is removed by the next writer (remove_dead_temporaries).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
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

/// The temporary name this process writes `target` under before renaming it into place:
/// TARGET.ndtkit-tmp.PID.HOST, then `extension` (for writers that choose a format by it).
std::filesystem::path temporary_path(const std::filesystem::path& target,
                                     std::string_view extension = "");

/// Writes the directory `dir` whole or not at all: `write` fills a new, empty folder beside it,
/// which then replaces `dir` (renameat2 RENAME_EXCHANGE when `dir` exists, so there is no moment
/// without one); the old contents are removed afterwards. If `write` throws, the new folder is
/// removed and `dir` is untouched. IoError names `dir` when the swap fails.
void replace_directory(const std::filesystem::path& dir,
                       const std::function<void(const std::filesystem::path& staging)>& write);

/// Removes, in `dir`, the temporary files and folders of writers on this host that are no longer
/// running (their process id is gone); returns how many. Errors are ignored: this is tidying.
std::size_t remove_dead_temporaries(const std::filesystem::path& dir);

}  // namespace ndtkit::io
