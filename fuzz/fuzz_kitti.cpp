// SPDX-License-Identifier: BSD-3-Clause
// The KITTI readers (io/kitti.hpp): the first byte picks scan, labels, poses, times or calib.
#include "fuzz_input.hpp"
#include "ndtkit/io/kitti.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.kitti");
  const fuzz::Split s = fuzz::split(data, size, 5);
  const auto& path = fuzz::write_input(in, s.data, s.size);
  fuzz::refuse_or_read([&] {
    switch (s.which) {
      case 0:
        (void)io::read_kitti_bin(path);
        break;
      case 1:
        (void)io::read_labels(path);
        break;
      case 2:
        (void)io::read_kitti_poses(path);
        break;
      case 3:
        (void)io::read_kitti_times(path);
        break;
      default:
        (void)io::read_kitti_calib_tr(path);
        break;
    }
  });
  return 0;
}
