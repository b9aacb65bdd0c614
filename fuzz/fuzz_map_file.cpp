// SPDX-License-Identifier: BSD-3-Clause
// The map file reader (map/map_file.hpp): refused or read, and what is read writes back to a
// file that reads the same; a compact file written from what was read re-encodes to itself.
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "fuzz_input.hpp"
#include "ndtkit/map/map_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.ndtmap"), out = fuzz::input_path("out.ndtmap"),
                    out2 = fuzz::input_path("out2.ndtmap");
  const auto bytes = [](const auto& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  fuzz::refuse_or_read([&] {
    const map::MapFileContent m = map::read_map_file(fuzz::write_input(in, data, size));
    map::write_map_file(out, m);
    const map::MapFileContent again = map::read_map_file(out);
    if (again.cells.size() != m.cells.size() || again.info.frame != m.info.frame) std::abort();
    map::write_map_file(out2, again);
    if (bytes(out) != bytes(out2)) std::abort();  // re-encoding is the identity
    (void)map::from_map_file_content(m);
  });
  return 0;
}
