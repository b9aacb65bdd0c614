// SPDX-License-Identifier: BSD-3-Clause
// The YAML configuration: one section per module struct. Unknown keys and bad values are
// ConfigErrors that name the key (e.g. "registration.max_iterations").
#pragma once

#include <filesystem>
#include <string>

#include "ndtkit/eandt/config.hpp"
#include "ndtkit/georef/georef.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::config {

using SourceConfig = registration::SourceConfig;

struct Config {
  map::NdtMapConfig map;
  SourceConfig source;
  registration::RegistrationSettings registration;
  eandt::EaNdtConfig eandt;
  georef::GeorefConfig georef;  ///< sections odometry:, loops: and georef:
  void validate() const;
};

/// Overrides the fields of `cfg` named in the YAML text; `origin` names the text in errors.
void apply_yaml(const std::string& yaml_text, Config& cfg, const std::string& origin = "yaml");
Config load_config(const std::filesystem::path& path);
/// YAML of every field with its documentation as comments (what `ndtkit config dump` prints).
std::string dump_config(const Config& cfg);

}  // namespace ndtkit::config
