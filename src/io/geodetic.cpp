// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/geodetic.hpp"

#include <fmt/format.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {

bool is_valid(const Geodetic& g) {
  return std::isfinite(g.latitude_deg) && std::isfinite(g.longitude_deg) &&
         std::isfinite(g.altitude_m) && std::abs(g.latitude_deg) <= 90.0 &&
         std::abs(g.longitude_deg) <= 180.0 && std::abs(g.altitude_m) <= 1e5;
}

Geodetic parse_geodetic(const std::string& text, const std::string& what) {
  std::string s = text;
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  Geodetic g;
  std::string rest;
  if (!(in >> g.latitude_deg >> g.longitude_deg >> g.altitude_m) || (in >> rest) || !is_valid(g)) {
    throw InvalidArgument(fmt::format(
        "{}: expected \"LAT LON ALT\" (deg within +-90, deg within +-180, m), not \"{}\"", what,
        text));
  }
  return g;
}

std::string to_string(const Geodetic& g) {
  return fmt::format("{} {} {}", g.latitude_deg, g.longitude_deg, g.altitude_m);
}

struct LocalEnu::Impl {
  GeographicLib::LocalCartesian frame;
};

LocalEnu::LocalEnu(const Geodetic& origin) : origin_(origin) {
  if (!is_valid(origin))
    throw InvalidArgument("geodetic origin " + to_string(origin) + " is not a position on Earth");
  impl_ = std::make_unique<Impl>(Impl{
      GeographicLib::LocalCartesian(origin.latitude_deg, origin.longitude_deg, origin.altitude_m)});
}

LocalEnu::~LocalEnu() = default;
LocalEnu::LocalEnu(const LocalEnu& other)
    : origin_(other.origin_), impl_(std::make_unique<Impl>(*other.impl_)) {}
LocalEnu& LocalEnu::operator=(const LocalEnu& other) {
  if (this != &other) origin_ = other.origin_, impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}

Eigen::Vector3d LocalEnu::to_enu(const Geodetic& g) const {
  Eigen::Vector3d p;
  impl_->frame.Forward(g.latitude_deg, g.longitude_deg, g.altitude_m, p.x(), p.y(), p.z());
  return p;
}

Geodetic LocalEnu::to_geodetic(const Eigen::Vector3d& enu) const {
  Geodetic g;
  impl_->frame.Reverse(enu.x(), enu.y(), enu.z(), g.latitude_deg, g.longitude_deg, g.altitude_m);
  return g;
}

}  // namespace ndtkit::io
