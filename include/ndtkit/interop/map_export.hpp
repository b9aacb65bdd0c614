// SPDX-License-Identifier: BSD-3-Clause
// Maps handed on to other tools: an NDT / EA-NDT map's cells as a PCD file with their
// covariances (CloudCompare, PCL), points drawn from the cells (any point-cloud tool, LAS), and
// Autoware's tiled point-cloud map (interop/autoware.hpp).
#pragma once

#include <cstdint>
#include <filesystem>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/map/map_file.hpp"

namespace ndtkit::interop {

/// Every cell as one point of a binary PCD file (PCL's writer), atomically: x y z (its mean),
/// intensity, cov_xx cov_xy cov_xz cov_yy cov_yz cov_zz (m^2), FLOAT32; count, label (EA-NDT:
/// the packed label vector; 0 for NDT) and class (the top SemanticKITTI class), UINT32.
void write_cells_pcd(const std::filesystem::path& path, const map::MapFileContent& map);

/// `per_cell` points drawn from each cell's Gaussian (a fixed seed: the same map gives the same
/// points), each with its cell's intensity and, for an EA-NDT map, its top class as the label.
/// InvalidArgument for per_cell 0.
PointCloud sample_cells(const map::MapFileContent& map, std::size_t per_cell,
                        std::uint64_t seed = 1);

}  // namespace ndtkit::interop
