// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/png.hpp"

#include <png.h>

#include <cstdio>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"

namespace ndtkit::io {

void write_png_rgb(const std::filesystem::path& png, int W, int H,
                   std::span<const std::uint8_t> img) {
  if (W <= 0 || H <= 0 || img.size() != static_cast<std::size_t>(W) * H * 3) {
    throw InvalidArgument(png.string() + ": image size does not match its pixels");
  }
  const std::filesystem::path tmp = temporary_path(png);
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw IoError(png.string() + ": cannot create");
  png_structp ps = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(ps);
  if (setjmp(png_jmpbuf(ps))) {
    png_destroy_write_struct(&ps, &info);
    std::fclose(f);
    std::filesystem::remove(tmp);
    throw IoError(png.string() + ": PNG encoding failed");
  }
  png_init_io(ps, f);
  png_set_IHDR(ps, info, W, H, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(ps, info);
  for (int r = 0; r < H; ++r) {
    png_write_row(ps, const_cast<std::uint8_t*>(img.data()) + 3 * static_cast<std::size_t>(r) * W);
  }
  png_write_end(ps, nullptr);
  png_destroy_write_struct(&ps, &info);
  if (std::fclose(f) != 0) {
    std::filesystem::remove(tmp);
    throw IoError(png.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, png, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw IoError(png.string() + ": cannot rename into place: " + ec.message());
  }
}

}  // namespace ndtkit::io
