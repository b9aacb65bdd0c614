// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/raycaster.hpp"

namespace ndtkit::sim {

LidarModel LidarModel::vls128() {
  LidarModel m;
  m.name = "vls128";
  // 64 channels in [-5, +3) deg at 0.125 deg, 40 in [-25, -5) at 0.5 deg, 24 in [3, 15] at 0.5 deg.
  for (int i = 0; i < 40; ++i) m.elevations_deg.push_back(-25.0 + 0.5 * i);
  for (int i = 0; i < 64; ++i) m.elevations_deg.push_back(-5.0 + 0.125 * i);
  for (int i = 0; i < 24; ++i) m.elevations_deg.push_back(3.0 + 0.5 * i);
  m.columns = 1800;
  m.max_range_m = 200.0;
  return m;
}

LidarModel LidarModel::hdl64() {
  LidarModel m;
  m.name = "hdl64";
  // Upper block: +2 .. -8.33 deg (1/3 deg); lower block: -8.83 .. -24.33 deg (1/2 deg).
  for (int i = 0; i < 32; ++i) m.elevations_deg.push_back(2.0 - i / 3.0);
  for (int i = 0; i < 32; ++i) m.elevations_deg.push_back(-8.83 - 0.5 * i);
  m.columns = 2083;
  m.max_range_m = 120.0;
  return m;
}

LidarModel LidarModel::by_name(const std::string& name) {
  if (name == "vls128") return vls128();
  if (name == "hdl64") return hdl64();
  throw ConfigError("lidar.model: unknown model '" + name + "' (vls128, hdl64)");
}

PointCloud simulate_sweep(const Raycaster& static_rc, const World& static_world,
                          const Raycaster* dynamic_rc, const World* dynamic_world,
                          const PoseFn& T_world_lidar, double t0, const LidarModel& lidar,
                          const Weather& weather, std::mt19937_64& rng, SweepStats* stats) {
  const int n_beams = static_cast<int>(lidar.elevations_deg.size());
  std::vector<Eigen::Vector3d> beam_dir(n_beams);
  std::vector<double> cos_el(n_beams), sin_el(n_beams);
  for (int b = 0; b < n_beams; ++b) {
    const double el = lie::rad(lidar.elevations_deg[b]);
    cos_el[b] = std::cos(el);
    sin_el[b] = std::sin(el);
  }
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double lambda = weather.particle_rate_per_m();
  const double fog_a = 0.03 * weather.fog;
  const double wet_cos = std::cos(lie::rad(85.0 - 35.0 * weather.wet_road));
  SweepStats st;
  PointCloud cloud;
  cloud.frame = "lidar";
  cloud.reserve(static_cast<std::size_t>(lidar.columns) * n_beams, true, true, true);
  // Probability that a particle lies within the range where it can return light.
  const double p_particle =
      lambda > 0.0 ? 1.0 - std::exp(-lambda * weather.precipitation_max_range_m) : 0.0;
  const double dt = lidar.period_s() / lidar.columns;
  for (int j = 0; j < lidar.columns; ++j) {
    const double tau = j * dt;
    const Eigen::Isometry3d T = T_world_lidar(t0 + tau);
    const double az = 2.0 * std::numbers::pi * j / lidar.columns;
    const double ca = std::cos(az), sa = std::sin(az);
    for (int b = 0; b < n_beams; ++b) {
      ++st.rays;
      const Eigen::Vector3d d_l(cos_el[b] * ca, cos_el[b] * sa, sin_el[b]);
      const Eigen::Vector3d d_w = T.linear() * d_l;
      const Eigen::Vector3d o = T.translation();
      std::optional<RayHit> hit = static_rc.cast(o, d_w, lidar.max_range_m, lidar.min_range_m);
      const World* hit_world = &static_world;
      if (dynamic_rc) {
        const double limit = hit ? hit->range : lidar.max_range_m;
        if (auto dh = dynamic_rc->cast(o, d_w, limit, lidar.min_range_m)) {
          hit = dh;
          hit_world = dynamic_world;
        }
      }
      // Precipitation: the first particle along the ray (exponential free path) returns first.
      // Sampled by inversion, only for the rays whose particle falls inside the return range.
      double particle = 1e300;
      if (p_particle > 0.0) {
        const double u = uni(rng);
        if (u < p_particle) particle = -std::log(1.0 - u) / lambda;
      }
      const double surface_range = hit ? hit->range : 1e300;
      double range = 0.0, intensity = 0.0;
      std::uint32_t label = 0;
      if (particle < surface_range && particle < weather.precipitation_max_range_m &&
          particle > lidar.min_range_m) {
        range = particle;
        intensity = 0.02 + 0.08 * uni(rng);
        label = cls::outlier;
        ++st.particle_returns;
      } else if (hit) {
        const Surface& s = hit_world->surfaces[hit->surface];
        const double cos_inc = std::abs(hit->normal.dot(d_w));
        if (cls::is_ground(s.semantic) && weather.wet_road > 0.0 && cos_inc < wet_cos) {
          ++st.wet_drops;  // specular wet surface: the grazing beam does not come back
          continue;
        }
        range = hit->range;
        const double atten = std::exp(-2.0 * fog_a * range);
        if (fog_a > 0.0 && uni(rng) > atten) {
          ++st.fog_drops;
          continue;
        }
        intensity =
            std::clamp(s.reflectivity * cos_inc * atten * (0.95 + 0.1 * uni(rng)), 0.0, 1.0);
        label = s.packed_label();
        ++st.surface_hits;
      } else {
        continue;
      }
      range += lidar.range_noise_m * noise(rng);
      cloud.xyz.push_back((range * d_l).cast<float>());
      cloud.intensity.push_back(static_cast<float>(intensity));
      cloud.label.push_back(label);
      cloud.time.push_back(static_cast<float>(tau));
      cloud.ring.push_back(static_cast<std::uint16_t>(b));
    }
  }
  if (stats) *stats = st;
  return cloud;
}

}  // namespace ndtkit::sim
