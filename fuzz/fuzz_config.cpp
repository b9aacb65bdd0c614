// SPDX-License-Identifier: BSD-3-Clause
// The configuration YAML (config/config.hpp): applied over the defaults, then validated as the
// commands do; what passes dumps to YAML that reads back.
#include "fuzz_input.hpp"
#include "ndtkit/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  fuzz::refuse_or_read([&] {
    config::Config cfg;
    config::apply_yaml(std::string(reinterpret_cast<const char*>(data), size), cfg, "fuzz");
    cfg.validate();
    config::Config again;
    config::apply_yaml(config::dump_config(cfg), again, "dump");
  });
  return 0;
}
