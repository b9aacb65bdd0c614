// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/core/point_cloud.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tsl/robin_map.h>

#include <algorithm>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/threads.hpp"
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
  const auto n = static_cast<std::size_t>(
      std::count_if(keep.begin(), keep.end(), [](std::uint8_t k) { return k != 0; }));
  PointCloud out;
  out.frame = cloud.frame;
  // Channel by channel, without a branch: every point is written to the next free slot, which
  // only a kept point takes (one slot more than kept, dropped at the end).
  const auto compact = [&](const auto& in, auto& to) {
    if (in.empty()) return;
    to.resize(n + 1);
    std::size_t j = 0;
    for (std::size_t i = 0; i < in.size(); ++i) {
      to[j] = in[i];
      j += keep[i] != 0;
    }
    to.resize(n);
  };
  compact(cloud.xyz, out.xyz);
  compact(cloud.intensity, out.intensity);
  compact(cloud.label, out.label);
  compact(cloud.time, out.time);
  compact(cloud.ring, out.ring);
  return out;
}

void deskew(PointCloud& cloud, const Isometry3d& T_start_end, double period_s, int num_threads) {
  if (!cloud.has_time()) return;
  if (!(period_s > 0.0)) throw InvalidArgument("deskew: period must be > 0");
  cloud.check_consistent();  // a short time channel would be read past its end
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
  const double scale = kSteps / period_s;
  // Each point on its own, so parts on several threads give the same cloud as one.
  const auto part = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const double u = cloud.time[i] * scale;  // in table steps
      const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
      if (u >= 0.0 && u <= kSteps) {
        const int k = std::min(static_cast<int>(u), kSteps - 1);
        const double a = u - k;
        cloud.xyz[i] = ((1.0 - a) * (table[k] * p) + a * (table[k + 1] * p)).cast<float>();
      } else {  // a time outside the sweep (clock jitter): the exact map
        cloud.xyz[i] = (lie::se3_exp(xi * (cloud.time[i] / period_s)) * p).cast<float>();
      }
      cloud.time[i] = 0.0f;
    }
  };
  // Parts of the source NDT's size (registration/source.cpp); a smaller cloud stays on one thread.
  constexpr std::size_t kPartPoints = 32768;
  if (num_threads <= 1 || cloud.size() <= kPartPoints) return part(0, cloud.size());
  tbb::task_arena arena(std::min(num_threads, kMaxThreads));
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), kPartPoints),
                      [&](const tbb::blocked_range<std::size_t>& r) { part(r.begin(), r.end()); });
  });
}

PointCloud deskewed(const PointCloud& cloud, const Isometry3d& T_start_end, double period_s) {
  PointCloud out = cloud;
  deskew(out, T_start_end, period_s);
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
  acc.reserve(cloud.size() / 2 + 16);
  // A scan's neighbours in memory are mostly neighbours in space: the previous point's voxel is
  // checked before the hash table.
  std::uint64_t last_key = ~std::uint64_t{0};
  std::uint32_t last = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    const VoxelCoord c = voxel_coord(p, inv);
    if (!voxel_in_range(c)) continue;
    const std::uint64_t key = pack_voxel(c);
    if (key != last_key) {
      auto [it, inserted] = index.try_emplace(key, static_cast<std::uint32_t>(acc.size()));
      if (inserted) acc.push_back({Eigen::Vector3d::Zero(), 0.0, 0, static_cast<std::uint32_t>(i)});
      last_key = key;
      last = it->second;
    }
    Acc& a = acc[last];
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
