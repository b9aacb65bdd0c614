// SPDX-License-Identifier: BSD-3-Clause
#include "decompress.hpp"

#include <bzlib.h>
#include <lz4frame.h>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io::detail {

void lz4_frame_decompress(const std::uint8_t* src, std::size_t n, std::vector<std::uint8_t>& out,
                          const std::string& where) {
  LZ4F_dctx* ctx = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
    throw FormatError(where + ": lz4 context");
  std::size_t done = 0, in = 0, rc = 1;
  while (rc != 0 && in < n && done < out.size()) {
    std::size_t dst = out.size() - done, s = n - in;
    rc = LZ4F_decompress(ctx, out.data() + done, &dst, src + in, &s, nullptr);
    if (LZ4F_isError(rc)) break;
    done += dst, in += s;
  }
  LZ4F_freeDecompressionContext(ctx);
  if (LZ4F_isError(rc) || done != out.size())
    throw FormatError(where + ": lz4: " + (LZ4F_isError(rc) ? LZ4F_getErrorName(rc) : "short"));
}

void bz2_decompress(const std::uint8_t* src, std::size_t n, std::vector<std::uint8_t>& out,
                    const std::string& where) {
  if (n > 0xffffffffu || out.size() > 0xffffffffu) throw FormatError(where + ": bz2: too large");
  auto len = static_cast<unsigned int>(out.size());
  const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &len,
                                            const_cast<char*>(reinterpret_cast<const char*>(src)),
                                            static_cast<unsigned int>(n), 0, 0);
  if (rc != BZ_OK || len != out.size())
    throw FormatError(where + ": bz2: " + (rc != BZ_OK ? "damaged stream" : "short"));
}

}  // namespace ndtkit::io::detail
