// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/config/config.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>

#include "ndtkit/core/error.hpp"

namespace ndtkit::config {
namespace {

using registration::Neighbourhood;

/// Every field of every section, once: name, member, documentation. Load and dump both use it.
template <typename V>
void visit(map::NdtMapConfig& c, V& v) {
  v("cell_size_m", c.cell_size_m, "NDT map voxel edge length, metres");
  v("min_points_per_cell", c.min_points_per_cell, "cells with fewer points are not Gaussians");
  v("min_eigen_ratio", c.min_eigen_ratio,
    "covariance eigenvalue floor relative to the largest (Magnusson 2009)");
  v("sample_voxel_m", c.sample_voxel_m,
    "map builds: one sample per voxel of this edge over all scans, metres (0 = off)");
}
template <typename V>
void visit(map::MapEncoding& c, V& v) {
  v("encoding", c.kind,
    "cells on disk: compact (quantised, zstd) or raw (44 / 48 B, ROADVIEW D5.7 Eq. 8)");
  v("mean_levels", c.mean_levels, "compact: mean steps per voxel edge and axis");
  v("eigen_steps_per_octave", c.eigen_steps_per_octave,
    "compact: covariance eigenvalue steps per factor 2");
  v("rotation_levels", c.rotation_levels,
    "compact: steps of a covariance frame quaternion component");
  v("cells_per_block", c.cells_per_block, "compact: cells compressed together");
  v("zstd_level", c.zstd_level, "compact: zstd compression level, 1..22");
}
template <typename V>
void visit(SourceConfig& c, V& v) {
  v("voxel_m", c.voxel_m, "averaging voxel filter of P2D source points, metres (0 = off)");
  v("cell_size_m", c.cell_size_m, "D2D source NDT cell size, metres");
  v("min_range_m", c.min_range_m, "drop points closer to the sensor, metres");
  v("split_by_class", c.split_by_class, "D2D: one source NDT per semantic class of labelled scans");
}
template <typename V>
void visit(registration::RegistrationSettings& c, V& v) {
  v("max_iterations", c.max_iterations, "Newton iterations at most");
  v("translation_tolerance_m", c.translation_tolerance_m,
    "converged when a step moves less than this (metres) and...");
  v("rotation_tolerance_rad", c.rotation_tolerance_rad, "...turns less than this (radians)");
  v("outlier_ratio", c.outlier_ratio, "expected outlier fraction, (0, 1) (Magnusson Eq. 6.8)");
  v("neighbourhood", c.neighbourhood, "P2D: target leaves visited per point: 1, 7 or 27");
  v("d2d_neighbourhood", c.d2d_neighbourhood, "D2D: target leaves visited per cell: 1, 7 or 27");
  v("d2d_match", c.d2d_match, "D2D: a source cell's terms combined: sum, best or soft");
  v("class_match", c.class_match, "D2D on labelled cells: off, hard or soft");
  v("max_step_m", c.max_step_m, "longest translation of one step, metres");
  v("max_step_rad", c.max_step_rad, "longest rotation of one step, radians");
  v("armijo_c1", c.armijo_c1, "line-search sufficient-decrease constant, (0, 0.5)");
  v("max_line_search_steps", c.max_line_search_steps, "line-search trials per iteration");
  v("coarse_stride", c.coarse_stride, "P2D: first converge on every n-th point (1 = off)");
  v("num_threads", c.num_threads, "threads per registration call");
}

template <typename V>
void visit(eandt::EaNdtConfig& c, V& v) {
  v("cell_size_m", c.cell_size_m, "EA-NDT cell size: cells cover about its square of surface, m");
  v("ground_cell_size_m", c.ground_cell_size_m,
    "cell size on ground primitives, m; 0 = cell_size_m (the seed's)");
  v("voxel_m", c.voxel_m, "averaging voxel grid before primitive extraction, metres");
  v("cluster_distance_m", c.cluster_distance_m, "instance clustering distance d_o, metres");
  v("cluster_min_points", c.cluster_min_points, "instance minimum points n_p");
  v("ground_cluster_distance_m", c.ground_cluster_distance_m, "d_o for ground, metres");
  v("ground_cluster_min_points", c.ground_cluster_min_points, "n_p for ground");
  v("normal_distance_weight", c.normal_distance_weight, "RANSAC normal distance weight alpha");
  v("alpha_reading", c.alpha_reading, "alpha as max_angle (radians) or pcl_weight (0..1)");
  v("plane_distance_m", c.plane_distance_m, "plane distance threshold d_l, metres");
  v("ground_plane_distance_m", c.ground_plane_distance_m, "d_l for ground, metres");
  v("ground_area_m2", c.ground_area_m2, "ground split into k-means++ areas of this size, m^2");
  v("ransac_iterations", c.ransac_iterations, "plane hypotheses per RANSAC round at most");
  v("min_plane_points", c.min_plane_points, "points a plane primitive needs");
  v("min_plane_voxels", c.min_plane_voxels, "voxels a plane primitive needs");
  v("raster_m", c.raster_m, "raster cell of the observed-area estimate, metres");
  v("kmeans_iterations", c.kmeans_iterations, "Lloyd iterations of k-means++");
  v("min_points_per_cell", c.min_points_per_cell, "cells with fewer points are dropped");
  v("min_eigen_ratio", c.min_eigen_ratio, "covariance eigenvalue floor for registration");
  v("seed", c.seed, "RANSAC and k-means++ seed");
  v("ground_classes", c.groups.ground, "SemanticKITTI ids modelled as ground");
  v("planar_classes", c.groups.planar, "ids modelled as planes");
  v("cylindrical_classes", c.groups.cylindrical, "ids modelled as cylinders");
}

template <typename V>
void visit(odometry::KissIcpConfig& c, V& v) {
  v("max_range_m", c.max_range_m, "points farther from the sensor are dropped, m");
  v("min_range_m", c.min_range_m, "points closer are dropped, m");
  v("voxel_size_m", c.voxel_size_m, "local map voxel, m; 0 = max_range_m / 100 (KISS-ICP)");
  v("max_points_per_voxel", c.max_points_per_voxel, "local map capacity per voxel");
  v("max_map_age_scans", c.max_map_age_scans,
    "drop voxels unseen for this many scans (0 = never, KISS-ICP)");
  v("initial_threshold_m", c.initial_threshold_m,
    "correspondence threshold before motion was seen, m");
  v("min_motion_m", c.min_motion_m, "model errors below this do not adapt the threshold, m");
  v("max_iterations", c.max_iterations, "ICP iterations per scan");
  v("convergence", c.convergence, "ICP stops when the update norm falls below this");
  v("deskew", c.deskew, "motion-compensate scans with per-point times");
  v("sweep_period_s", c.sweep_period_s, "sweep duration, s");
  v("drop_transient", c.drop_transient, "labelled scans: drop vehicles, people, outliers");
  v("vertical_correction_deg", c.vertical_correction_deg,
    "raise elevations by this (KITTI HDL-64E: 0.205), deg");
}

template <typename V>
void visit(georef::LoopClosureConfig& c, V& v) {
  v("search_radius_m", c.search_radius_m, "loop candidates closer than this, m");
  v("min_time_gap_s", c.min_time_gap_s, "... and at least this far apart in time, s");
  v("candidate_stride", c.candidate_stride, "one query scan every this many scans");
  v("submap_half_width", c.submap_half_width, "scans each side of a loop submap's centre");
  v("submap_voxel_m", c.submap_voxel_m, "submap thinning voxel, m");
  v("target_voxel_m", c.target_voxel_m, "voxel of the matched submap's ICP map, m");
  v("icp_thresholds_m", c.icp_thresholds_m, "ICP thresholds sigma, coarse to fine, m");
  v("overlap_distance_m", c.overlap_distance_m,
    "acceptance: a query point this close to a matched one overlaps, m");
  v("min_overlap", c.min_overlap, "acceptance: share of query points that overlap");
  v("max_correction_m", c.max_correction_m, "acceptance: largest correction of the guess, m");
  v("max_correction_deg", c.max_correction_deg, "acceptance: largest correction of the guess, deg");
  v("sigma_m", c.sigma_m, "loop edge sigma, translation, m");
  v("sigma_deg", c.sigma_deg, "loop edge sigma, rotation, deg");
}

template <typename V>
void visit(georef::GeorefConfig& c, V& v) {
  v("odometry_covariance_scale", c.odometry_covariance_scale,
    "odometry edges: ICP covariance multiplied by this");
  v("odometry_min_sigma_m", c.odometry_min_sigma_m, "odometry edge sigma floor, translation, m");
  v("odometry_min_sigma_deg", c.odometry_min_sigma_deg, "odometry edge sigma floor, rotation, deg");
  v("gyro_sigma_deg", c.gyro_sigma_deg,
    "gyro edges between consecutive scans (sigma, deg; 0 = none)");
  v("gnss_min_sigma_m", c.gnss_min_sigma_m, "GNSS prior sigma floor, m");
  v("gnss_vertical_factor", c.gnss_vertical_factor,
    "GNSS priors: vertical sigma = this x the fix's sigma");
  v("start_attitude_sigma_deg", c.start_attitude_sigma_deg,
    "GNSS/INS attitude of the first scan, sigma; held only where the fixes lie on a line, deg");
  v("gnss_huber_sigmas", c.graph.gnss_huber_sigmas, "GNSS priors: Huber kink, sigmas");
  v("loop_cauchy", c.graph.loop_cauchy, "loop edges: Cauchy scale, whitened units");
  v("graph_max_iterations", c.graph.max_iterations, "pose graph solver iterations");
  v("loop_closures", c.loop_closures, "search and verify loop closures");
  v("heading_time_constant_s", c.gnss_ins.heading_time_constant_s,
    "GNSS/INS: heading filter time constant, s");
  v("gnss_deskew_window_s", c.gnss_deskew.window_s,
    "deskew from GNSS: velocity central-difference half window, s");
  v("gnss_deskew_max_sigma_mps", c.gnss_deskew.max_sigma_mps,
    "deskew from GNSS only where the velocity's sigma is below this, m/s (0 = never)");
}

template <typename V>
void visit(ndtom::NdtOmConfig& c, V& v) {
  v("resolution_m", c.resolution_m, "voxel edge, m (map update: the map's cell size)");
  v("max_points", c.max_points, "adaptation cap M of Saarinen et al. (IROS 2013) Eq. 3, points");
  v("clamp_logodds", c.clamp_logodds, "occupancy clamping: |log-odds| limit");
  v("p_hit", c.p_hit, "occupancy probability of an end-point cell, per point");
  v("beta", c.beta,
    "Saarinen et al. (IROS 2013) Eq. 8: evidence for an empty cell without Gaussian, per point");
  v("eta", c.eta,
    "Saarinen et al. (IROS 2013) Eq. 8: scaling of the Gaussian-cell evidence, (0, 0.5]");
  v("sensor_sigma_m", c.sensor_sigma_m,
    "Saarinen et al. (IROS 2013) Eq. 7 sensor noise sigma_s, m");
  v("max_range_m", c.max_range_m, "longer rays only clear space up to this, m (0 = no limit)");
  v("end_guard_m", c.end_guard_m,
    "no free evidence for Gaussians this close before the end point, m (0 = paper)");
  v("ndt_sensor_model", c.ndt_sensor_model,
    "Saarinen et al. (IROS 2013) Eq. 4-8 for voxels with a Gaussian (false: beta, as an occupancy "
    "grid)");
  v("cluster_means", c.cluster_means,
    "Saarinen et al. (IROS 2013) III-D: one ray per scan-cluster mean");
  v("reset_logodds", c.reset_logodds,
    "a Gaussian is dropped when its voxel falls to this log-odds");
}

template <typename V>
void visit(update::MapUpdateConfig& c, V& v) {
  v("prior_logodds", c.prior_logodds, "log-odds an old map voxel starts with");
  v("remove_logodds", c.remove_logodds, "old voxels ending at or below this are removed");
  v("add_logodds", c.add_logodds, "new voxels need at least this log-odds");
  v("min_points", c.min_points, "points a new cell needs (0 = the map's min_points_per_cell)");
  v("min_static_s", c.min_static_s, "a new voxel must be hit over at least this span, s");
  v("changed_l2", c.changed_l2, "kept voxels below this L2 similarity count as changed");
}

template <typename V>
void visit(localmap::LocalOdometryConfig& c, V& v) {
  v("kind", c.kind, "sliding_window | keyframes: the local map D2D odometry registers to");
  v("window_scans", c.window.window_scans, "sliding window: scans kept (0 = a growing map)");
  v("keyframe_distance_m", c.keyframes.keyframe_distance_m,
    "keyframes: new one after this travel, m");
  v("keyframe_angle_deg", c.keyframes.keyframe_angle_deg,
    "keyframes: ... or this heading change, deg");
  v("active_radius_m", c.keyframes.active_radius_m,
    "keyframes: submaps further away are dropped, m");
  v("max_submaps", c.keyframes.max_submaps, "keyframes: at most this many submaps kept");
  v("drop_transient", c.drop_transient,
    "labelled scans: drop vehicles, people, moving-* and outliers");
  v("velocity_gain", c.velocity_gain,
    "weight of the newest motion in the smoothed velocity, (0, 1]");
  v("max_correction_m", c.max_correction_m,
    "registrations moving the prediction further are rejected, m");
  v("max_correction_deg", c.max_correction_deg, "... or rotating it further, deg");
}

template <typename V>
void visit(localization::LocalizerConfig& c, V& v) {
  v("drop_dynamic", c.drop_dynamic, "labelled scans: drop vehicles, people, moving-* and outliers");
  v("deskew", c.deskew, "undo the motion distortion with the predicted motion");
  v("sweep_period_s", c.sweep_period_s, "lidar revolution time (deskew), s");
  v("velocity_gain", c.velocity_gain,
    "weight of the newest motion in the smoothed velocity, (0, 1]");
  v("min_correspondence_ratio", c.min_correspondence_ratio,
    "judgement: matched terms per source element at least");
  v("min_score_ratio", c.min_score_ratio,
    "judgement: a tracked fit scores at least this share of the recent median (0 = off)");
  v("score_window", c.score_window, "judgement: tracked scans in that median");
  v("min_inlier_share", c.min_inlier_share,
    "judgement: share of the scan's points on map surfaces at the result at least (0 = off)");
  v("first_scan_yaw_step_deg", c.first_scan_yaw_step_deg,
    "until a scan is accepted, a failed scan is tried from its start turned by each multiple "
    "of this yaw (0 = off)");
  v("turned_start_every", c.turned_start_every,
    "the turned starts on the first scan and every N-th after it until one is accepted");
  v("max_correction_m", c.max_correction_m, "judgement: largest move of the prediction, m");
  v("max_rotation_correction_deg", c.max_rotation_correction_deg,
    "judgement: largest turn of the prediction, deg");
  v("init_max_correction_m", c.init_max_correction_m,
    "judgement, first scan: largest move of the start, m");
  v("init_max_rotation_correction_deg", c.init_max_rotation_correction_deg,
    "judgement, first scan: largest turn of the start, deg");
  v("gnss_gate_m", c.gnss_gate_m,
    "a prediction this far from the GNSS fix is re-seeded from it, m");
  v("gnss_outlier_fixes", c.gnss_outlier_fixes,
    "after an accepted scan a fix that far off is not used, unless this many in a row are");
  v("gyro_spike_radps", c.gyro_spike_radps,
    "a gyro sample this far from its neighbours' median is replaced by it, rad/s");
  v("gyro_gate_deg", c.gyro_gate_deg,
    "a gyro rotation this far from the motion model's over a scan is not used, deg");
  v("position_sigma_floor_m", c.position_sigma_floor_m,
    "added in quadrature to each axis of the reported position sigma, m");
  v("degenerate_ratio", c.degenerate_ratio,
    "degenerate flag: translation Hessian eigenvalue ratio below this");
  v("dror_azimuth_resolution_deg", c.dror.azimuth_resolution_deg,
    "weather filter (DROR): the lidar's horizontal step, deg");
  v("dror_radius_multiplier", c.dror.radius_multiplier,
    "weather filter: search radius = this x range x step");
  v("dror_min_radius_m", c.dror.min_radius_m, "weather filter: search radius floor, m");
  v("dror_min_neighbours", c.dror.min_neighbours,
    "weather filter: fewer neighbours in the radius is an outlier");
  v("dror_max_range_m", c.dror.max_range_m,
    "weather filter: only returns closer than this are tested, m");
}

template <typename T>
T convert(const YAML::Node& node, const std::string& key) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(fmt::format("{}: invalid value '{}'", key, YAML::Dump(node)));
  }
}

struct Loader {
  const YAML::Node& section;
  std::string prefix;
  std::vector<std::string> seen;
  template <typename T>
  void operator()(const char* name, T& field, const char*) {
    seen.emplace_back(name);
    const YAML::Node n = section[name];
    if (!n) return;
    const std::string key = prefix + "." + name;
    if constexpr (std::is_same_v<T, Neighbourhood>) {
      const int k = convert<int>(n, key);
      if (k != 1 && k != 7 && k != 27) {
        throw ConfigError(fmt::format("{}: must be 1, 7 or 27, got {}", key, k));
      }
      field = static_cast<Neighbourhood>(k);
    } else if constexpr (std::is_same_v<T, registration::ClassMatch>) {
      const std::string r = convert<std::string>(n, key);
      if (r != "off" && r != "hard" && r != "soft") {
        throw ConfigError(fmt::format("{}: must be off, hard or soft, got {}", key, r));
      }
      field = r == "off"    ? registration::ClassMatch::off
              : r == "hard" ? registration::ClassMatch::hard
                            : registration::ClassMatch::soft;
    } else if constexpr (std::is_same_v<T, registration::D2dMatch>) {
      try {
        field = registration::d2d_match_from_string(convert<std::string>(n, key));
      } catch (const ConfigError& e) {
        throw ConfigError(prefix + "." + e.what());
      }
    } else if constexpr (std::is_same_v<T, eandt::AlphaReading>) {
      const std::string r = convert<std::string>(n, key);
      if (r != "max_angle" && r != "pcl_weight") {
        throw ConfigError(fmt::format("{}: must be max_angle or pcl_weight, got {}", key, r));
      }
      field = r == "max_angle" ? eandt::AlphaReading::max_angle : eandt::AlphaReading::pcl_weight;
    } else if constexpr (std::is_same_v<T, map::MapEncodingKind>) {
      try {
        field = map::map_encoding_kind_from_string(convert<std::string>(n, key));
      } catch (const ConfigError& e) {
        throw ConfigError(prefix + "." + e.what());
      }
    } else if constexpr (std::is_same_v<T, localmap::LocalMapKind>) {
      try {
        field = localmap::local_map_kind_from_string(convert<std::string>(n, key));
      } catch (const ConfigError& e) {
        throw ConfigError(prefix + "." + e.what());
      }
    } else if constexpr (std::is_same_v<T, std::vector<std::uint16_t>>) {
      if (!n.IsSequence()) throw ConfigError(fmt::format("{}: must be a list of class ids", key));
      field.clear();
      for (const auto& item : n) {
        const long long c = convert<long long>(item, key);
        if (c < 0 || c > 65535) throw ConfigError(fmt::format("{}: bad class id {}", key, c));
        field.push_back(static_cast<std::uint16_t>(c));
      }
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      if (!n.IsSequence()) throw ConfigError(fmt::format("{}: must be a list of numbers", key));
      field.clear();
      for (const auto& item : n) {
        const double x = convert<double>(item, key);
        if (!std::isfinite(x)) throw ConfigError(fmt::format("{}: must be finite", key));
        field.push_back(x);
      }
    } else if constexpr (std::is_same_v<T, bool>) {
      field = convert<bool>(n, key);
    } else if constexpr (std::is_unsigned_v<T>) {
      const long long x = convert<long long>(n, key);
      if (x < 0) throw ConfigError(fmt::format("{}: must be >= 0, got {}", key, x));
      field = static_cast<T>(x);
    } else {
      field = convert<T>(n, key);
      if constexpr (std::is_floating_point_v<T>) {
        if (!std::isfinite(field)) throw ConfigError(fmt::format("{}: must be finite", key));
      }
    }
  }
};

struct Dumper {
  std::ostringstream& out;
  template <typename T>
  void operator()(const char* name, T& field, const char* doc) {
    if constexpr (std::is_same_v<T, Neighbourhood>) {
      out << fmt::format("  {}: {}  # {}\n", name, static_cast<int>(field), doc);
    } else if constexpr (std::is_same_v<T, registration::ClassMatch> ||
                         std::is_same_v<T, registration::D2dMatch>) {
      out << fmt::format("  {}: {}  # {}\n", name, registration::to_string(field), doc);
    } else if constexpr (std::is_same_v<T, eandt::AlphaReading>) {
      out << fmt::format("  {}: {}  # {}\n", name,
                         field == eandt::AlphaReading::max_angle ? "max_angle" : "pcl_weight", doc);
    } else if constexpr (std::is_same_v<T, localmap::LocalMapKind>) {
      out << fmt::format("  {}: {}  # {}\n", name, localmap::to_string(field), doc);
    } else if constexpr (std::is_same_v<T, map::MapEncodingKind>) {
      out << fmt::format("  {}: {}  # {}\n", name, map::to_string(field), doc);
    } else if constexpr (std::is_same_v<T, std::vector<std::uint16_t>> ||
                         std::is_same_v<T, std::vector<double>>) {
      out << fmt::format("  {}: [{}]  # {}\n", name, fmt::join(field, ", "), doc);
    } else {
      out << fmt::format("  {}: {}  # {}\n", name, field, doc);
    }
  }
};

/// A mapping key as an error message names it (keys that are not scalars have no name).
std::string key_name(const YAML::Node& key) {
  return key.IsScalar() ? key.Scalar() : std::string("(not a name)");
}

template <typename Section>
void load_section(const YAML::Node& root, const char* name, Section& s) {
  const YAML::Node node = root[name];
  if (!node) return;
  if (!node.IsMap()) throw ConfigError(fmt::format("{}: must be a mapping", name));
  Loader loader{node, name, {}};
  visit(s, loader);
  for (const auto& kv : node) {
    const std::string key = key_name(kv.first);
    if (std::find(loader.seen.begin(), loader.seen.end(), key) == loader.seen.end()) {
      throw ConfigError(fmt::format("{}.{}: unknown key", name, key));
    }
  }
}

}  // namespace

void Config::validate() const {
  const auto with_prefix = [](const char* section, auto&& fn) {
    try {
      fn();
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      throw ConfigError(msg.rfind(section, 0) == 0 ? msg : std::string(section) + "." + msg);
    }
  };
  with_prefix("map", [&] { map.validate(); });
  with_prefix("map_file", [&] { map_file.validate(); });
  with_prefix("source", [&] { source.validate(); });
  with_prefix("registration", [&] { registration.validate(); });
  with_prefix("eandt", [&] { eandt.validate(); });
  georef.validate();  // its messages already name odometry., loops., graph. or georef.
  ndtom.validate();   // names ndtom.
  update.validate();  // names update.
  with_prefix("localmap", [&] { localmap.validate(); });
  localization.validate();  // names localization. (and localization.dror_)
}

localmap::LocalOdometryConfig local_odometry_config(const Config& cfg) {
  localmap::LocalOdometryConfig out = cfg.localmap;
  out.window.map = cfg.map;
  out.keyframes.map = cfg.map;
  out.source = cfg.source;
  out.registration = cfg.registration;
  return out;
}

void apply_yaml(const std::string& yaml_text, Config& cfg, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}: YAML syntax error: {}", origin, e.what()));
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw ConfigError(fmt::format("{}: top level must be a mapping", origin));
  static constexpr std::array<std::string_view, 12> kSections = {
      "map",   "map_file", "source", "registration", "eandt",    "odometry",
      "loops", "georef",   "ndtom",  "update",       "localmap", "localization"};
  for (const auto& kv : root) {
    const std::string key = key_name(kv.first);
    if (std::find(kSections.begin(), kSections.end(), key) == kSections.end()) {
      throw ConfigError(fmt::format("{}: {}: unknown key (the sections are {})", origin, key,
                                    fmt::join(kSections, ", ")));
    }
  }
  try {
    load_section(root, "map", cfg.map);
    load_section(root, "map_file", cfg.map_file);
    load_section(root, "source", cfg.source);
    load_section(root, "registration", cfg.registration);
    load_section(root, "eandt", cfg.eandt);
    load_section(root, "odometry", cfg.georef.odometry);
    load_section(root, "loops", cfg.georef.loops);
    load_section(root, "georef", cfg.georef);
    load_section(root, "ndtom", cfg.ndtom);
    load_section(root, "update", cfg.update);
    load_section(root, "localmap", cfg.localmap);
    load_section(root, "localization", cfg.localization);
    cfg.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(fmt::format("{}: {}", origin, e.what()));
  }
}

Config load_config(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open config file", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  Config cfg;
  apply_yaml(ss.str(), cfg, path.string());
  return cfg;
}

std::string dump_config(const Config& cfg_in) {
  Config cfg = cfg_in;
  std::ostringstream out;
  Dumper d{out};
  out << "map:\n";
  visit(cfg.map, d);
  out << "map_file:\n";
  visit(cfg.map_file, d);
  out << "source:\n";
  visit(cfg.source, d);
  out << "registration:\n";
  visit(cfg.registration, d);
  out << "eandt:\n";
  visit(cfg.eandt, d);
  out << "odometry:\n";
  visit(cfg.georef.odometry, d);
  out << "loops:\n";
  visit(cfg.georef.loops, d);
  out << "georef:\n";
  visit(cfg.georef, d);
  out << "ndtom:\n";
  visit(cfg.ndtom, d);
  out << "update:\n";
  visit(cfg.update, d);
  out << "localmap:\n";
  visit(cfg.localmap, d);
  out << "localization:\n";
  visit(cfg.localization, d);
  return out.str();
}

}  // namespace ndtkit::config
