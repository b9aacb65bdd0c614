// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/world_gen.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "ndtkit/sim/labels.hpp"

namespace ndtkit::sim {
namespace {

using Rng = std::mt19937_64;
constexpr double kStep = 2.0;  // strip discretisation along the route, m

double uniform(Rng& r, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(r);
}

bool in_range(const std::vector<double>& range, double frac) {
  return range.size() == 2 && frac >= range[0] && frac < range[1];
}

struct Builder {
  const Scenario& sc;
  Route route;
  World w;
  std::uint16_t next_instance = 1;

  std::uint32_t surface(std::uint16_t semantic, float reflectivity) {
    return w.add_surface({semantic, next_instance++, reflectivity});
  }
  double frac(double s) const { return s / route.length(); }
  bool open(double s) const { return in_range(sc.stretches.open, frac(s)); }
  bool tunnel(double s) const { return in_range(sc.stretches.tunnel, frac(s)); }
  Eigen::Vector3d at(double s, double d, double z) const {
    const Eigen::Vector2d p = route.at(s, d);
    return {p.x(), p.y(), z};
  }
  /// Horizontal strip between lateral offsets d0 < d1 over [s0, s1).
  void ground(double s0, double s1, double d0, double d1, std::uint16_t cls, float refl) {
    for (double s = s0; s < s1; s += 50.0) {  // one instance per 50 m piece
      const std::uint32_t id = surface(cls, refl);
      const double e = std::min(s + 50.0, s1);
      for (double a = s; a < e; a += kStep) {
        const double b = std::min(a + kStep, e);
        w.add_quad(at(a, d0, 0), at(a, d1, 0), at(b, d1, 0), at(b, d0, 0), id);
      }
    }
  }
  /// Vertical strip at lateral offset d from z0 to z1 over [s0, s1).
  void wall(double s0, double s1, double d, double z0, double z1, std::uint32_t id) {
    for (double a = s0; a < s1; a += kStep) {
      const double b = std::min(a + kStep, s1);
      w.add_quad(at(a, d, z0), at(b, d, z0), at(b, d, z1), at(a, d, z1), id);
    }
  }
  void box_at(double s, double d, const Eigen::Vector3d& half, std::uint32_t id) {
    w.add_box(at(s, d, half.z()), half, route.heading(s), id);
  }
};

double road_edge(const RoadLayout& r) { return r.half_width_m() + r.shoulder_m; }

/// Lay out objects of one kind along both sides: spacing exponential with mean 100 / density.
template <typename Place>
void scatter(Rng& rng, double length, double per_100m, Place&& place) {
  if (per_100m <= 0.0) return;
  std::exponential_distribution<double> gap(per_100m / 100.0);
  for (int side : {-1, 1})
    for (double s = gap(rng); s < length; s += gap(rng)) place(s, side);
}

void add_ground(Builder& b) {
  const RoadLayout& r = b.sc.road;
  const double L = b.route.length(), W = r.half_width_m(), E = road_edge(r);
  b.ground(0, L, -E, E, cls::road, 0.15f);
  double d = E;
  if (r.parking_m > 0) {
    b.ground(0, L, d, d + r.parking_m, cls::parking, 0.2f);
    b.ground(0, L, -d - r.parking_m, -d, cls::parking, 0.2f);
    d += r.parking_m;
  }
  if (r.sidewalk_m > 0) {
    b.ground(0, L, d, d + r.sidewalk_m, cls::sidewalk, 0.3f);
    b.ground(0, L, -d - r.sidewalk_m, -d, cls::sidewalk, 0.3f);
    d += r.sidewalk_m;
  }
  b.ground(0, L, d, d + 40.0, cls::terrain, 0.35f);
  b.ground(0, L, -d - 40.0, -d, cls::terrain, 0.35f);
  (void)W;
}

void add_linear_structures(Builder& b, Rng& rng) {
  const ObjectDensities& o = b.sc.objects;
  const double L = b.route.length(), E = road_edge(b.sc.road);
  if (o.guard_rails) {
    for (int side : {-1, 1}) {
      const std::uint32_t id = b.surface(cls::fence, 0.6f);
      for (double s = 0; s < L; s += kStep)
        if (!b.tunnel(s)) b.wall(s, s + kStep, side * (E - 0.3), 0.45, 0.8, id);
    }
  }
  // Noise barriers and fences in pieces of 30-120 m, never in the open stretch or the tunnel.
  const auto pieces = [&](double fraction, double offset, double z1, std::uint16_t c, float refl) {
    if (fraction <= 0) return;
    for (int side : {-1, 1})
      for (double s = uniform(rng, 0, 60); s < L;) {
        const double len = uniform(rng, 30, 120);
        if (uniform(rng, 0, 1) < fraction) {
          const std::uint32_t id = b.surface(c, refl);
          for (double a = s; a < std::min(s + len, L); a += kStep)
            if (!b.open(a) && !b.tunnel(a)) b.wall(a, a + kStep, side * (E + offset), 0, z1, id);
        }
        s += len + uniform(rng, 10, 40);
      }
  };
  pieces(o.noise_barrier_fraction, 3.0, 4.0, cls::other_structure, 0.4f);
  pieces(o.fence_fraction, 7.0, 1.6, cls::fence, 0.3f);
}

void add_tunnel(Builder& b) {
  const auto& t = b.sc.stretches.tunnel;
  if (t.size() != 2) return;
  const double L = b.route.length(), s0 = t[0] * L, s1 = t[1] * L, E = road_edge(b.sc.road) + 0.5;
  const std::uint32_t walls = b.surface(cls::other_structure, 0.35f);
  b.wall(s0, s1, -E, 0, 6.0, walls);
  b.wall(s0, s1, E, 0, 6.0, walls);
  const std::uint32_t roof = b.surface(cls::other_structure, 0.3f);
  for (double a = s0; a < s1; a += kStep) {
    const double e = std::min(a + kStep, s1);
    b.w.add_quad(b.at(a, -E, 6), b.at(a, E, 6), b.at(e, E, 6), b.at(e, -E, 6), roof);
  }
}

double outer_edge(const RoadLayout& r) { return road_edge(r) + r.parking_m + r.sidewalk_m; }

void add_point_objects(Builder& b, Rng& rng, double vegetation_scale) {
  const ObjectDensities& o = b.sc.objects;
  const double L = b.route.length(), E = road_edge(b.sc.road), O = outer_edge(b.sc.road);
  const auto allowed = [&](double s) { return !b.open(s) && !b.tunnel(s); };
  scatter(rng, L, o.poles, [&](double s, int side) {
    if (!allowed(s)) return;
    const Eigen::Vector2d p = b.route.at(s, side * (E + 0.8));
    b.w.add_cylinder(
        {p, uniform(rng, 0.08, 0.14), 0.0, uniform(rng, 7, 10), b.surface(cls::pole, 0.5f)});
  });
  scatter(rng, L, o.sign_posts, [&](double s, int side) {
    if (!allowed(s)) return;
    const double d = side * (E + 1.2), h = uniform(rng, 2.2, 3.0);
    const Eigen::Vector2d p = b.route.at(s, d);
    b.w.add_cylinder({p, 0.04, 0.0, h, b.surface(cls::pole, 0.5f)});
    b.w.add_box(Eigen::Vector3d(p.x(), p.y(), h + 0.35), Eigen::Vector3d(0.03, 0.4, 0.35),
                b.route.heading(s), b.surface(cls::traffic_sign, 0.9f));
  });
  scatter(rng, L, o.trees, [&](double s, int side) {
    if (!allowed(s)) return;
    const double d = side * (O + uniform(rng, 2, 9)), h = uniform(rng, 2.5, 4.0);
    const Eigen::Vector2d p = b.route.at(s, d);
    b.w.add_cylinder({p, uniform(rng, 0.12, 0.3), 0.0, h + 0.5, b.surface(cls::trunk, 0.35f)});
    const double r = uniform(rng, 1.8, 3.0) * vegetation_scale;
    b.w.add_blob(Eigen::Vector3d(p.x(), p.y(), h + r * 0.8), Eigen::Vector3d(r, r, 0.8 * r), 0.15,
                 static_cast<std::uint32_t>(rng()), b.surface(cls::vegetation, 0.45f));
  });
  scatter(rng, L, o.bushes, [&](double s, int side) {
    if (!allowed(s)) return;
    const double d = side * (O + uniform(rng, 1, 12)),
                 r = uniform(rng, 0.5, 1.2) * vegetation_scale;
    const Eigen::Vector2d p = b.route.at(s, d);
    b.w.add_blob(Eigen::Vector3d(p.x(), p.y(), 0.6 * r), Eigen::Vector3d(r, r, 0.7 * r), 0.25,
                 static_cast<std::uint32_t>(rng()), b.surface(cls::vegetation, 0.45f));
  });
}

/// Buildings: the structures that drives may add or remove.
struct Building {
  double s, d, half_len, half_depth, height;
};

std::vector<Building> buildings(const Scenario& sc, const Route& route, Rng& rng) {
  std::vector<Building> out;
  if (sc.objects.buildings <= 0) return out;
  const double O = outer_edge(sc.road), L = route.length();
  // Rows of houses: each one starts where the previous ends plus a random gap, so they never
  // overlap along the road; the mean spacing gives the configured density.
  const double mean_gap = std::max(2.0, 100.0 / sc.objects.buildings - 17.0);
  for (int side : {-1, 1}) {
    for (double s = uniform(rng, 0, 2 * mean_gap); s < L;) {
      const double half_len = uniform(rng, 5, 12), depth = uniform(rng, 4, 7);
      const double off = uniform(rng, 3, 8), height = uniform(rng, 4, 14);
      const double mid = s + half_len, f = mid / L;
      // Keep clear of the hard stretches and of sharp curves (boxes would cut the road).
      const bool curved = std::abs(route.curvature(mid)) * (half_len + depth) > 0.15;
      if (!in_range(sc.stretches.open, f) && !in_range(sc.stretches.tunnel, f) && !curved) {
        out.push_back({mid, side * (O + off + depth), half_len, depth, height});
      }
      s += 2 * half_len + uniform(rng, 0.5, 1.5) * mean_gap;
    }
  }
  return out;
}

void add_parked_cars(Builder& b, Rng& rng) {
  const RoadLayout& r = b.sc.road;
  if (r.parking_m <= 0) return;
  scatter(rng, b.route.length(), b.sc.objects.parked_cars, [&](double s, int side) {
    if (b.tunnel(s)) return;
    b.box_at(s, side * (road_edge(r) + 0.5 * r.parking_m), Eigen::Vector3d(2.2, 0.9, 0.75),
             b.surface(cls::car, 0.7f));
  });
}

}  // namespace

std::uint64_t stream_seed(std::uint32_t seed, std::uint64_t stream) {
  std::seed_seq seq{seed, static_cast<std::uint32_t>(stream),
                    static_cast<std::uint32_t>(stream >> 32)};
  std::uint64_t out[1];
  std::uint32_t words[2];
  seq.generate(words, words + 2);
  out[0] = (static_cast<std::uint64_t>(words[0]) << 32) | words[1];
  return out[0];
}

World generate_static_world(const Scenario& sc, std::size_t drive_index) {
  if (drive_index < sc.drives.size()) {
    const int of = sc.drives[drive_index].changes.scene_of;
    if (of >= 0 && static_cast<std::size_t>(of) != drive_index) {
      return generate_static_world(sc, static_cast<std::size_t>(of));
    }
  }
  Builder b{sc, sc.route(), {}, 1};
  const SceneChanges ch =
      drive_index < sc.drives.size() ? sc.drives[drive_index].changes : SceneChanges{};
  add_ground(b);
  Rng linear(stream_seed(sc.seed, 1)), points(stream_seed(sc.seed, 2)),
      cars(stream_seed(sc.seed, ch.parked_cars_moved ? 100 + drive_index : 3));
  add_linear_structures(b, linear);
  add_tunnel(b);
  add_point_objects(b, points, ch.vegetation_scale);
  add_parked_cars(b, cars);
  // Buildings: the base set minus removed ones plus added ones, both chosen per drive.
  Rng brng(stream_seed(sc.seed, 4));
  std::vector<Building> base = buildings(sc, b.route, brng);
  Rng change(stream_seed(sc.seed, 200 + drive_index));
  std::vector<std::size_t> order(base.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), change);
  std::vector<bool> removed(base.size(), false);
  for (int k = 0; k < ch.structures_removed && k < static_cast<int>(order.size()); ++k)
    removed[order[k]] = true;
  Rng added_rng(stream_seed(sc.seed, 300 + drive_index));
  std::vector<Building> added = buildings(sc, b.route, added_rng);
  added.resize(std::min<std::size_t>(added.size(), std::max(0, ch.structures_added)));
  const auto place = [&](const Building& bd) {
    b.box_at(bd.s, bd.d, Eigen::Vector3d(bd.half_len, bd.half_depth, 0.5 * bd.height),
             b.surface(cls::building, 0.4f));
  };
  for (std::size_t i = 0; i < base.size(); ++i)
    if (!removed[i]) place(base[i]);
  for (const Building& bd : added) place(bd);
  return std::move(b.w);
}

std::vector<Actor> generate_actors(const Scenario& sc, std::size_t drive_index) {
  const SceneChanges ch =
      drive_index < sc.drives.size() ? sc.drives[drive_index].changes : SceneChanges{};
  if (!ch.moving_actors) return {};
  Rng rng(stream_seed(sc.seed, ch.actor_seed > 0 ? 10'000 + ch.actor_seed : 500 + drive_index));
  const Route route = sc.route();
  const RoadLayout& r = sc.road;
  std::vector<Actor> out;
  std::uint16_t inst = 60000;
  for (int i = 0; i < sc.objects.moving_cars; ++i) {
    const int lane = static_cast<int>(uniform(rng, 0, r.lanes_per_direction - 1e-9));
    const bool reverse = uniform(rng, 0, 1) < 0.5;
    const double d = (reverse ? 1 : -1) * (lane + 0.5) * r.lane_width_m;
    const bool truck = uniform(rng, 0, 1) < 0.2;
    out.push_back({{truck ? cls::moving_truck : cls::moving_car, inst++, 0.7f},
                   truck ? Eigen::Vector3d(6, 1.25, 1.7) : Eigen::Vector3d(2.2, 0.9, 0.75),
                   uniform(rng, 0, route.length()),
                   uniform(rng, 8, 25),
                   d,
                   reverse});
  }
  const double sw = road_edge(r) + r.parking_m + 0.5 * r.sidewalk_m;
  for (int i = 0; i < sc.objects.pedestrians; ++i) {
    const bool reverse = uniform(rng, 0, 1) < 0.5;
    const double side = uniform(rng, 0, 1) < 0.5 ? -1 : 1;
    out.push_back({{cls::moving_person, inst++, 0.5f},
                   Eigen::Vector3d(0.25, 0.3, 0.87),
                   uniform(rng, 0, route.length()),
                   uniform(rng, 1.0, 1.8),
                   side * sw,
                   reverse});
  }
  return out;
}

World pose_actors(const Route& route, const std::vector<Actor>& actors, double t,
                  const Eigen::Vector2d* ego_xy) {
  World w;
  for (const Actor& a : actors) {
    const double s = a.s0_m + (a.reverse ? -1 : 1) * a.speed_mps * t;
    const Eigen::Vector2d p = route.at(s, a.lateral_m);
    if (ego_xy && (p - *ego_xy).norm() < a.half_extents.x() + 2.0) continue;
    const double yaw = route.heading(s) + (a.reverse ? std::numbers::pi : 0.0);
    w.add_box(Eigen::Vector3d(p.x(), p.y(), a.half_extents.z()), a.half_extents, yaw,
              w.add_surface(a.surface));
  }
  return w;
}

bool in_tunnel(const Scenario& sc, double s) {
  const Route route = sc.route();
  double f = std::fmod(s, route.length()) / route.length();
  if (f < 0) f += 1.0;
  return in_range(sc.stretches.tunnel, f);
}

}  // namespace ndtkit::sim
