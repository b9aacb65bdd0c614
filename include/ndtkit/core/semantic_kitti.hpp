// SPDX-License-Identifier: BSD-3-Clause
// The SemanticKITTI label vocabulary (semantic-kitti.yaml of the SemanticKITTI API): the class
// ids every module speaks (labelled scans, the simulator's world, EA-NDT groups, the geometric
// labeller's classes, the map file's label vectors), and the class sets the modules share.
#pragma once

#include <cstdint>
#include <string_view>

namespace ndtkit::semantic_kitti {

inline constexpr std::uint16_t unlabeled = 0, outlier = 1;
inline constexpr std::uint16_t car = 10, bicycle = 11, bus = 13, motorcycle = 15, on_rails = 16,
                               truck = 18, other_vehicle = 20;
inline constexpr std::uint16_t person = 30, bicyclist = 31, motorcyclist = 32;
inline constexpr std::uint16_t road = 40, parking = 44, sidewalk = 48, other_ground = 49;
inline constexpr std::uint16_t building = 50, fence = 51, other_structure = 52, lane_marking = 60;
inline constexpr std::uint16_t vegetation = 70, trunk = 71, terrain = 72, pole = 80;
inline constexpr std::uint16_t traffic_sign = 81, other_object = 99;
inline constexpr std::uint16_t moving_car = 252, moving_bicyclist = 253, moving_person = 254,
                               moving_motorcyclist = 255, moving_on_rails = 256, moving_bus = 257,
                               moving_truck = 258, moving_other_vehicle = 259;

/// Classes that never enter a map: outliers (e.g. snow and rain returns), vehicles and people
/// (10-32) and every moving-* class (252-259).
constexpr bool is_transient(std::uint16_t c) {
  return c == outlier || (c >= car && c <= motorcyclist) ||
         (c >= moving_car && c <= moving_other_vehicle);
}

/// Ground classes: road, parking, sidewalk, other-ground, lane-marking, terrain.
constexpr bool is_ground(std::uint16_t c) {
  return c == road || c == parking || c == sidewalk || c == other_ground || c == lane_marking ||
         c == terrain;
}

/// The class's name in semantic-kitti.yaml ("road", "moving-car"), or "" for an unknown id.
constexpr std::string_view name(std::uint16_t c) {
  switch (c) {
    case unlabeled:
      return "unlabeled";
    case outlier:
      return "outlier";
    case car:
      return "car";
    case bicycle:
      return "bicycle";
    case bus:
      return "bus";
    case motorcycle:
      return "motorcycle";
    case on_rails:
      return "on-rails";
    case truck:
      return "truck";
    case other_vehicle:
      return "other-vehicle";
    case person:
      return "person";
    case bicyclist:
      return "bicyclist";
    case motorcyclist:
      return "motorcyclist";
    case road:
      return "road";
    case parking:
      return "parking";
    case sidewalk:
      return "sidewalk";
    case other_ground:
      return "other-ground";
    case building:
      return "building";
    case fence:
      return "fence";
    case other_structure:
      return "other-structure";
    case lane_marking:
      return "lane-marking";
    case vegetation:
      return "vegetation";
    case trunk:
      return "trunk";
    case terrain:
      return "terrain";
    case pole:
      return "pole";
    case traffic_sign:
      return "traffic-sign";
    case other_object:
      return "other-object";
    case moving_car:
      return "moving-car";
    case moving_bicyclist:
      return "moving-bicyclist";
    case moving_person:
      return "moving-person";
    case moving_motorcyclist:
      return "moving-motorcyclist";
    case moving_on_rails:
      return "moving-on-rails";
    case moving_bus:
      return "moving-bus";
    case moving_truck:
      return "moving-truck";
    case moving_other_vehicle:
      return "moving-other-vehicle";
    default:
      return "";
  }
}

}  // namespace ndtkit::semantic_kitti
