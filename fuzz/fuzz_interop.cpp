// SPDX-License-Identifier: BSD-3-Clause
// The map-import readers (interop/): the first byte picks the LAS reader or Autoware's divided
// map (the input as its pointcloud_map_metadata.yaml, beside one small tile "0_0.pcd").
#include "fuzz_input.hpp"
#include "ndtkit/interop/autoware.hpp"
#include "ndtkit/interop/las.hpp"
#include "ndtkit/io/cloud_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto las = fuzz::input_path("in.las");
  static const auto dir = fuzz::input_path("autoware");
  static const bool tile = [] {
    std::filesystem::create_directories(dir);
    PointCloud c;
    c.xyz = {Vec3f(1, 2, 0), Vec3f(19, 19, 1)};
    c.intensity = {1, 2};
    io::write_pcd(dir / "0_0.pcd", c);
    return true;
  }();
  (void)tile;
  const fuzz::Split s = fuzz::split(data, size, 2);
  fuzz::refuse_or_read([&] {
    if (s.which == 0) {
      (void)interop::read_las(fuzz::write_input(las, s.data, s.size));
    } else {
      fuzz::write_input(dir / interop::kAutowareMetadata, s.data, s.size);
      (void)interop::read_autoware_tiles(dir);
    }
  });
  return 0;
}
