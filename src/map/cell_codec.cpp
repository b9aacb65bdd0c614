// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/cell_codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "byte_streams.hpp"
#include "cell_quantiser.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::map {
namespace {

/// Blocks are compressed with zstd; a block's raw size is bounded by this many bytes per cell.
constexpr std::size_t kMaxRawBytesPerCell = 64;
constexpr std::size_t kBlockHeadBytes = 20;  // i32 x0 y0 z0, u32 ny nz

/// Extent of a block's voxel keys (bounding box).
struct KeyBox {
  std::array<std::int32_t, 3> lo{};
  std::uint64_t ny = 1, nz = 1;
};

KeyBox key_box(std::span<const CellCodes> cells) {
  KeyBox b;
  std::array<std::int32_t, 3> hi{};
  b.lo = hi = cells.front().key;
  for (const CellCodes& c : cells) {
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = std::min(b.lo[k], c.key[k]);
      hi[k] = std::max(hi[k], c.key[k]);
    }
  }
  b.ny = static_cast<std::uint64_t>(hi[1] - b.lo[1]) + 1;
  b.nz = static_cast<std::uint64_t>(hi[2] - b.lo[2]) + 1;
  return b;
}

void encode_block(std::span<const CellCodes> cells, const MapEncoding& enc, bool labels, bool bf16,
                  ByteWriter& w) {
  const KeyBox box = key_box(cells);
  for (int k = 0; k < 3; ++k) w.put(box.lo[k]);
  w.put(static_cast<std::uint32_t>(box.ny));
  w.put(static_cast<std::uint32_t>(box.nz));
  std::uint64_t last = 0;  // keys sorted by (x, y, z): their linear index never decreases
  for (const CellCodes& c : cells) {
    const std::uint64_t at = (static_cast<std::uint64_t>(c.key[0] - box.lo[0]) * box.ny +
                              static_cast<std::uint64_t>(c.key[1] - box.lo[1])) *
                                 box.nz +
                             static_cast<std::uint64_t>(c.key[2] - box.lo[2]);
    w.varint(at - last);
    last = at;
  }
  const bool wide_mean = enc.mean_levels > 256, wide_rot = enc.rotation_levels > 256;
  for (int k = 0; k < 3; ++k)
    w.planes(cells, wide_mean, [k](const CellCodes& c) { return c.offset[k]; });
  w.planes(cells, true, [](const CellCodes& c) { return c.eigen[2]; });
  w.planes(cells, true, [](const CellCodes& c) { return c.eigen[2] - c.eigen[1]; });
  w.planes(cells, true, [](const CellCodes& c) { return c.eigen[1] - c.eigen[0]; });
  w.planes(cells, false, [](const CellCodes& c) { return c.rot_index; });
  for (int k = 0; k < 3; ++k)
    w.planes(cells, wide_rot, [k](const CellCodes& c) { return c.rot[k]; });
  for (const CellCodes& c : cells) {
    if (c.rot_index == kRawCovariance) {
      for (float v : c.raw) w.put(v);
    }
  }
  for (const CellCodes& c : cells) w.varint(c.count);
  w.planes(cells, bf16, [](const CellCodes& c) { return c.intensity; });
  if (labels) {
    for (int k = 0; k < 4; ++k) {
      w.planes(cells, false, [k](const CellCodes& c) { return (c.label >> (8 * k)) & 0xFFu; });
    }
  }
}

/// The voxel keys of one block, back from their delta-coded linear indices.
void decode_keys(ByteReader& r, std::span<CellCodes> cells) {
  std::array<std::int32_t, 3> lo{};
  for (int k = 0; k < 3; ++k) lo[k] = r.get<std::int32_t>();
  const std::uint64_t ny = r.get<std::uint32_t>(), nz = r.get<std::uint32_t>();
  if (ny == 0 || nz == 0 || ny > kMaxKeyExtent || nz > kMaxKeyExtent) r.fail("bad voxel extent");
  std::uint64_t at = 0;
  for (CellCodes& c : cells) {
    const std::uint64_t d = r.varint();
    if (d > kMaxKeyExtent * ny * nz - at) r.fail("voxel index out of range");
    at += d;
    const std::uint64_t z = at % nz, y = (at / nz) % ny, x = at / (nz * ny);
    if (x >= kMaxKeyExtent) r.fail("voxel index out of range");
    const std::int64_t key[3] = {lo[0] + static_cast<std::int64_t>(x),
                                 lo[1] + static_cast<std::int64_t>(y),
                                 lo[2] + static_cast<std::int64_t>(z)};
    for (int k = 0; k < 3; ++k) {
      if (std::abs(key[k]) > kMaxKey) r.fail("voxel index out of range");
      c.key[k] = static_cast<std::int32_t>(key[k]);
    }
  }
}

void decode_block(ByteReader& r, const MapEncoding& enc, bool labels, bool bf16,
                  std::span<CellCodes> cells) {
  decode_keys(r, cells);
  const bool wide_mean = enc.mean_levels > 256, wide_rot = enc.rotation_levels > 256;
  for (int k = 0; k < 3; ++k) {
    r.planes(cells, wide_mean, [k](CellCodes& c, std::uint32_t v) { c.offset[k] = v; });
  }
  r.planes(cells, true, [](CellCodes& c, std::uint32_t v) { c.eigen[2] = v; });
  r.planes(cells, true, [](CellCodes& c, std::uint32_t v) { c.eigen[1] = c.eigen[2] - v; });
  r.planes(cells, true, [](CellCodes& c, std::uint32_t v) { c.eigen[0] = c.eigen[1] - v; });
  r.planes(cells, false, [](CellCodes& c, std::uint32_t v) { c.rot_index = v; });
  for (int k = 0; k < 3; ++k) {
    r.planes(cells, wide_rot, [k](CellCodes& c, std::uint32_t v) { c.rot[k] = v; });
  }
  for (CellCodes& c : cells) {
    if (c.rot_index == kRawCovariance) {
      for (float& v : c.raw) v = r.get<float>();
    }
  }
  for (CellCodes& c : cells) {
    const std::uint64_t n = r.varint();
    if (n > 0xFFFFFFFFu) r.fail("point count out of range");
    c.count = static_cast<std::uint32_t>(n);
  }
  r.planes(cells, bf16, [](CellCodes& c, std::uint32_t v) { c.intensity = v; });
  if (labels) {
    for (int k = 0; k < 4; ++k) {
      r.planes(cells, false, [k](CellCodes& c, std::uint32_t v) { c.label |= v << (8 * k); });
    }
  }
}

}  // namespace

const char* to_string(MapEncodingKind k) { return k == MapEncodingKind::raw ? "raw" : "compact"; }

MapEncodingKind map_encoding_kind_from_string(const std::string& s) {
  if (s == "raw") return MapEncodingKind::raw;
  if (s == "compact") return MapEncodingKind::compact;
  throw ConfigError("encoding: must be raw or compact, got '" + s + "'");
}

void MapEncoding::validate() const {
  const auto check = [](bool ok, const char* what, double v) {
    if (!ok) throw ConfigError(fmt::format("{}: out of range, got {}", what, v));
  };
  check(mean_levels >= 2 && mean_levels <= 65535, "mean_levels", mean_levels);
  check(std::has_single_bit(eigen_steps_per_octave) && eigen_steps_per_octave <= 256,
        "eigen_steps_per_octave (a power of two up to 256)", eigen_steps_per_octave);
  check(rotation_levels >= 16 && rotation_levels <= 65535, "rotation_levels", rotation_levels);
  check(cells_per_block >= 1 && cells_per_block <= (1u << 24), "cells_per_block", cells_per_block);
  check(zstd_level >= 1 && zstd_level <= 22, "zstd_level", zstd_level);
}

double MapEncoding::mean_tolerance_m(double cell_size_m) const {
  return 0.5 * cell_size_m / mean_levels;
}
double MapEncoding::eigen_tolerance() const {
  return std::exp2(0.5 / eigen_steps_per_octave) - 1.0;
}
double MapEncoding::rotation_tolerance() const {
  return std::sqrt(1.0 - kQuaternionDropAt * kQuaternionDropAt) / (rotation_levels - 1);
}

std::vector<std::uint8_t> encode_cells(std::span<const StoredCell> cells, const MapFileInfo& info) {
  const MapEncoding& enc = info.encoding;
  enc.validate();
  const IntensityCode intensity = choose_intensity_code(cells);
  const CellQuantiser q(info, intensity);
  std::vector<CellCodes> codes(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) codes[i] = q.encode(cells[i]);
  std::sort(codes.begin(), codes.end());
  const bool labels = info.type == MapType::ea_ndt, bf16 = intensity.bf16;
  ByteWriter out;
  out.put(static_cast<std::uint32_t>(bf16));
  out.put(intensity.exponent);
  const std::size_t blocks = (codes.size() + enc.cells_per_block - 1) / enc.cells_per_block;
  out.put(static_cast<std::uint32_t>(blocks));
  ByteWriter packed;
  for (std::size_t b = 0; b < blocks; ++b) {
    const std::size_t from = b * enc.cells_per_block;
    const std::size_t n = std::min<std::size_t>(enc.cells_per_block, codes.size() - from);
    ByteWriter raw;
    encode_block(std::span(codes).subspan(from, n), enc, labels, bf16, raw);
    const std::size_t packed_bytes = packed.zstd(raw.bytes(), enc.zstd_level);
    out.put(static_cast<std::uint32_t>(n));
    out.put(static_cast<std::uint32_t>(raw.bytes().size()));
    out.put(static_cast<std::uint32_t>(packed_bytes));
  }
  out.append(packed.bytes());
  return std::move(out).take();
}

std::vector<StoredCell> decode_cells(std::span<const std::uint8_t> payload, const MapFileInfo& info,
                                     const std::string& name) {
  ByteReader head(payload, name);
  const std::uint32_t mode = head.get<std::uint32_t>();
  if (mode > 1) head.fail(fmt::format("unknown intensity code {}", mode));
  const std::int32_t exponent = head.get<std::int32_t>();
  const CellQuantiser q(info, {mode == 1, exponent});
  const std::uint32_t blocks = head.get<std::uint32_t>();
  if (blocks > info.cells || (info.cells > 0 && blocks == 0)) head.fail("bad block count");
  std::vector<std::array<std::uint32_t, 3>> table(blocks);
  std::uint64_t total = 0, packed_total = 0;
  for (auto& t : table) {
    for (auto& v : t) v = head.get<std::uint32_t>();
    total += t[0];
    packed_total += t[2];
    if (t[0] == 0 || t[1] > kBlockHeadBytes + t[0] * kMaxRawBytesPerCell) head.fail("bad block");
  }
  if (total != info.cells) head.fail("block cell counts do not add up to the header's");
  if (packed_total != head.left()) head.fail("block sizes do not match the payload");
  std::vector<StoredCell> cells(info.cells);
  std::vector<CellCodes> codes;
  std::size_t at = 0;
  const bool labels = info.type == MapType::ea_ndt;
  for (const auto& [n, raw_bytes, packed_bytes] : table) {
    const std::vector<std::uint8_t> raw = head.unzstd(packed_bytes, raw_bytes);
    ByteReader r(raw, name);
    codes.assign(n, CellCodes{});
    decode_block(r, info.encoding, labels, mode == 1, codes);
    if (r.left() != 0) r.fail("trailing bytes in a block");
    for (const CellCodes& c : codes) cells[at++] = q.decode(c, name);
  }
  return cells;
}

std::vector<StoredCell> quantised_cells(std::span<const StoredCell> cells,
                                        const MapFileInfo& info) {
  info.encoding.validate();
  const CellQuantiser q(info, choose_intensity_code(cells));
  std::vector<StoredCell> out;
  out.reserve(cells.size());
  for (const StoredCell& c : cells) out.push_back(q.decode(q.encode(c), "quantised cells"));
  return out;
}

}  // namespace ndtkit::map
