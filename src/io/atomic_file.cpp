// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/atomic_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {
namespace {

namespace fs = std::filesystem;

std::string errno_text() { return std::strerror(errno); }

// The markers of temporary names: a file being written, a folder being filled, a folder replaced.
constexpr std::array<std::string_view, 3> kMarkers = {".ndtkit-tmp.", ".ndtkit-new.",
                                                      ".ndtkit-old."};

std::string host_name() {
  std::array<char, 256> h{};
  if (::gethostname(h.data(), h.size() - 1) != 0) return "localhost";
  return h.data();
}

std::string suffix(std::string_view marker) {
  return fmt::format("{}{}.{}", marker, static_cast<long>(::getpid()), host_name());
}

void sync_directory(const fs::path& dir) {
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

fs::path parent_of(const fs::path& path) {
  return path.has_parent_path() ? path.parent_path() : fs::path(".");
}

/// The writer's process id if `name` is a temporary name written on this host, else 0.
long temporary_owner(const std::string& name, const std::string& host) {
  for (const std::string_view marker : kMarkers) {
    const std::size_t at = name.rfind(marker);
    if (at == std::string::npos || at == 0) continue;
    const char* first = name.data() + at + marker.size();
    const char* last = name.data() + name.size();
    long pid = 0;
    const auto [end, ec] = std::from_chars(first, last, pid);
    if (ec != std::errc() || pid <= 0 || end == last || *end != '.') return 0;
    const std::string_view rest(end + 1, static_cast<std::size_t>(last - end - 1));
    const bool ours = rest == host || (rest.size() > host.size() && rest.starts_with(host) &&
                                       rest[host.size()] == '.');
    return ours ? pid : 0;
  }
  return 0;
}

}  // namespace

fs::path temporary_path(const fs::path& target, std::string_view extension) {
  return target.string() + suffix(kMarkers[0]) + std::string(extension);
}

void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  const fs::path tmp = temporary_path(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw IoError(fmt::format("{}: cannot create its temporary file {}: {}", path.string(),
                              tmp.string(), errno_text()));
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const std::string why = errno_text();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError(fmt::format("{}: write failed: {}", path.string(), why));
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw IoError(fmt::format("{}: flush failed: {}", path.string(), why));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw IoError(
        fmt::format("{}: cannot rename temporary file into place: {}", path.string(), why));
  }
  // The rename is durable once the directory entry is: best effort, the file is already whole.
  sync_directory(parent_of(path));
}

void write_file_atomic(const std::filesystem::path& path, std::string_view text) {
  write_file_atomic(path, std::span<const std::uint8_t>(
                              reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path) {
  // An ifstream opens a directory and reports a meaningless size: say what it is instead.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw IoError(fmt::format("{}: is a directory, not a file", path.string()));
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  const std::streamsize size = in.tellg();
  if (size < 0) throw IoError(fmt::format("{}: cannot determine size", path.string()));
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw IoError(fmt::format("{}: read failed", path.string()));
  }
  return bytes;
}

void replace_directory(const fs::path& dir, const std::function<void(const fs::path&)>& write) {
  const fs::path parent = parent_of(dir);
  remove_dead_temporaries(parent);
  const fs::path staging = dir.string() + suffix(kMarkers[1]);
  std::error_code ec;
  fs::remove_all(staging, ec);
  if (!fs::create_directory(staging, ec) || ec) {
    throw IoError(fmt::format("{}: cannot create its new folder {}: {}", dir.string(),
                              staging.string(), ec ? ec.message() : "it exists"));
  }
  try {
    write(staging);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
  sync_directory(staging);
  if (!fs::exists(dir)) {
    if (::rename(staging.c_str(), dir.c_str()) != 0) {
      const std::string why = errno_text();
      fs::remove_all(staging, ec);
      throw IoError(
          fmt::format("{}: cannot move its new folder into place: {}", dir.string(), why));
    }
  } else {
    // One atomic exchange: the old folder then sits under the staging name, renamed to say so.
    // A file system without the exchange (NFS): two renames, with a moment without `dir` but
    // never a mix, the old output kept under its .ndtkit-old name until the new one is in.
    const fs::path old = dir.string() + suffix(kMarkers[2]);
    fs::path doomed = staging;
    if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) == 0) {
      if (::rename(staging.c_str(), old.c_str()) == 0) doomed = old;
    } else if (errno == EINVAL || errno == ENOSYS || errno == EOPNOTSUPP) {
      if (::rename(dir.c_str(), old.c_str()) != 0 || ::rename(staging.c_str(), dir.c_str()) != 0) {
        const std::string why = errno_text();
        throw IoError(fmt::format("{}: cannot move its new folder {} into place: {}", dir.string(),
                                  staging.string(), why));
      }
      doomed = old;
    } else {
      const std::string why = errno_text();
      fs::remove_all(staging, ec);
      throw IoError(fmt::format("{}: cannot swap in its new folder: {}", dir.string(), why));
    }
    sync_directory(parent);
    fs::remove_all(doomed, ec);
  }
  sync_directory(parent);
}

std::size_t remove_dead_temporaries(const fs::path& dir) {
  const std::string host = host_name();
  std::size_t removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = temporary_owner(it->path().filename().string(), host);
    if (pid == 0 || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive, or unsure
    std::error_code rm;
    if (fs::remove_all(it->path(), rm) > 0 && !rm) ++removed;
  }
  return removed;
}

}  // namespace ndtkit::io
