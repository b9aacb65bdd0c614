// SPDX-License-Identifier: BSD-3-Clause
#include <iostream>

#include "common.hpp"

namespace ndtkit::app {

void register_config(CLI::App& app) {
  auto* cfg = app.add_subcommand("config", "configuration files");
  cfg->require_subcommand(1);
  auto* dump = cfg->add_subcommand("dump", "print the defaults (or a file's values) as YAML");
  auto path = std::make_shared<std::string>();
  dump->add_option("--config", *path, "YAML file to load over the defaults");
  dump->callback([path] {
    config::Config c;
    if (!path->empty()) c = config::load_config(*path);
    std::cout << config::dump_config(c);
  });
}

}  // namespace ndtkit::app
