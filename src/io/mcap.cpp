// SPDX-License-Identifier: BSD-3-Clause
// MCAP files (the published MCAP specification, version 0): no Debian package reads them, so the
// records are taken apart here. Chunks compressed with zstd or lz4 are opened with Debian's
// libzstd and liblz4, their CRCs checked with zlib's crc32. The summary section (ChunkIndex and
// MessageIndex records) is used when the file has one; otherwise, or when it does not hold up,
// the data section is scanned record by record.
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <mutex>

#include "decompress.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/io/bag.hpp"

namespace ndtkit::io {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::uint64_t kChunkShift = 40;  ///< BagMessageRef::id = chunk ordinal << 40 | offset

/// Reads the little-endian fields of one record body; out of bounds is a FormatError.
class Fields {
 public:
  Fields(const std::uint8_t* p, std::size_t n, const std::string& where)
      : p_(p), n_(n), where_(where) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string string() {
    const auto len = get<std::uint32_t>();
    need(len);
    std::string s(reinterpret_cast<const char*>(p_ + at_), len);
    at_ += len;
    return s;
  }
  void skip(std::uint64_t len) { need(len), at_ += len; }
  std::size_t at() const { return at_; }
  std::size_t left() const { return n_ - at_; }

 private:
  void need(std::uint64_t len) const {
    if (len > n_ - at_) throw FormatError(fmt::format("{}: a field runs past its record", where_));
  }
  const std::uint8_t* p_;
  std::size_t n_, at_ = 0;
  const std::string& where_;
};

/// A file mapped read-only (POSIX mmap): the index holds places in it, not its bytes.
class MappedFile {
 public:
  explicit MappedFile(const fs::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
      ::close(fd);
      throw IoError(fmt::format("{}: cannot read its size", path.string()));
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (p == MAP_FAILED) {
        ::close(fd);
        throw IoError(fmt::format("{}: cannot map it", path.string()));
      }
      data_ = static_cast<const std::uint8_t*>(p);
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<std::uint8_t*>(data_), size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

struct Chunk {
  std::uint64_t offset = 0, length = 0;  ///< the Chunk record in the file
};

/// One MCAP file: its channels, its chunks, and the messages of each channel.
class McapFile {
 public:
  explicit McapFile(fs::path path) : path_(std::move(path)), bytes_(path_) {
    if (bytes_.size() < 8 || std::memcmp(bytes_.data(), kMagic, 8) != 0)
      throw FormatError(fmt::format("{}: no MCAP magic", path_.string()));
    try {
      if (read_summary()) return;
    } catch (const FormatError& e) {
      summary_note_ = e.what();  // then the data section is scanned
    }
    schemas_.clear(), channels_.clear(), chunks_.clear();
    scanned_ = true;
    scan(8, bytes_.size(), 0);
  }

  struct Channel {
    std::string topic, type, encoding;
    std::vector<BagMessageRef> messages;
  };
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  const std::string& damage() const { return damage_; }
  bool from_summary() const { return summary_note_.empty() && !scanned_; }
  const fs::path& path() const { return path_; }

  std::vector<std::uint8_t> message(std::int64_t id) const {
    const std::uint64_t chunk = std::uint64_t(id) >> kChunkShift,
                        off = std::uint64_t(id) & ((1ull << kChunkShift) - 1);
    std::lock_guard lock(mutex_);
    const std::uint8_t* base = bytes_.data();
    std::size_t size = bytes_.size();
    if (chunk) {
      const std::vector<std::uint8_t>& records = chunk_records(chunk - 1);
      base = records.data(), size = records.size();
    }
    const std::string where = fmt::format("{}: message at {}{}", path_.string(), off,
                                          chunk ? fmt::format(" of chunk {}", chunk - 1) : "");
    if (off > size || size - off < 9) throw FormatError(where + ": beyond its records");
    std::uint64_t len;
    std::memcpy(&len, base + off + 1, 8);
    if (base[off] != 0x05 || len > size - off - 9) throw FormatError(where + ": no Message record");
    Fields f(base + off + 9, len, where);
    f.skip(2 + 4 + 8 + 8);  // channel, sequence, log and publish time
    const std::uint8_t* data = base + off + 9 + f.at();
    return {data, data + f.left()};
  }

 private:
  /// Records of [begin, end) of `buf`; chunk > 0: inside that chunk (1-based), else the file.
  void scan(std::size_t begin, std::size_t end, std::uint64_t chunk) {
    const std::uint8_t* buf = chunk ? decompressed_.data() : bytes_.data();
    std::size_t at = begin;
    while (at < end) {
      if (!chunk && end - at >= 8 && std::memcmp(buf + at, kMagic, 8) == 0) return;  // the end
      if (end - at < 9) return damaged(at, "a record cut short");
      std::uint64_t len;
      std::memcpy(&len, buf + at + 1, 8);
      if (len > end - at - 9)
        return damaged(at, fmt::format("record 0x{:02x} of {} B runs past the file", buf[at], len));
      try {
        record(buf[at], at, len, chunk);
      } catch (const FormatError& e) {
        return damaged(at, e.what());
      }
      at += 9 + len;
    }
  }

  void record(std::uint8_t op, std::size_t at, std::uint64_t len, std::uint64_t chunk) {
    const std::uint8_t* buf = chunk ? decompressed_.data() : bytes_.data();
    const std::string where = fmt::format("{}: record at {}", path_.string(), at);
    Fields f(buf + at + 9, len, where);
    if (op == 0x03) {  // Schema: id, name, encoding, data
      const auto id = f.get<std::uint16_t>();
      schemas_[id] = f.string();
    } else if (op == 0x04) {  // Channel: id, schema, topic, message encoding, metadata
      const auto id = f.get<std::uint16_t>(), schema = f.get<std::uint16_t>();
      const std::string topic = f.string(), enc = f.string();
      const auto s = schemas_.find(schema);
      auto& c = channels_[id];
      if (c.topic.empty()) c = {topic, s == schemas_.end() ? "" : s->second, enc, {}};
    } else if (op == 0x05) {  // Message: channel, sequence, log time, publish time, data
      const auto id = f.get<std::uint16_t>();
      (void)f.get<std::uint32_t>();
      const auto log_time = f.get<std::uint64_t>();
      const auto c = channels_.find(id);
      if (c == channels_.end())
        throw FormatError(where + fmt::format(": a message of unknown channel {}", id));
      c->second.messages.push_back(
          {std::int64_t(log_time), 0, std::int64_t((chunk << kChunkShift) | at)});
    } else if (op == 0x06 && !chunk) {  // Chunk
      chunks_.push_back({at, len});
      decompressed_ = chunk_records(chunks_.size() - 1);
      scan(0, decompressed_.size(), chunks_.size());
    }
  }

  /// The channels, chunks and message places from the summary section: true when the file has
  /// one (FormatError when it does not hold up).
  bool read_summary() {
    const std::size_t n = bytes_.size();
    if (n < 8 + 9 + 20 + 8 || std::memcmp(bytes_.data() + n - 8, kMagic, 8) != 0) return false;
    const std::size_t footer = n - 8 - 29;
    if (bytes_.data()[footer] != 0x02) return false;
    const std::string where = fmt::format("{}: summary", path_.string());
    Fields ft(bytes_.data() + footer + 9, 20, where);
    const auto start = ft.get<std::uint64_t>();
    if (start == 0) return false;
    if (start < 8 || start > footer) throw FormatError(where + ": starts outside the file");
    for (std::size_t at = start; at < footer;) {
      std::uint64_t len;
      std::memcpy(&len, bytes_.data() + at + 1, 8);
      if (footer - at < 9 || len > footer - at - 9)
        throw FormatError(where + fmt::format(": record at {} runs past it", at));
      const std::uint8_t op = bytes_.data()[at];
      if (op == 0x03 || op == 0x04) record(op, at, len, 0);
      if (op == 0x08) chunk_index(at, len);
      at += 9 + len;
    }
    if (chunks_.empty()) return false;  // messages outside chunks are found only by scanning
    for (auto& [id, c] : channels_) sort_by_stamp(c.messages);
    return true;
  }

  /// A ChunkIndex: the chunk, and its MessageIndex records (message log times and offsets).
  void chunk_index(std::size_t at, std::uint64_t len) {
    const std::string where = fmt::format("{}: chunk index at {}", path_.string(), at);
    Fields f(bytes_.data() + at + 9, len, where);
    f.skip(16);  // message start and end time
    const auto offset = f.get<std::uint64_t>(), length = f.get<std::uint64_t>();
    if (offset < 8 || length < 9 || offset > bytes_.size() || length > bytes_.size() - offset ||
        bytes_.data()[offset] != 0x06)
      throw FormatError(where + ": no chunk there");
    chunks_.push_back({offset, length - 9});
    const std::uint64_t ordinal = chunks_.size();
    const auto map_bytes = f.get<std::uint32_t>();
    for (std::size_t end = f.at() + map_bytes; f.at() < end;) {
      const auto channel = f.get<std::uint16_t>();
      const auto mi = f.get<std::uint64_t>();
      if (mi > bytes_.size() || bytes_.size() - mi < 9 + 6 || bytes_.data()[mi] != 0x07)
        throw FormatError(where + fmt::format(": no message index at {}", mi));
      std::uint64_t mlen;
      std::memcpy(&mlen, bytes_.data() + mi + 1, 8);
      if (mlen > bytes_.size() - mi - 9)
        throw FormatError(where + ": a message index runs past the file");
      Fields m(bytes_.data() + mi + 9, mlen, where);
      if (m.get<std::uint16_t>() != channel)
        throw FormatError(where + ": a message index of another channel");
      const auto c = channels_.find(channel);
      if (c == channels_.end())
        throw FormatError(where + fmt::format(": unknown channel {}", channel));
      const auto entries = m.get<std::uint32_t>() / 16;
      for (std::uint32_t k = 0; k < entries; ++k) {
        const auto t = m.get<std::uint64_t>(), off = m.get<std::uint64_t>();
        if (off >= (1ull << kChunkShift))
          throw FormatError(where + ": a message offset beyond any chunk");
        c->second.messages.push_back(
            {std::int64_t(t), 0, std::int64_t((ordinal << kChunkShift) | off)});
      }
    }
  }

  void damaged(std::size_t at, const std::string& what) {
    if (damage_.empty()) damage_ = fmt::format("offset {}: {}", at, what);
  }

  /// The records of chunk k, decompressed and checked (cached: one chunk at a time).
  const std::vector<std::uint8_t>& chunk_records(std::size_t k) const {
    if (cached_ == k) return cache_;
    const Chunk& c = chunks_.at(k);
    if (c.offset + 9 + c.length > bytes_.size())
      throw FormatError(fmt::format("{}: chunk {} beyond the file", path_.string(), k));
    const std::string where = fmt::format("{}: chunk at {}", path_.string(), c.offset);
    Fields f(bytes_.data() + c.offset + 9, c.length, where);
    f.skip(16);  // message start and end time
    const auto size = f.get<std::uint64_t>();
    const auto crc = f.get<std::uint32_t>();
    const std::string compression = f.string();
    const auto n = f.get<std::uint64_t>();
    if (n > f.left()) throw FormatError(where + ": its records run past it");
    const std::uint8_t* src = bytes_.data() + c.offset + 9 + f.at();
    if (size > (1ull << kChunkShift) || size > 64 * n + (1u << 20))  // no ratio beyond 64
      throw FormatError(where + fmt::format(": {} B uncompressed from {} B", size, n));
    cache_.assign(size, 0);
    if (compression.empty()) {
      if (n != size) throw FormatError(where + ": sizes differ");
      std::memcpy(cache_.data(), src, size);
    } else if (compression == "zstd") {
      const std::size_t got = ZSTD_decompress(cache_.data(), size, src, n);
      if (ZSTD_isError(got) || got != size)
        throw FormatError(where +
                          ": zstd: " + (ZSTD_isError(got) ? ZSTD_getErrorName(got) : "short"));
    } else if (compression == "lz4") {
      detail::lz4_frame_decompress(src, n, cache_, where);
    } else {
      throw FormatError(where + ": compression '" + compression + "'");
    }
    if (crc && crc32(0, cache_.data(), uInt(cache_.size())) != crc)
      throw FormatError(where + ": CRC mismatch");
    cached_ = k;
    return cache_;
  }

  fs::path path_;
  MappedFile bytes_;
  std::string summary_note_;  ///< why the summary was not used, when it was not
  bool scanned_ = false;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::vector<Chunk> chunks_;
  std::vector<std::uint8_t> decompressed_;
  std::string damage_;
  mutable std::vector<std::uint8_t> cache_;
  mutable std::size_t cached_ = SIZE_MAX;
  mutable std::mutex mutex_;
};

/// One recording in one or several MCAP files (a split rosbag2 recording), topics merged by name.
class McapBag final : public BagReader {
 public:
  McapBag(std::string name, const std::vector<fs::path>& files) : name_(std::move(name)) {
    std::map<std::string, std::size_t> by_name;
    for (std::uint32_t k = 0; k < files.size(); ++k) {
      files_.push_back(std::make_unique<McapFile>(files[k]));
      for (const auto& [id, c] : files_.back()->channels()) {
        auto [it, fresh] = by_name.emplace(c.topic, topics_.size());
        if (fresh) {
          const bool ros1 = c.encoding == "ros1";
          topics_.push_back({c.topic, c.type, ros1 ? RosEncoding::ros1 : RosEncoding::cdr, 0,
                             ros1 || c.encoding == "cdr"});
          refs_.emplace_back();
        }
        for (BagMessageRef r : c.messages) r.file = k, refs_[it->second].push_back(r);
      }
    }
    for (std::size_t t = 0; t < topics_.size(); ++t) {
      sort_by_stamp(refs_[t]);
      topics_[t].messages = refs_[t].size();
    }
  }
  const std::vector<BagTopic>& topics() const override { return topics_; }
  std::vector<BagMessageRef> messages(std::size_t t) const override { return refs_.at(t); }
  std::vector<std::uint8_t> read(const BagMessageRef& m) const override {
    return files_.at(m.file)->message(m.id);
  }
  std::string name() const override { return name_; }
  std::string kind() const override {
    const bool summary =
        std::all_of(files_.begin(), files_.end(), [](const auto& f) { return f->from_summary(); });
    return fmt::format("MCAP, {} file(s), indexed from {}", files_.size(),
                       summary ? "the summary" : "the records");
  }
  std::vector<std::string> warnings() const override {
    std::vector<std::string> w;
    for (const auto& f : files_)
      if (!f->damage().empty())
        w.push_back(fmt::format("{}: read up to damage at {}", f->path().string(), f->damage()));
    return w;
  }

 private:
  std::string name_;
  std::vector<std::unique_ptr<McapFile>> files_;
  std::vector<BagTopic> topics_;
  std::vector<std::vector<BagMessageRef>> refs_;
};

}  // namespace

std::unique_ptr<BagReader> open_mcap(const std::vector<fs::path>& files, const std::string& name) {
  if (files.empty()) throw FormatError(fmt::format("{}: no MCAP files", name));
  return std::make_unique<McapBag>(name, files);
}

}  // namespace ndtkit::io
