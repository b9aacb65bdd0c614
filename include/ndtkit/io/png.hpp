// SPDX-License-Identifier: BSD-3-Clause
// RGB PNG images (libpng), written atomically: top-down views of worlds, maps and map changes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

namespace ndtkit::io {

/// Writes a width x height 8-bit RGB image (row-major, 3 bytes per pixel) to `path` through a
/// temporary file and a rename. IoError names the file on failure.
void write_png_rgb(const std::filesystem::path& path, int width, int height,
                   std::span<const std::uint8_t> rgb);

}  // namespace ndtkit::io
