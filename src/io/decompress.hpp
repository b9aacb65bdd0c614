// SPDX-License-Identifier: BSD-3-Clause
// Decompressing the chunks of recordings into buffers of their stated size: LZ4 frames (Debian's
// liblz4) and bzip2 streams (Debian's libbz2). Internal to ndtkit_io.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ndtkit::io::detail {

/// Fills `out` (sized to the uncompressed length) from `n` bytes at `src`; FormatError naming
/// `where` when the data is damaged or holds another length.
void lz4_frame_decompress(const std::uint8_t* src, std::size_t n, std::vector<std::uint8_t>& out,
                          const std::string& where);
void bz2_decompress(const std::uint8_t* src, std::size_t n, std::vector<std::uint8_t>& out,
                    const std::string& where);

}  // namespace ndtkit::io::detail
