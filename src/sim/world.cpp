// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/world.hpp"

#include <cmath>
#include <numbers>
#include <random>

namespace ndtkit::sim {

std::uint32_t World::add_surface(const Surface& s) {
  surfaces.push_back(s);
  return static_cast<std::uint32_t>(surfaces.size() - 1);
}

void World::add_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c, std::uint32_t surface) {
  const int i = static_cast<int>(vertices.size());
  vertices.push_back(a.cast<float>());
  vertices.push_back(b.cast<float>());
  vertices.push_back(c.cast<float>());
  triangles.emplace_back(i, i + 1, i + 2);
  triangle_surface.push_back(surface);
}

void World::add_quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                     const Eigen::Vector3d& d, std::uint32_t surface) {
  add_triangle(a, b, c, surface);
  add_triangle(a, c, d, surface);
}

void World::add_box(const Eigen::Vector3d& centre, const Eigen::Vector3d& h, double yaw,
                    std::uint32_t surface) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const auto corner = [&](int i) {
    const Eigen::Vector3d l((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                            (i & 4) ? h.z() : -h.z());
    return Eigen::Vector3d(centre.x() + c * l.x() - s * l.y(), centre.y() + s * l.x() + c * l.y(),
                           centre.z() + l.z());
  };
  static constexpr int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                      {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces)
    add_quad(corner(f[0]), corner(f[1]), corner(f[2]), corner(f[3]), surface);
}

void World::add_blob(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, double roughness,
                     std::uint32_t seed, std::uint32_t surface) {
  // A UV sphere whose radius is modulated by a few random low-order harmonics.
  constexpr int n_lat = 10, n_lon = 16;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 2.0 * std::numbers::pi);
  const double p1 = u(rng), p2 = u(rng), p3 = u(rng);
  const auto point = [&](int i, int j) {
    const double th = std::numbers::pi * i / n_lat, ph = 2.0 * std::numbers::pi * j / n_lon;
    const double r = 1.0 + roughness * (std::sin(3 * ph + p1) * std::sin(2 * th + p2) +
                                        0.5 * std::cos(5 * ph + p3) * std::sin(th));
    return Eigen::Vector3d(centre.x() + radii.x() * r * std::sin(th) * std::cos(ph),
                           centre.y() + radii.y() * r * std::sin(th) * std::sin(ph),
                           centre.z() + radii.z() * r * std::cos(th));
  };
  for (int i = 0; i < n_lat; ++i)
    for (int j = 0; j < n_lon; ++j)
      add_quad(point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1), surface);
}

void World::append(const World& o) {
  const auto s0 = static_cast<std::uint32_t>(surfaces.size());
  const int v0 = static_cast<int>(vertices.size());
  surfaces.insert(surfaces.end(), o.surfaces.begin(), o.surfaces.end());
  vertices.insert(vertices.end(), o.vertices.begin(), o.vertices.end());
  for (std::size_t i = 0; i < o.triangles.size(); ++i) {
    triangles.push_back(o.triangles[i] + Eigen::Vector3i::Constant(v0));
    triangle_surface.push_back(o.triangle_surface[i] + s0);
  }
  for (Cylinder c : o.cylinders) {
    c.surface += s0;
    cylinders.push_back(c);
  }
}

}  // namespace ndtkit::sim
