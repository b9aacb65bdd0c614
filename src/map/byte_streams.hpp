// SPDX-License-Identifier: BSD-3-Clause
// Little-endian byte streams of the compact map encoding (cell_codec.cpp): fixed-size values,
// LEB128 varints, byte planes (a field's low bytes for every cell, then its high bytes, which
// compress far better than interleaved values) and zstd blocks. Every read is bounds-checked and
// throws FormatError naming the file.
#pragma once

#include <fmt/format.h>
#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "ndtkit/core/error.hpp"

namespace ndtkit::map {

class ByteWriter {
 public:
  template <typename T>
  void put(T v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      bytes_.push_back(static_cast<std::uint8_t>(v | 0x80));
      v >>= 7;
    }
    bytes_.push_back(static_cast<std::uint8_t>(v));
  }
  /// The low byte of field(item) for every item, then (wide) the high bytes.
  template <typename Items, typename Field>
  void planes(const Items& items, bool wide, Field field) {
    for (const auto& item : items) bytes_.push_back(static_cast<std::uint8_t>(field(item)));
    if (!wide) return;
    for (const auto& item : items) bytes_.push_back(static_cast<std::uint8_t>(field(item) >> 8));
  }
  void append(std::span<const std::uint8_t> b) { bytes_.insert(bytes_.end(), b.begin(), b.end()); }
  /// Appends `raw` compressed as one zstd frame; returns the frame's size.
  std::size_t zstd(std::span<const std::uint8_t> raw, int level) {
    const std::size_t at = bytes_.size();
    bytes_.resize(at + ZSTD_compressBound(raw.size()));
    const std::size_t n =
        ZSTD_compress(bytes_.data() + at, bytes_.size() - at, raw.data(), raw.size(), level);
    if (ZSTD_isError(n)) throw Error(std::string("zstd: ") + ZSTD_getErrorName(n));
    bytes_.resize(at + n);
    return n;
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }
  std::vector<std::uint8_t> take() && { return std::move(bytes_); }

 private:
  std::vector<std::uint8_t> bytes_;
};

class ByteReader {
 public:
  ByteReader(std::span<const std::uint8_t> in, const std::string& name) : in_(in), name_(name) {}

  [[noreturn]] void fail(const std::string& why) const {
    throw FormatError(fmt::format("{}: compact cells: {}", name_, why));
  }
  std::size_t left() const { return in_.size() - at_; }
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, in_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::uint64_t varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      need(1);
      const std::uint8_t b = in_[at_++];
      v |= static_cast<std::uint64_t>(b & 0x7F) << shift;
      if ((b & 0x80) == 0) return v;
    }
    fail("varint longer than 10 bytes");
  }
  /// Reads what ByteWriter::planes wrote: set(item, value) for every item.
  template <typename Items, typename Set>
  void planes(Items& items, bool wide, Set set) {
    const std::size_t n = items.size();
    need(wide ? 2 * n : n);
    const std::uint8_t* lo = in_.data() + at_;
    const std::uint8_t* hi = wide ? lo + n : nullptr;
    std::size_t i = 0;
    for (auto& item : items) {
      set(item,
          static_cast<std::uint32_t>(lo[i]) | (hi ? static_cast<std::uint32_t>(hi[i]) << 8 : 0u));
      ++i;
    }
    at_ += wide ? 2 * n : n;
  }
  /// The next `packed` bytes, one zstd frame that must hold exactly `raw` bytes.
  std::vector<std::uint8_t> unzstd(std::size_t packed, std::size_t raw) {
    need(packed);
    const std::uint8_t* src = in_.data() + at_;
    if (ZSTD_getFrameContentSize(src, packed) != raw) fail("block size does not match its frame");
    std::vector<std::uint8_t> out(raw);
    const std::size_t n = ZSTD_decompress(out.data(), raw, src, packed);
    if (ZSTD_isError(n) || n != raw) fail("corrupted block (zstd)");
    at_ += packed;
    return out;
  }

 private:
  void need(std::size_t n) const {
    if (n > left()) fail("cut short");
  }
  std::span<const std::uint8_t> in_;
  const std::string& name_;
  std::size_t at_ = 0;
};

}  // namespace ndtkit::map
