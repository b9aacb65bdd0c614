// SPDX-License-Identifier: BSD-3-Clause
// The GNSS and IMU readers (io/side_files.hpp): the first byte picks one; what is read is
// used as a drive uses it (fixes interpolated, the gyro integrated).
#include <cmath>
#include <cstdlib>

#include "fuzz_input.hpp"
#include "ndtkit/io/side_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.txt");
  const fuzz::Split s = fuzz::split(data, size, 2);
  const auto& path = fuzz::write_input(in, s.data, s.size);
  fuzz::refuse_or_read([&] {
    if (s.which == 0) {
      const auto fixes = io::read_gnss(path);
      if (!fixes.empty()) {
        const auto f = io::interpolate_fix(fixes, fixes.front().t + 0.05, 1.0);
        if (f && !f->position.allFinite()) std::abort();
      }
    } else {
      const auto imu = io::read_imu(path);
      if (!imu.empty() && !io::integrate_gyro(imu, imu.front().t, imu.back().t).allFinite())
        std::abort();
    }
  });
  return 0;
}
