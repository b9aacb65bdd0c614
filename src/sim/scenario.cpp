// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/scenario.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "ndtkit/core/error.hpp"

namespace ndtkit::sim {
namespace {

/// Strict reader of one YAML mapping: every key must be consumed, errors name the full key.
class Section {
 public:
  Section(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (node_ && !node_.IsMap()) throw ConfigError(path_ + ": must be a mapping");
  }
  template <typename T>
  void get(const char* key, T& out) {
    used_.insert(key);
    if (!node_ || !node_[key]) return;
    try {
      out = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(
          fmt::format("{}.{}: invalid value '{}'", path_, key, YAML::Dump(node_[key])));
    }
  }
  Section child(const char* key) {
    used_.insert(key);
    return Section(node_ ? node_[key] : YAML::Node(), path_ + "." + key);
  }
  YAML::Node raw(const char* key) {
    used_.insert(key);
    return node_ ? node_[key] : YAML::Node();
  }
  void finish() const {
    if (!node_) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k)) throw ConfigError(fmt::format("{}.{}: unknown key", path_, k));
    }
  }
  const std::string& path() const { return path_; }

 private:
  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

void read_weather(Section s, Weather& w) {
  s.get("snow", w.snow);
  s.get("rain", w.rain);
  s.get("fog", w.fog);
  s.get("wet_road", w.wet_road);
  s.get("precipitation_max_range_m", w.precipitation_max_range_m);
  s.finish();
  for (double v : {w.snow, w.rain, w.fog, w.wet_road}) {
    if (!(v >= 0.0 && v <= 1.0)) throw ConfigError(s.path() + ": strengths must be in [0, 1]");
  }
}

DriveSpec read_drive(Section s, const DriveSpec& defaults) {
  DriveSpec d = defaults;
  s.get("name", d.name);
  s.get("duration_s", d.duration_s);
  s.get("speed_mps", d.profile.speed_mps);
  s.get("lateral_offset_m", d.profile.lateral_offset_m);
  s.get("start_s_m", d.profile.start_s_m);
  s.get("sensor_height_m", d.profile.sensor_height_m);
  s.get("yaw_wobble_rad", d.profile.yaw_wobble_rad);
  read_weather(s.child("weather"), d.weather);
  Section c = s.child("changes");
  c.get("parked_cars_moved", d.changes.parked_cars_moved);
  c.get("vegetation_scale", d.changes.vegetation_scale);
  c.get("structures_added", d.changes.structures_added);
  c.get("structures_removed", d.changes.structures_removed);
  c.get("moving_actors", d.changes.moving_actors);
  c.get("actor_seed", d.changes.actor_seed);
  c.get("scene_of", d.changes.scene_of);
  c.finish();
  s.finish();
  return d;
}

std::vector<double> read_range(Section& s, const char* key, std::vector<double> def) {
  std::vector<double> v = def;
  s.get(key, v);
  if (!v.empty() && (v.size() != 2 || !(0.0 <= v[0] && v[0] < v[1] && v[1] <= 1.0))) {
    throw ConfigError(
        fmt::format("{}.{}: expected [begin, end] fractions in [0, 1]", s.path(), key));
  }
  return v;
}

}  // namespace

Route Scenario::route() const {
  if (route_type == "stadium") return make_stadium_route(route_a_m, route_radius_m);
  return make_block_route(route_a_m, route_b_m, route_radius_m);
}

void Scenario::validate() const {
  const auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) throw ConfigError(fmt::format("{}: must be > 0", name));
  };
  if (route_type != "stadium" && route_type != "block") {
    throw ConfigError("route.type: must be 'stadium' or 'block', got '" + route_type + "'");
  }
  positive(route_a_m, "route.a_m");
  positive(route_radius_m, "route.radius_m");
  if (route_type == "block") positive(route_b_m, "route.b_m");
  if (road.lanes_per_direction < 1) throw ConfigError("road.lanes_per_direction: must be >= 1");
  positive(road.lane_width_m, "road.lane_width_m");
  positive(lidar.rate_hz, "lidar.rate_hz");
  positive(imu.rate_hz, "imu.rate_hz");
  positive(gnss.ppk_rate_hz, "gnss.ppk_rate_hz");
  positive(gnss.online_rate_hz, "gnss.online_rate_hz");
  if (lidar.columns < 16) throw ConfigError("lidar.columns: must be >= 16");
  if (drives.empty()) throw ConfigError("drives: at least one drive is needed");
  std::set<std::string> names;
  for (const DriveSpec& d : drives) {
    positive(d.duration_s, "drives[].duration_s");
    positive(d.profile.speed_mps, "drives[].speed_mps");
    if (d.name.empty() || d.name.find('/') != std::string::npos || !names.insert(d.name).second) {
      throw ConfigError("drives[].name: must be unique, non-empty and contain no '/': " + d.name);
    }
    if (d.changes.scene_of >= static_cast<int>(drives.size())) {
      throw ConfigError(
          fmt::format("drives[{}].changes.scene_of: no drive {}", d.name, d.changes.scene_of));
    }
  }
}

Scenario load_scenario(const std::filesystem::path& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::BadFile&) {
    throw IoError(path.string() + ": cannot open scenario file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}: YAML syntax error: {}", path.string(), e.what()));
  }
  Scenario sc;
  try {
    Section top(root, "scenario");
    top.get("name", sc.name);
    top.get("seed", sc.seed);
    Section route = top.child("route");
    route.get("type", sc.route_type);
    route.get("a_m", sc.route_a_m);
    route.get("b_m", sc.route_b_m);
    route.get("radius_m", sc.route_radius_m);
    route.finish();
    Section road = top.child("road");
    road.get("lanes_per_direction", sc.road.lanes_per_direction);
    road.get("lane_width_m", sc.road.lane_width_m);
    road.get("shoulder_m", sc.road.shoulder_m);
    road.get("parking_m", sc.road.parking_m);
    road.get("sidewalk_m", sc.road.sidewalk_m);
    road.finish();
    Section ob = top.child("objects");
    ob.get("buildings", sc.objects.buildings);
    ob.get("poles", sc.objects.poles);
    ob.get("sign_posts", sc.objects.sign_posts);
    ob.get("trees", sc.objects.trees);
    ob.get("bushes", sc.objects.bushes);
    ob.get("parked_cars", sc.objects.parked_cars);
    ob.get("moving_cars", sc.objects.moving_cars);
    ob.get("pedestrians", sc.objects.pedestrians);
    ob.get("guard_rails", sc.objects.guard_rails);
    ob.get("noise_barrier_fraction", sc.objects.noise_barrier_fraction);
    ob.get("fence_fraction", sc.objects.fence_fraction);
    ob.finish();
    Section st = top.child("stretches");
    sc.stretches.open = read_range(st, "open", sc.stretches.open);
    sc.stretches.tunnel = read_range(st, "tunnel", sc.stretches.tunnel);
    st.finish();
    Section li = top.child("lidar");
    std::string model = sc.lidar.name;
    li.get("model", model);
    sc.lidar = LidarModel::by_name(model);
    li.get("columns", sc.lidar.columns);
    li.get("rate_hz", sc.lidar.rate_hz);
    li.get("max_range_m", sc.lidar.max_range_m);
    li.get("min_range_m", sc.lidar.min_range_m);
    li.get("range_noise_m", sc.lidar.range_noise_m);
    li.finish();
    Section g = top.child("gnss");
    g.get("ppk_rate_hz", sc.gnss.ppk_rate_hz);
    g.get("ppk_sigma_m", sc.gnss.ppk_sigma_m);
    g.get("ppk_bias_walk_m_per_sqrt_s", sc.gnss.ppk_bias_walk_m_per_sqrt_s);
    g.get("online_rate_hz", sc.gnss.online_rate_hz);
    g.get("online_sigma_m", sc.gnss.online_sigma_m);
    g.get("online_bias_walk_m_per_sqrt_s", sc.gnss.online_bias_walk_m_per_sqrt_s);
    g.get("online_jump_rate_per_s", sc.gnss.online_jump_rate_per_s);
    g.get("online_jump_m", sc.gnss.online_jump_m);
    g.get("online_jump_duration_s", sc.gnss.online_jump_duration_s);
    g.get("online_outage_rate_per_s", sc.gnss.online_outage_rate_per_s);
    g.get("online_outage_duration_s", sc.gnss.online_outage_duration_s);
    g.finish();
    Section imu = top.child("imu");
    imu.get("rate_hz", sc.imu.rate_hz);
    imu.get("accel_sigma", sc.imu.accel_sigma);
    imu.get("gyro_sigma", sc.imu.gyro_sigma);
    imu.get("accel_bias_walk", sc.imu.accel_bias_walk);
    imu.get("gyro_bias_walk", sc.imu.gyro_bias_walk);
    imu.finish();
    const YAML::Node drives = top.raw("drives");
    if (drives && !drives.IsSequence()) throw ConfigError("scenario.drives: must be a list");
    for (std::size_t i = 0; drives && i < drives.size(); ++i) {
      DriveSpec def;
      def.name = fmt::format("drive{}", i + 1);
      sc.drives.push_back(
          read_drive(Section(drives[i], fmt::format("scenario.drives[{}]", i)), def));
    }
    top.finish();
    sc.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(fmt::format("{}: {}", path.string(), e.what()));
  } catch (const YAML::Exception& e) {  // e.g. a key that is not a scalar
    throw ConfigError(fmt::format("{}: not a scenario: {}", path.string(), e.what()));
  }
  return sc;
}

}  // namespace ndtkit::sim
