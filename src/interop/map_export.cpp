// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/interop/map_export.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <Eigen/Cholesky>
#include <cstring>
#include <random>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::interop {

void write_cells_pcd(const std::filesystem::path& path, const map::MapFileContent& m) {
  pcl::PCLPointCloud2 c;
  const auto add = [&](const char* name, std::uint8_t type) {
    pcl::PCLPointField f;
    f.name = name, f.offset = c.point_step, f.datatype = type, f.count = 1;
    c.fields.push_back(f);
    c.point_step += 4;
  };
  for (const char* n :
       {"x", "y", "z", "intensity", "cov_xx", "cov_xy", "cov_xz", "cov_yy", "cov_yz", "cov_zz"})
    add(n, pcl::PCLPointField::FLOAT32);
  for (const char* n : {"count", "label", "class"}) add(n, pcl::PCLPointField::UINT32);
  c.width = static_cast<std::uint32_t>(m.cells.size()), c.height = 1, c.is_dense = true;
  c.row_step = c.point_step * c.width;
  c.data.resize(c.row_step);
  const bool ea = m.info.type == map::MapType::ea_ndt;
  for (std::size_t i = 0; i < m.cells.size(); ++i) {
    const map::StoredCell& s = m.cells[i];
    float f[10] = {float(s.mean.x()), float(s.mean.y()), float(s.mean.z()), s.intensity};
    std::memcpy(f + 4, s.cov.data(), 24);
    const std::uint32_t u[3] = {s.count, ea ? s.label : 0u,
                                ea ? map::unpack_label_vector(s.label).top() : 0u};
    std::memcpy(c.data.data() + i * c.point_step, f, 40);
    std::memcpy(c.data.data() + i * c.point_step + 40, u, 12);
  }
  const std::filesystem::path tmp = io::temporary_path(path, ".pcd");
  std::error_code ec;
  if (pcl::PCDWriter().writeBinary(tmp.string(), c) != 0 ||
      (std::filesystem::rename(tmp, path, ec), ec)) {
    std::filesystem::remove(tmp, ec);
    throw IoError(path.string() + ": cannot write the PCD file");
  }
}

PointCloud sample_cells(const map::MapFileContent& m, std::size_t per_cell, std::uint64_t seed) {
  if (per_cell == 0) throw InvalidArgument("sample_cells: points per cell must be > 0");
  PointCloud out;
  out.frame = m.info.frame;
  const bool ea = m.info.type == map::MapType::ea_ndt;
  out.reserve(m.cells.size() * per_cell, ea);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z;
  for (const map::StoredCell& s : m.cells) {
    // L L^T = covariance (a floor keeps flat cells' factor real).
    const Eigen::Matrix3d P = map::unpack_cov(s.cov) + 1e-12 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d L = P.llt().matrixL();
    for (std::size_t k = 0; k < per_cell; ++k) {
      const Eigen::Vector3d p = s.mean + L * Eigen::Vector3d(z(rng), z(rng), z(rng));
      out.xyz.push_back(p.cast<float>());
      out.intensity.push_back(s.intensity);
      if (ea) out.label.push_back(map::unpack_label_vector(s.label).top());
    }
  }
  return out;
}

}  // namespace ndtkit::interop
