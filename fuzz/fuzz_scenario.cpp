// SPDX-License-Identifier: BSD-3-Clause
// The simulator's scenario YAML (sim/scenario.hpp): read and validated.
#include "fuzz_input.hpp"
#include "ndtkit/sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.yaml");
  fuzz::refuse_or_read([&] {
    const sim::Scenario s = sim::load_scenario(fuzz::write_input(in, data, size));
    s.validate();
  });
  return 0;
}
