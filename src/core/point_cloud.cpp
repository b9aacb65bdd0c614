// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/core/point_cloud.hpp"

#include <fmt/format.h>
#include <tsl/robin_map.h>

#include <algorithm>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit {

void PointCloud::reserve(std::size_t n, bool labels, bool times, bool rings) {
  xyz.reserve(n);
  intensity.reserve(n);
  if (labels) label.reserve(n);
  if (times) time.reserve(n);
  if (rings) ring.reserve(n);
}

void PointCloud::push_back_from(const PointCloud& other, std::size_t i) {
  xyz.push_back(other.xyz[i]);
  intensity.push_back(other.intensity[i]);
  if (other.has_labels()) label.push_back(other.label[i]);
  if (other.has_time()) time.push_back(other.time[i]);
  if (other.has_ring()) ring.push_back(other.ring[i]);
}

void PointCloud::check_consistent() const {
  const auto check = [&](std::size_t n, const char* name, bool optional) {
    if ((optional && n == 0) || n == xyz.size()) return;
    throw InvalidArgument(
        fmt::format("point cloud: channel '{}' has {} entries for {} points", name, n, xyz.size()));
  };
  check(intensity.size(), "intensity", false);
  check(label.size(), "label", true);
  check(time.size(), "time", true);
  check(ring.size(), "ring", true);
}

PointCloud transformed(const PointCloud& cloud, const Isometry3d& T_out_in,
                       const std::string& out_frame) {
  PointCloud out = cloud;
  out.frame = out_frame;
  const Eigen::Matrix3f R = T_out_in.rotation().cast<float>();
  const Eigen::Vector3f t = T_out_in.translation().cast<float>();
  for (auto& p : out.xyz) p = R * p + t;
  return out;
}

PointCloud select(const PointCloud& cloud, const std::vector<std::uint8_t>& keep) {
  if (keep.size() != cloud.size()) {
    throw InvalidArgument(
        fmt::format("select: mask has {} entries for {} points", keep.size(), cloud.size()));
  }
  PointCloud out;
  out.frame = cloud.frame;
  out.reserve(cloud.size(), cloud.has_labels(), cloud.has_time(), cloud.has_ring());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (keep[i]) out.push_back_from(cloud, i);
  }
  return out;
}

PointCloud deskewed(const PointCloud& cloud, const Isometry3d& T_start_end, double period_s) {
  if (!cloud.has_time()) return cloud;
  if (!(period_s > 0.0)) throw InvalidArgument("deskewed: period must be > 0");
  // T_start_point = exp(u xi) at sweep fraction u. One exponential per point was most of the
  // localizer's time on 200 k-point scans; the exponential is tabulated at kSteps + 1 fractions
  // instead and the point mapped by both neighbouring poses, blended linearly. Between two
  // entries the pose moves by 1/kSteps of the sweep, so the blend is off by about
  // r (theta / kSteps)^2 / 8: 1e-7 m at 100 m for a 0.1 rad sweep (tested against the exact map).
  // Times outside the sweep take the exact exponential.
  constexpr int kSteps = 1024;
  const lie::Vec6 xi = lie::se3_log(T_start_end);
  std::vector<Isometry3d> table(kSteps + 1);
  for (int k = 0; k <= kSteps; ++k) table[k] = lie::se3_exp(xi * (double(k) / kSteps));
  PointCloud out = cloud;
  const double scale = kSteps / period_s;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double u = cloud.time[i] * scale;  // in table steps
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    if (u >= 0.0 && u <= kSteps) {
      const int k = std::min(static_cast<int>(u), kSteps - 1);
      const double a = u - k;
      out.xyz[i] = ((1.0 - a) * (table[k] * p) + a * (table[k + 1] * p)).cast<float>();
    } else {  // a time outside the sweep (clock jitter): the exact map
      out.xyz[i] = (lie::se3_exp(xi * (cloud.time[i] / period_s)) * p).cast<float>();
    }
    out.time[i] = 0.0f;
  }
  return out;
}

PointCloud voxel_downsample(const PointCloud& cloud, double voxel_m) {
  if (!(voxel_m > 0.0)) throw InvalidArgument("voxel_downsample: voxel size must be > 0");
  struct Acc {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double intensity = 0.0;
    std::uint32_t n = 0;
    std::uint32_t first = 0;
  };
  const double inv = 1.0 / voxel_m;
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index;
  index.reserve(cloud.size() / 4 + 16);
  std::vector<Acc> acc;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    const VoxelCoord c = voxel_coord(p, inv);
    if (!voxel_in_range(c)) continue;
    auto [it, inserted] = index.try_emplace(pack_voxel(c), static_cast<std::uint32_t>(acc.size()));
    if (inserted) acc.push_back({Eigen::Vector3d::Zero(), 0.0, 0, static_cast<std::uint32_t>(i)});
    Acc& a = acc[it->second];
    a.sum += p;
    a.intensity += cloud.intensity[i];
    ++a.n;
  }
  PointCloud out;
  out.frame = cloud.frame;
  out.reserve(acc.size(), cloud.has_labels(), cloud.has_time(), cloud.has_ring());
  for (const Acc& a : acc) {  // voxels in first-seen order: deterministic
    out.push_back_from(cloud, a.first);
    out.xyz.back() = (a.sum / a.n).cast<float>();
    out.intensity.back() = static_cast<float>(a.intensity / a.n);
  }
  return out;
}

}  // namespace ndtkit
