// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/analytic_scene.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "ndtkit/core/lie.hpp"

namespace ndtkit::sim {
namespace {

constexpr double kEps = 1e-9;

void consider(std::optional<Hit>& best, double t, double max_range, std::uint16_t sem,
              std::uint16_t inst) {
  if (t > kEps && t <= max_range && (!best || t < best->range)) {
    best = Hit{t, static_cast<std::uint32_t>(sem) | (static_cast<std::uint32_t>(inst) << 16)};
  }
}

/// Slab test; returns the entry distance (or exit if the origin is inside).
std::optional<double> ray_box(const Eigen::AlignedBox3d& b, const Eigen::Vector3d& o,
                              const Eigen::Vector3d& d) {
  double t0 = -1e300, t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < b.min()[a] || o[a] > b.max()[a]) return std::nullopt;
      continue;
    }
    double ta = (b.min()[a] - o[a]) / d[a], tb = (b.max()[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 <= kEps) return std::nullopt;
  return t0 > kEps ? t0 : t1;
}

}  // namespace

std::optional<Hit> cast_ray(const Scene& scene, const Eigen::Vector3d& o,
                            const Eigen::Vector3d& dir, double max_range) {
  std::optional<Hit> best;
  for (const Plane& p : scene.planes) {
    const double den = p.normal.dot(dir);
    if (std::abs(den) < 1e-12) continue;
    const double t = (p.d - p.normal.dot(o)) / den;
    const Eigen::Vector3d x = o + t * dir;
    if (p.bounds.exteriorDistance(x) < 1e-9) consider(best, t, max_range, p.semantic, p.instance);
  }
  for (const Box& b : scene.boxes) {
    if (auto t = ray_box(b.box, o, dir)) consider(best, *t, max_range, b.semantic, b.instance);
  }
  for (const Cylinder& c : scene.cylinders) {
    // |(o + t d)_xy - axis|^2 = r^2
    const Eigen::Vector2d oc = o.head<2>() - c.axis, dd = dir.head<2>();
    const double A = dd.squaredNorm(), B = 2.0 * oc.dot(dd), C = oc.squaredNorm() - c.radius * c.radius;
    const double disc = B * B - 4.0 * A * C;
    if (A < 1e-15 || disc < 0.0) continue;
    const double sq = std::sqrt(disc);
    for (double t : {(-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)}) {
      const double z = o.z() + t * dir.z();
      if (t > kEps && z >= c.z0 && z <= c.z1) {
        consider(best, t, max_range, c.semantic, c.instance);
        break;
      }
    }
  }
  return best;
}

Scene make_street_scene(std::uint32_t seed, double length_m) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Scene s;
  std::uint16_t inst = 1;
  const double half = length_m / 2.0;
  s.planes.push_back({Eigen::Vector3d::UnitZ(), 0.0,
                      Eigen::AlignedBox3d(Eigen::Vector3d(-half, -30, -0.01),
                                          Eigen::Vector3d(half, 30, 0.01)),
                      40, inst++});
  // Building rows on both sides with gaps and varying set-backs and heights.
  for (int side : {-1, 1}) {
    for (double x = -half; x < half;) {
      const double len = 8.0 + 14.0 * u(rng), depth = 6.0 + 6.0 * u(rng);
      const double y0 = side * (9.0 + 4.0 * u(rng)), h = 4.0 + 10.0 * u(rng);
      const Eigen::Vector3d a(x, side > 0 ? y0 : y0 - depth, 0.0);
      const Eigen::Vector3d b(std::min(x + len, half), side > 0 ? y0 + depth : y0, h);
      s.boxes.push_back({Eigen::AlignedBox3d(a, b), 50, inst++});
      x += len + 2.0 + 6.0 * u(rng);
    }
  }
  // Poles and trunks along the kerbs, parked cars.
  for (double x = -half + 3.0; x < half; x += 7.0 + 6.0 * u(rng)) {
    const int side = u(rng) < 0.5 ? -1 : 1;
    const bool trunk = u(rng) < 0.4;
    s.cylinders.push_back({Eigen::Vector2d(x, side * (6.5 + 0.5 * u(rng))),
                           trunk ? 0.15 + 0.1 * u(rng) : 0.06 + 0.04 * u(rng), 0.0,
                           trunk ? 3.0 : 6.0 + 2.0 * u(rng),
                           static_cast<std::uint16_t>(trunk ? 71 : 80), inst++});
  }
  for (double x = -half + 5.0; x < half; x += 9.0 + 10.0 * u(rng)) {
    const int side = u(rng) < 0.5 ? -1 : 1;
    const Eigen::Vector3d a(x, side * 4.2 - 0.9, 0.0), b(x + 4.4, side * 4.2 + 0.9, 1.5);
    s.boxes.push_back({Eigen::AlignedBox3d(a, b), 10, inst++});
  }
  return s;
}

PointCloud simulate_scan(const Scene& scene, const Eigen::Isometry3d& T_world_lidar,
                         const LidarModel& lidar, std::uint32_t noise_seed) {
  std::mt19937 rng(noise_seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  PointCloud cloud;
  cloud.frame = "lidar";
  const int n_az = static_cast<int>(std::round(360.0 / lidar.azimuth_step_deg));
  cloud.reserve(static_cast<std::size_t>(n_az) * lidar.beams, true, false, true);
  const Eigen::Vector3d o = T_world_lidar.translation();
  const Eigen::Matrix3d R = T_world_lidar.linear();
  for (int a = 0; a < n_az; ++a) {
    const double az = lie::rad(a * lidar.azimuth_step_deg);
    for (int b = 0; b < lidar.beams; ++b) {
      const double el = lie::rad(lidar.min_elevation_deg +
                                 (lidar.max_elevation_deg - lidar.min_elevation_deg) * b /
                                     std::max(1, lidar.beams - 1));
      const Eigen::Vector3d d_l(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
      const auto hit = cast_ray(scene, o, R * d_l, lidar.max_range_m);
      if (!hit) continue;
      const double r = hit->range + (lidar.range_noise_m > 0 ? lidar.range_noise_m * noise(rng) : 0);
      cloud.xyz.push_back((r * d_l).cast<float>());
      cloud.intensity.push_back(static_cast<float>(std::abs(d_l.z())));
      cloud.label.push_back(hit->label);
      cloud.ring.push_back(static_cast<std::uint16_t>(b));
    }
  }
  return cloud;
}

}  // namespace ndtkit::sim
