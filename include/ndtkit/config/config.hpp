// SPDX-License-Identifier: BSD-3-Clause
// The YAML configuration: one section per module struct. Unknown keys and bad values are
// ConfigErrors that name the key (e.g. "registration.max_iterations").
#pragma once

#include <filesystem>
#include <string>

#include "ndtkit/eandt/config.hpp"
#include "ndtkit/georef/georef.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/localmap/local_odometry.hpp"
#include "ndtkit/map/cell_codec.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/update/map_update.hpp"

namespace ndtkit::config {

using SourceConfig = registration::SourceConfig;

struct Config {
  map::NdtMapConfig map;
  map::MapEncoding map_file;  ///< how map files and tiles store their cells
  SourceConfig source;
  registration::RegistrationSettings registration;
  eandt::EaNdtConfig eandt;
  georef::GeorefConfig georef;     ///< sections odometry:, loops: and georef:
  ndtom::NdtOmConfig ndtom;        ///< NDT occupancy maps (Saarinen et al. (IROS 2013))
  update::MapUpdateConfig update;  ///< map update (its ndtom part is the section above)
  /// Local NDT maps (the local-NDT survey); their cells, source and registration come from the
  /// sections map:, source: and registration: (local_odometry_config()).
  localmap::LocalOdometryConfig localmap;
  /// Positioning on a map (`ndtkit localize`): the judgement, the prediction and the weather
  /// filter. method, weather_filter and fine_d2d_match come from the command line.
  localization::LocalizerConfig localization;
  void validate() const;
};

/// The localmap: section completed by the map:, source: and registration: sections.
localmap::LocalOdometryConfig local_odometry_config(const Config& cfg);

/// Overrides the fields of `cfg` named in the YAML text; `origin` names the text in errors.
void apply_yaml(const std::string& yaml_text, Config& cfg, const std::string& origin = "yaml");
Config load_config(const std::filesystem::path& path);
/// YAML of every field with its documentation as comments (what `ndtkit config dump` prints).
std::string dump_config(const Config& cfg);

}  // namespace ndtkit::config
