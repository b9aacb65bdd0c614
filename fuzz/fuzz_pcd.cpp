// SPDX-License-Identifier: BSD-3-Clause
// The PCD reader (io/cloud_file.hpp, checks before PCL's parser).
#include "fuzz_input.hpp"
#include "ndtkit/io/cloud_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.pcd");
  fuzz::refuse_or_read([&] { (void)io::read_pcd(fuzz::write_input(in, data, size)); });
  return 0;
}
