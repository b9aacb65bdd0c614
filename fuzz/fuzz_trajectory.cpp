// SPDX-License-Identifier: BSD-3-Clause
// The trajectory readers (io/trajectory.hpp): the first byte picks TUM or KITTI.
#include "fuzz_input.hpp"
#include "ndtkit/io/trajectory.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.txt");
  const fuzz::Split s = fuzz::split(data, size, 2);
  const auto& path = fuzz::write_input(in, s.data, s.size);
  fuzz::refuse_or_read([&] {
    if (s.which == 0) {
      (void)io::read_tum(path);
    } else {
      (void)io::read_kitti_trajectory(path);
    }
  });
  return 0;
}
