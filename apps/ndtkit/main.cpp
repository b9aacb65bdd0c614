// SPDX-License-Identifier: BSD-3-Clause
// ndtkit: command-line front end. Errors from the library surface here as one clear line.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "common.hpp"
#include "ndtkit/core/allocator.hpp"
#include "ndtkit/core/error.hpp"

int main(int argc, char** argv) {
  ndtkit::retain_freed_memory();
  // The program's one logger, on stderr so that --json output on stdout stays clean.
  spdlog::set_default_logger(spdlog::stderr_color_mt("ndtkit"));
  spdlog::set_pattern("[%H:%M:%S.%e] %^%l%$ %v");
  CLI::App app{"ndtkit: NDT maps, registration and HD-map positioning"};
  app.require_subcommand(1);
  ndtkit::app::register_config(app);
  ndtkit::app::register_map(app);
  ndtkit::app::register_register(app);
  ndtkit::app::register_demo(app);
  ndtkit::app::register_sim(app);
  ndtkit::app::register_eval(app);
  ndtkit::app::register_localize(app);
  ndtkit::app::register_experiment(app);
  ndtkit::app::register_georef(app);
  ndtkit::app::register_drive(app);
  ndtkit::app::register_view(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const ndtkit::Error& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("unexpected error: {}", e.what());
    return 2;
  }
  return 0;
}
