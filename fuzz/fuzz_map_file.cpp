// SPDX-License-Identifier: BSD-3-Clause
// The map file reader (map/map_file.hpp): refused or read, and what is read writes back to a
// file that reads the same.
#include <cstdlib>

#include "fuzz_input.hpp"
#include "ndtkit/map/map_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.ndtmap"), out = fuzz::input_path("out.ndtmap");
  fuzz::refuse_or_read([&] {
    const map::MapFileContent m = map::read_map_file(fuzz::write_input(in, data, size));
    map::write_map_file(out, m);
    const map::MapFileContent again = map::read_map_file(out);
    if (again.cells.size() != m.cells.size() || again.info.frame != m.info.frame) std::abort();
    (void)map::from_map_file_content(m);
  });
  return 0;
}
