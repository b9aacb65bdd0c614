// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <fstream>

#include "ndtkit/config/config.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/core/threads.hpp"

using namespace ndtkit;

namespace {
std::string error_of(const std::string& yaml) {
  config::Config c;
  try {
    config::apply_yaml(yaml, c, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, DumpReloadsToTheSameValues) {
  config::Config c;
  c.map.cell_size_m = 0.75;
  c.registration.neighbourhood = registration::Neighbourhood::k27;
  c.registration.translation_tolerance_m = 1.0 / 3.0;
  config::Config back;
  config::apply_yaml(config::dump_config(c), back);
  EXPECT_EQ(back.map.cell_size_m, 0.75);
  EXPECT_EQ(back.registration.neighbourhood, registration::Neighbourhood::k27);
  EXPECT_EQ(back.registration.translation_tolerance_m, 1.0 / 3.0);
  EXPECT_EQ(config::dump_config(back), config::dump_config(c));
}

TEST(Config, PartialOverrideKeepsDefaults) {
  config::Config c;
  config::apply_yaml("registration:\n  max_iterations: 7\n", c);
  EXPECT_EQ(c.registration.max_iterations, 7);
  EXPECT_EQ(c.map.cell_size_m, config::Config{}.map.cell_size_m);
  config::apply_yaml("localization:\n  max_correction_m: 1.5\n  dror_max_range_m: 20\n", c);
  EXPECT_EQ(c.localization.max_correction_m, 1.5);
  EXPECT_EQ(c.localization.dror.max_range_m, 20.0);
  EXPECT_EQ(c.localization.min_score_ratio, config::Config{}.localization.min_score_ratio);
}

TEST(Config, ErrorsNameTheKey) {
  EXPECT_NE(error_of("map:\n  cell_size: 1\n").find("map.cell_size: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("mapp: {}\n").find("test.yaml: mapp: unknown key (the sections are map, "),
            std::string::npos);
  EXPECT_NE(error_of("[a, b]: 1\n").find("test.yaml: (not a name): unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("map:\n  [x]: 1\n").find("test.yaml: map.(not a name): unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("registration:\n  max_iterations: many\n").find("registration.max_iterations"),
            std::string::npos);
  EXPECT_NE(error_of("registration:\n  neighbourhood: 5\n").find("registration.neighbourhood"),
            std::string::npos);
  EXPECT_NE(error_of("map:\n  cell_size_m: -2\n").find("map.cell_size_m"), std::string::npos);
  EXPECT_NE(error_of("source:\n  cell_size_m: 0\n").find("source.cell_size_m"), std::string::npos);
  EXPECT_NE(error_of("map:\n  min_points_per_cell: -3\n").find("map.min_points_per_cell"),
            std::string::npos);
  EXPECT_NE(error_of("map: [1, 2").find("test.yaml"), std::string::npos);
  EXPECT_NE(
      error_of("localization:\n  min_score_ratio: 1.5\n").find("localization.min_score_ratio"),
      std::string::npos);
  EXPECT_NE(error_of("localization:\n  dror_min_neighbours: 0\n")
                .find("localization.dror_min_neighbours"),
            std::string::npos);
  EXPECT_THROW(config::load_config("/nonexistent/x.yaml"), IoError);
  // 100 000 threads crashed inside TBB; every thread count is bounded (core/threads.hpp).
  const std::string msg = error_of("registration:\n  num_threads: 100000\n");
  EXPECT_NE(msg.find("registration.num_threads: must be in [1, 1024]"), std::string::npos) << msg;
  // The other modules take their thread count from the command line (--threads).
  odometry::KissIcpConfig odo;
  georef::GeorefConfig geo;
  update::MapUpdateConfig upd;
  odo.num_threads = geo.num_threads = upd.num_threads = kMaxThreads + 1;
  EXPECT_THROW(odo.validate(), ConfigError);
  EXPECT_THROW(geo.validate(), ConfigError);
  EXPECT_THROW(upd.validate(), ConfigError);
  odo.num_threads = geo.num_threads = upd.num_threads = kMaxThreads;
  EXPECT_NO_THROW(odo.validate());
  EXPECT_NO_THROW(geo.validate());
  EXPECT_NO_THROW(upd.validate());
}

TEST(Config, ShippedDefaultFileMatchesTheDefaults) {
  const config::Config c = config::load_config(NDTKIT_SOURCE_DIR "/config/default.yaml");
  EXPECT_EQ(config::dump_config(c), config::dump_config(config::Config{}));
  // Word for word, comments included: the shipped file is what `ndtkit config dump` prints.
  std::ifstream in(NDTKIT_SOURCE_DIR "/config/default.yaml");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}),
            config::dump_config(config::Config{}));
}
