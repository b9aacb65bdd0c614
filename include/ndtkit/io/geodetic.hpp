// SPDX-License-Identifier: BSD-3-Clause
// Geodetic positions (WGS84) and the local east-north-up frame a drive's map frame is, given by
// its geodetic origin (GeographicLib's LocalCartesian). Two drives of one area put in the same
// origin's frame give maps that agree; a map keeps its origin in its header (map/map_file.hpp).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace ndtkit::io {

/// A WGS84 position: latitude and longitude in degrees, height above the ellipsoid in metres.
struct Geodetic {
  double latitude_deg = 0.0, longitude_deg = 0.0, altitude_m = 0.0;
  bool operator==(const Geodetic&) const = default;
};

/// Whether `g` is a position on Earth: finite, latitude within +-90 deg, longitude within +-180,
/// height within +-100 km.
bool is_valid(const Geodetic& g);

/// "LAT LON ALT" or "LAT,LON,ALT" (deg, deg, m). InvalidArgument naming `what` otherwise.
Geodetic parse_geodetic(const std::string& text, const std::string& what);

/// "LAT LON ALT", each number in the fewest digits that read back to it exactly.
std::string to_string(const Geodetic& g);

/// The east-north-up frame at a geodetic origin (x east, y north, z up, metres).
class LocalEnu {
 public:
  /// InvalidArgument on an origin that is not is_valid().
  explicit LocalEnu(const Geodetic& origin);
  ~LocalEnu();
  LocalEnu(const LocalEnu& other);
  LocalEnu& operator=(const LocalEnu& other);

  const Geodetic& origin() const { return origin_; }
  Eigen::Vector3d to_enu(const Geodetic& g) const;
  Geodetic to_geodetic(const Eigen::Vector3d& enu) const;

 private:
  struct Impl;
  Geodetic origin_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ndtkit::io
