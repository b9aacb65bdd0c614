// SPDX-License-Identifier: BSD-3-Clause
// Written to the ROS bag format 2.0 specification (wiki.ros.org/Bags/Format/2.0): records of a
// length-prefixed header of name=value fields and a length-prefixed body. librosbag-storage reads
// bags through their index only, so the records are walked here when it refuses a bag.
#include "rosbag1_scan.hpp"

#include <fmt/format.h>

#include <cstring>
#include <fstream>
#include <map>
#include <mutex>

#include "decompress.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::io::detail {

namespace {

constexpr std::uint8_t kMessage = 0x02, kChunk = 0x05, kConnection = 0x07;

struct Record {
  std::map<std::string, std::string> fields;
  std::size_t data = 0, data_len = 0;  ///< where the body is in its buffer
  bool cut = false;                    ///< the body runs past the buffer: data_len is what is left
};

std::uint32_t u32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

/// name=value fields of `n` bytes at `p`; false when a length runs past them.
bool parse_fields(const std::uint8_t* p, std::size_t n, std::map<std::string, std::string>& out) {
  for (std::size_t at = 0; at < n;) {
    if (n - at < 4 || u32(p + at) > n - at - 4) return false;
    const std::string f(reinterpret_cast<const char*>(p + at + 4), u32(p + at));
    at += 4 + f.size();
    const auto eq = f.find('=');
    if (eq == std::string::npos) return false;
    out[f.substr(0, eq)] = f.substr(eq + 1);
  }
  return true;
}

/// The record at `at` in `b` (advancing `at`), or a sentence on what is wrong with it.
std::string next_record(const std::vector<std::uint8_t>& b, std::size_t& at, Record& r) {
  const std::size_t n = b.size();
  if (n - at < 4) return "a record header length cut short";
  const std::uint32_t h = u32(b.data() + at);
  if (h > n - at - 4 || n - at - 4 - h < 4) return "a record cut short in its header";
  r.fields.clear();
  if (!parse_fields(b.data() + at + 4, h, r.fields)) return "a record header's fields are broken";
  const std::uint32_t d = u32(b.data() + at + 4 + h);
  if (!r.fields.count("op") || r.fields["op"].size() != 1) return "a record without its op";
  r.data = at + 8 + h, r.data_len = std::min<std::size_t>(d, n - r.data), r.cut = d > n - r.data;
  at = r.data + r.data_len;
  return r.cut ? "a record cut short in its data" : "";
}

class Rosbag1Scan final : public BagReader {
 public:
  Rosbag1Scan(const std::filesystem::path& path, const std::string& why)
      : path_(path), bytes_(read_file_bytes(path)) {
    if (bytes_.size() < 13 || std::memcmp(bytes_.data(), "#ROSBAG V2.0\n", 13) != 0)
      throw FormatError(fmt::format("{}: not a ROS 1 bag (format 2.0)", path.string()));
    std::size_t at = 13;
    Record r;
    while (at < bytes_.size()) {
      const std::size_t offset = at;
      std::string bad = next_record(bytes_, at, r);
      // An uncompressed chunk cut short still holds the records before the cut.
      if (bad.empty() || (r.cut && r.fields["op"][0] == char(kChunk)))
        if (std::string inner = take(r, offset); !inner.empty()) bad = inner;
      if (!bad.empty()) {
        damage_ = fmt::format("offset {}: {}", offset, bad);
        break;
      }
    }
    if (topics_.empty())
      throw FormatError(fmt::format("{}: ROS 1 bag: {}; its records hold no connection{}",
                                    path.string(), why,
                                    damage_.empty() ? "" : " before " + damage_));
    for (std::size_t t = 0; t < topics_.size(); ++t) {
      sort_by_stamp(refs_[t]);
      topics_[t].messages = refs_[t].size();
    }
    warnings_.push_back(fmt::format("{}: read without its index ({}){}", path.string(), why,
                                    damage_.empty() ? "" : ", up to damage at " + damage_));
  }

  const std::vector<BagTopic>& topics() const override { return topics_; }
  std::vector<BagMessageRef> messages(std::size_t t) const override { return refs_.at(t); }
  std::vector<std::uint8_t> read(const BagMessageRef& ref) const override {
    const Place& p = places_.at(static_cast<std::size_t>(ref.id));
    std::lock_guard lock(mutex_);
    const std::vector<std::uint8_t>& src = p.chunk < 0 ? bytes_ : chunk(p.chunk);
    return {src.begin() + long(p.offset), src.begin() + long(p.offset + p.length)};
  }
  std::string name() const override { return path_.string(); }
  std::string kind() const override { return "ROS 1 bag"; }
  std::vector<std::string> warnings() const override { return warnings_; }

 private:
  struct Chunk {
    std::size_t data, data_len, size;
    std::string compression;
  };
  struct Place {
    long chunk;  ///< -1: in the file itself
    std::size_t offset, length;
  };

  /// A top-level record: chunks are opened and their records taken; the rest is skipped.
  std::string take(const Record& r, std::size_t offset) {
    const std::uint8_t op = static_cast<std::uint8_t>(r.fields.at("op")[0]);
    if (op == kConnection || op == kMessage) return take_inner(r, bytes_, -1);
    if (op != kChunk) return "";
    const auto c = r.fields.find("compression"), s = r.fields.find("size");
    if (c == r.fields.end() || s == r.fields.end() || s->second.size() != 4)
      return "a chunk without its compression or size";
    const std::uint32_t size = u32(reinterpret_cast<const std::uint8_t*>(s->second.data()));
    if (r.cut && c->second != "none") return "a compressed chunk cut short";
    chunks_.push_back({r.data, r.data_len, r.cut ? r.data_len : size, c->second});
    const long k = long(chunks_.size() - 1);
    try {
      const std::vector<std::uint8_t>& inner = chunk(k);
      Record m;
      for (std::size_t at = 0; at < inner.size();) {
        std::string bad = next_record(inner, at, m);
        if (bad.empty()) bad = take_inner(m, inner, k);
        if (!bad.empty()) return fmt::format("in the chunk at {}: {}", offset, bad);
      }
      if (r.cut) return fmt::format("the chunk at {} cut short", offset);
    } catch (const FormatError& e) {
      return e.what();
    }
    return "";
  }

  /// A connection or message record of buffer `b` (chunk `k`, or the file).
  std::string take_inner(const Record& r, const std::vector<std::uint8_t>& b, long k) {
    const std::uint8_t op = static_cast<std::uint8_t>(r.fields.at("op")[0]);
    const auto conn = r.fields.find("conn");
    if ((op == kConnection || op == kMessage) &&
        (conn == r.fields.end() || conn->second.size() != 4))
      return "a record without its connection";
    const std::uint32_t id = op == kConnection || op == kMessage
                                 ? u32(reinterpret_cast<const std::uint8_t*>(conn->second.data()))
                                 : 0;
    if (op == kConnection) {
      std::map<std::string, std::string> h;
      const auto topic = r.fields.find("topic");
      if (topic == r.fields.end() || !parse_fields(b.data() + r.data, r.data_len, h))
        return "a connection record is broken";
      const auto [it, added] = by_name_.emplace(topic->second, topics_.size());
      if (added) {
        topics_.push_back({topic->second, h["type"], RosEncoding::ros1, 0, true});
        refs_.emplace_back();
      }
      connections_[id] = it->second;
    } else if (op == kMessage) {
      const auto c = connections_.find(id);
      const auto t = r.fields.find("time");
      if (c == connections_.end() || t == r.fields.end() || t->second.size() != 8)
        return "a message of an unknown connection or without its time";
      const auto* tp = reinterpret_cast<const std::uint8_t*>(t->second.data());
      refs_[c->second].push_back(
          {std::int64_t{u32(tp)} * 1'000'000'000 + u32(tp + 4), 0, std::int64_t(places_.size())});
      places_.push_back({k, r.data, r.data_len});
    }
    return "";
  }

  /// Chunk k decompressed (the last one kept).
  const std::vector<std::uint8_t>& chunk(long k) const {
    if (cached_ == k) return cache_;
    const Chunk& c = chunks_.at(static_cast<std::size_t>(k));
    const std::string where = fmt::format("{}: the chunk at {}", path_.string(), c.data);
    const std::uint8_t* src = bytes_.data() + c.data;
    cache_.assign(c.size, 0);
    cached_ = -1;
    if (c.compression == "none") {
      if (c.data_len != c.size) throw FormatError(where + ": its size is not its length");
      std::memcpy(cache_.data(), src, c.size);
    } else if (c.compression == "lz4") {
      lz4_frame_decompress(src, c.data_len, cache_, where);
    } else if (c.compression == "bz2") {
      bz2_decompress(src, c.data_len, cache_, where);
    } else {
      throw FormatError(where + ": compression '" + c.compression + "'");
    }
    cached_ = k;
    return cache_;
  }

  std::filesystem::path path_;
  std::vector<std::uint8_t> bytes_;
  std::string damage_;
  std::vector<std::string> warnings_;
  std::vector<BagTopic> topics_;
  std::vector<std::vector<BagMessageRef>> refs_;
  std::map<std::string, std::size_t> by_name_;
  std::map<std::uint32_t, std::size_t> connections_;
  std::vector<Chunk> chunks_;
  std::vector<Place> places_;
  mutable std::vector<std::uint8_t> cache_;
  mutable long cached_ = -1;
  mutable std::mutex mutex_;
};

/// Record headers of a file, read where asked.
class RecordReader {
 public:
  explicit RecordReader(const std::filesystem::path& path)
      : in_(path, std::ios::binary), size_(std::filesystem::file_size(path)) {}

  /// The header fields of the record at `pos` and where its data is; a sentence when its lengths
  /// leave the file.
  std::string at(std::uint64_t pos, Record& r, std::uint32_t& data_len) {
    if (pos > size_ || size_ - pos < 8) return fmt::format("offset {}: a record past the end", pos);
    std::uint8_t len[4];
    read(pos, len, 4);
    const std::uint32_t h = u32(len);
    if (h > size_ - pos - 8) return fmt::format("offset {}: a header of {} B", pos, h);
    std::vector<std::uint8_t> head(h + 4);
    read(pos + 4, head.data(), head.size());
    r.fields.clear();
    if (!parse_fields(head.data(), h, r.fields))
      return fmt::format("offset {}: a broken record header", pos);
    data_len = u32(head.data() + h);
    if (data_len > size_ - pos - 8 - h)
      return fmt::format("offset {}: {} B of data past the end", pos, data_len);
    r.data = pos + 8 + h;
    return "";
  }

 private:
  void read(std::uint64_t pos, std::uint8_t* out, std::size_t n) {
    in_.seekg(std::streamoff(pos));
    in_.read(reinterpret_cast<char*>(out), std::streamsize(n));
  }
  std::ifstream in_;
  std::uint64_t size_;
};

std::uint64_t u64_field(const Record& r, const char* name, bool& ok) {
  const auto it = r.fields.find(name);
  if (it == r.fields.end() || it->second.size() < 4) return ok = false, 0;
  std::uint64_t v = 0;
  std::memcpy(&v, it->second.data(), std::min<std::size_t>(8, it->second.size()));
  return v;
}

}  // namespace

std::string check_rosbag1_index(const std::filesystem::path& path) {
  constexpr std::uint64_t kMaxChunk = 1ull << 30;  // librosbag's chunks are 768 KiB by default
  RecordReader f(path);
  Record r;
  std::uint32_t len = 0;
  bool ok = true;
  if (std::string bad = f.at(13, r, len); !bad.empty()) return bad;
  const std::uint64_t index = u64_field(r, "index_pos", ok);
  const std::uint64_t conns = u64_field(r, "conn_count", ok) & 0xffffffffu;
  const std::uint64_t chunks = u64_field(r, "chunk_count", ok) & 0xffffffffu;
  if (!ok) return "the bag header lacks index_pos, conn_count or chunk_count";
  std::uint64_t pos = index;
  std::vector<std::uint64_t> chunk_at;
  for (std::uint64_t k = 0; k < conns + chunks; ++k, pos = r.data + len) {
    if (std::string bad = f.at(pos, r, len); !bad.empty()) return "index: " + bad;
    if (k >= conns) chunk_at.push_back(u64_field(r, "chunk_pos", ok));
  }
  for (const std::uint64_t c : chunk_at) {
    if (std::string bad = f.at(c, r, len); !bad.empty()) return "chunk: " + bad;
    const std::uint64_t size = u64_field(r, "size", ok) & 0xffffffffu;
    if (!ok || size > kMaxChunk || size > 512 * std::uint64_t{len} + 4096)
      return fmt::format("offset {}: a chunk of {} B from {} B", c, size, len);
    // The index data records after it, one per connection in the chunk.
    for (pos = r.data + len;; pos = r.data + len) {
      Record idx;
      if (!f.at(pos, idx, len).empty() || !idx.fields.count("op") || idx.fields["op"] != "\x04")
        break;
      const std::uint64_t count = u64_field(idx, "count", ok) & 0xffffffffu;
      if (!ok || count * 12 > len)
        return fmt::format("offset {}: an index of {} entries", pos, count);
      r = idx;
    }
  }
  return "";
}

std::unique_ptr<BagReader> scan_rosbag1(const std::filesystem::path& path, const std::string& why) {
  return std::make_unique<Rosbag1Scan>(path, why);
}

}  // namespace ndtkit::io::detail
