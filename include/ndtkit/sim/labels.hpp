// SPDX-License-Identifier: BSD-3-Clause
// SemanticKITTI class ids (semantic-kitti.yaml) used by the simulated world.
#pragma once

#include <cstdint>

namespace ndtkit::sim::cls {

inline constexpr std::uint16_t unlabeled = 0, outlier = 1;
inline constexpr std::uint16_t car = 10, truck = 18, person = 30;
inline constexpr std::uint16_t road = 40, parking = 44, sidewalk = 48, other_ground = 49;
inline constexpr std::uint16_t building = 50, fence = 51, other_structure = 52, lane_marking = 60;
inline constexpr std::uint16_t vegetation = 70, trunk = 71, terrain = 72, pole = 80;
inline constexpr std::uint16_t traffic_sign = 81;
inline constexpr std::uint16_t moving_car = 252, moving_person = 254, moving_truck = 258;

/// Ground classes (wet-road effects apply to these).
constexpr bool is_ground(std::uint16_t c) {
  return c == road || c == parking || c == sidewalk || c == other_ground || c == lane_marking ||
         c == terrain;
}

}  // namespace ndtkit::sim::cls
