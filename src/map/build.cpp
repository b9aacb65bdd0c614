// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/map/build.hpp"

#include <tsl/robin_map.h>

#include <cmath>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/voxel_key.hpp"

namespace ndtkit::map {

PointCloud without_transient(const PointCloud& scan) {
  if (!scan.has_labels()) return scan;
  std::vector<std::uint8_t> keep(scan.size());
  for (std::size_t i = 0; i < scan.size(); ++i)
    keep[i] = !semantic_kitti::is_transient(Label::semantic(scan.label[i]));
  return select(scan, keep);
}

PointCloud load_map_scan(const io::ScanSource& seq, std::size_t f, const ScanFilter& filter,
                         io::ReadReport* read) {
  PointCloud scan = seq.scan(f, read);
  if (filter.weather_filter) scan = filters::dror_filter(scan, filter.dror);
  const Isometry3d& T = seq.T_lidar0_lidar(f);
  if (scan.has_time() && seq.size() > 1) {
    const bool last = f + 1 >= seq.size();
    const std::size_t g = last ? f - 1 : f + 1;
    // Motion from this sweep start to the neighbour's, as T_f^-1 T_g (forward in time).
    const Isometry3d step =
        last ? seq.T_lidar0_lidar(g).inverse() * T : T.inverse() * seq.T_lidar0_lidar(g);
    const double dt = std::abs(seq.stamp(std::max(f, g)) - seq.stamp(std::min(f, g)));
    const double k_sweep = dt > 0.0 ? filter.sweep_period_s / dt : 1.0;
    deskew(scan, lie::se3_exp(lie::se3_log(step) * k_sweep), filter.sweep_period_s);
  }
  const bool labels = scan.has_labels();
  PointCloud out;
  out.frame = "lidar0";
  out.reserve(scan.size(), labels && filter.keep_labels);
  const double min_r2 = filter.min_range_m * filter.min_range_m;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3d p = scan.xyz[i].cast<double>();
    if (p.squaredNorm() < min_r2) continue;
    if (labels && filter.drop_transient &&
        semantic_kitti::is_transient(Label::semantic(scan.label[i]))) {
      continue;
    }
    out.xyz.push_back((T * p).cast<float>());
    out.intensity.push_back(scan.intensity[i]);
    if (labels && filter.keep_labels) out.label.push_back(scan.label[i]);
  }
  return out;
}

namespace {

/// Which sample voxels hold a sample already: one 512-bit mask per block of 8 x 8 x 8 sample
/// voxels. Written by hand: 64 B per 0.8 m block at 10 cm samples, where a hash set of the
/// sample voxels costs about 40 B per sample (tens of them per block of surface).
class SampleMask {
 public:
  explicit SampleMask(double sample_m) : inv_sample_(1.0 / sample_m) {}

  /// True the first time the sample voxel of p is claimed.
  bool claim(const Eigen::Vector3d& p) {
    const VoxelCoord s = voxel_coord(p, inv_sample_);
    if (!voxel_in_range(s)) return false;
    // Arithmetic shifts floor negative coordinates too: block = s >> 3, offset = s & 7.
    const VoxelCoord block(s.x() >> 3, s.y() >> 3, s.z() >> 3);
    const auto [it, inserted] = index_.try_emplace(pack_voxel(block), bits_.size());
    if (inserted) bits_.resize(bits_.size() + kWords, 0);
    const unsigned bit = ((s.z() & 7) << 6) | ((s.y() & 7) << 3) | (s.x() & 7);
    std::uint64_t& word = bits_[it->second + bit / 64];
    const std::uint64_t mask = std::uint64_t{1} << (bit % 64);
    if (word & mask) return false;
    word |= mask;
    return true;
  }

 private:
  static constexpr std::size_t kWords = 8;  // 512 bits
  double inv_sample_;
  tsl::robin_map<std::uint64_t, std::size_t, VoxelKeyHash> index_;
  std::vector<std::uint64_t> bits_;
};

}  // namespace

NdtMap build_ndt_map(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                     const NdtMapConfig& config, const ScanFilter& scan_filter, int num_threads,
                     BuildReport* report, const Progress& progress) {
  config.validate();
  NdtMap map(config, "lidar0");
  ScanFilter filter = scan_filter;
  filter.keep_labels = false;
  if (config.sample_voxel_m > 0.0) {
    // Each scan is averaged into sample voxels in parallel; in frame order, a sample enters the
    // map only if no earlier scan sampled its voxel. Offset copies of a surface (poses that
    // disagree with the scans) then count by their area, and the scan that passed closest no
    // longer outweighs the rest by its point density.
    SampleMask mask(config.sample_voxel_m);
    accumulate_map_scans(
        seq, frames, filter, num_threads,
        [&](const PointCloud& cloud) { return voxel_downsample(cloud, config.sample_voxel_m); },
        [&](PointCloud&& samples) {
          for (std::size_t i = 0; i < samples.size(); ++i) {
            const Eigen::Vector3d p = samples.xyz[i].cast<double>();
            if (mask.claim(p)) map.insert_point(p, samples.intensity[i]);
          }
        },
        report, progress);
    return map;
  }
  accumulate_map_scans(
      seq, frames, filter, num_threads,
      [&](const PointCloud& cloud) {
        NdtMap part(config, "lidar0");
        for (std::size_t i = 0; i < cloud.size(); ++i) {
          part.insert_point(cloud.xyz[i].cast<double>(), cloud.intensity[i]);
        }
        return part;
      },
      [&](NdtMap&& part) { map.merge(part); }, report, progress);
  return map;
}

}  // namespace ndtkit::map
