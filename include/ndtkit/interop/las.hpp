// SPDX-License-Identifier: BSD-3-Clause
// ASPRS LAS point files, written and read to the published specification (LAS 1.4 R15): no
// Debian package reads and writes LAS 1.4 without PDAL's whole stack, so this is written by hand.
// The writer writes LAS 1.4, point data record format 6 (30 bytes: int32 x y z scaled, uint16
// intensity, returns, classification, user data, scan angle, point source id, GPS time); the
// reader reads versions 1.0 to 1.4, point formats 0 to 10, uncompressed (not LAZ).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"

namespace ndtkit::interop {

/// ASPRS classification code of a SemanticKITTI class (the table in docs/exports.md): ground
/// classes 2, roads and parking 11, vegetation 5, buildings 6, other classes the user-definable
/// codes from 64, no label 1 (unclassified).
std::uint8_t las_class_of(std::uint16_t semantic_kitti_class);

struct LasPoints {
  std::uint8_t version_major = 1, version_minor = 4;
  std::uint8_t point_format = 6;
  std::uint16_t record_bytes = 30;
  std::string system_identifier, generating_software;
  Eigen::Vector3d scale = Eigen::Vector3d::Constant(0.001), offset = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> xyz;  ///< scaled and offset, as the file means them
  std::vector<std::uint16_t> intensity;
  std::vector<std::uint8_t> classification;
  std::vector<std::uint8_t> user_data;  ///< the writer: the SemanticKITTI class when below 256
  std::vector<double> gps_time;         ///< empty for formats without it (0, 2)
};

/// Writes `cloud` as LAS 1.4 format 6 (atomically): coordinates in millimetres about the cloud's
/// rounded centre, intensity clamped to 0..65535, classification las_class_of(label), user data
/// the label's class (0 without labels or past 255), GPS time the point's time. InvalidArgument
/// for a point too far from the centre for int32 millimetres (2 147 km).
void write_las(const std::filesystem::path& path, const PointCloud& cloud,
               const std::string& generating_software = "ndtkit");

/// Reads a LAS file; FormatError naming the file and the problem (signature, version, header
/// and record sizes, a LAZ file, point counts beyond the file).
LasPoints read_las(const std::filesystem::path& path);

}  // namespace ndtkit::interop
