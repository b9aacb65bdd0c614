// SPDX-License-Identifier: BSD-3-Clause
// The tile index reader (map/tiles.hpp): each input is the tiles.yaml of a folder that holds
// real tiles, so an index that passes is also loaded.
#include <filesystem>

#include "fuzz_input.hpp"
#include "ndtkit/map/tiles.hpp"
#include "seed_maps.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const std::filesystem::path dir = [] {
    const auto d = fuzz::input_path("tiles");
    map::write_map_tiles(d, fuzz::small_map(), 2.0);
    return d;
  }();
  fuzz::write_input(dir / "tiles.yaml", data, size);
  fuzz::refuse_or_read([&] {
    map::MapTiles tiles(dir);
    (void)tiles.load_around({1.0, 1.0}, 3.0);
  });
  return 0;
}
