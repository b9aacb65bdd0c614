// SPDX-License-Identifier: BSD-3-Clause
// PCD (ascii, binary, binary_compressed) and PLY point clouds, read and written with PCL's io.
// PCL stays inside the .cpp: this header does not include it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/io/kitti.hpp"

namespace ndtkit::io {

enum class PcdEncoding { ascii, binary, binary_compressed };

struct CloudReadReport : ReadReport {
  /// Fields present in the file that ndtkit does not use (documented drop, e.g. "normal_x").
  std::vector<std::string> ignored_fields;
  /// Labels that are no label id (negative, fractional, beyond 32 bits; -1 is a common
  /// "unlabelled") read as 0, unlabelled; rings that are no ring number (beyond 16 bits) read as 0.
  std::size_t invalid_labels = 0, invalid_rings = 0;
};

/// Reads x, y, z (required), intensity (or scalar_intensity / scalar_Intensity), label, time
/// (or t / timestamp) and ring when present. Points that are not finite once stored as floats
/// (NaN, inf, or a FLOAT64 beyond float range) are dropped and counted. The header is checked
/// before PCL parses the file: a PCD's ASCII data holds numbers only (no header keyword after
/// DATA), a PLY's elements fit in the file's bytes and have properties.
PointCloud read_pcd(const std::filesystem::path& path, CloudReadReport* report = nullptr);
PointCloud read_ply(const std::filesystem::path& path, CloudReadReport* report = nullptr);
/// Text columns (.xyz, .csv): one point per line, numbers separated by blanks, commas or
/// semicolons; lines starting with # or // are comments. A first line of names says which column
/// is which (x, y, z required; intensity / i / reflectivity, time / t / timestamp, label, ring;
/// others ignored and listed), else the columns are x y z [intensity]. FormatError naming the file
/// and line for a short row or a token that is no number; non-finite points are dropped and
/// counted.
PointCloud read_text_cloud(const std::filesystem::path& path, CloudReadReport* report = nullptr);
/// Dispatches on the extension: .pcd, .ply, .bin (KITTI), .xyz or .csv (text).
PointCloud read_cloud(const std::filesystem::path& path, CloudReadReport* report = nullptr);

/// Writes x y z intensity (+ label, time, ring when present); atomically.
void write_pcd(const std::filesystem::path& path, const PointCloud& cloud,
               PcdEncoding encoding = PcdEncoding::binary);
void write_ply(const std::filesystem::path& path, const PointCloud& cloud);

/// Binary PLY of points coloured by an integer id (a fixed colour per id; id < 0 is grey) with
/// the id as a property `id`: the stage dumps of EA-NDT building. Atomically written.
void write_id_ply(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& xyz,
                  const std::vector<std::int32_t>& ids);

}  // namespace ndtkit::io
