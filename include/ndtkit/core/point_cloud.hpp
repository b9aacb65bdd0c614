// SPDX-License-Identifier: BSD-3-Clause
// A lidar point cloud stored as parallel arrays. Optional channels (label, time, ring) are empty
// when absent, so a 128-beam scan without them costs exactly 16 bytes per point.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ndtkit {

using Vec3f = Eigen::Vector3f;
using Vec3d = Eigen::Vector3d;
using Mat3d = Eigen::Matrix3d;
using Isometry3d = Eigen::Isometry3d;

/// SemanticKITTI label: semantic class in the low 16 bits, instance id in the high 16 bits.
struct Label {
  static constexpr std::uint16_t semantic(std::uint32_t raw) { return raw & 0xFFFFu; }
  static constexpr std::uint16_t instance(std::uint32_t raw) { return raw >> 16; }
  static constexpr std::uint32_t pack(std::uint16_t semantic, std::uint16_t instance) {
    return static_cast<std::uint32_t>(semantic) | (static_cast<std::uint32_t>(instance) << 16);
  }
};

/// Points in the frame named by `frame` (e.g. "lidar", "map").
struct PointCloud {
  std::string frame = "lidar";
  std::vector<Vec3f> xyz;            ///< metres
  std::vector<float> intensity;      ///< sensor units; same length as xyz
  std::vector<std::uint32_t> label;  ///< optional: SemanticKITTI raw label per point
  std::vector<float> time;           ///< optional: seconds relative to the scan stamp
  std::vector<std::uint16_t> ring;   ///< optional: beam index

  std::size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool has_labels() const { return !label.empty(); }
  bool has_time() const { return !time.empty(); }
  bool has_ring() const { return !ring.empty(); }

  void reserve(std::size_t n, bool labels = false, bool times = false, bool rings = false);
  /// Appends point `i` of `other` (which must carry the same optional channels).
  void push_back_from(const PointCloud& other, std::size_t i);
  /// Throws InvalidArgument if a channel's length disagrees with xyz.
  void check_consistent() const;
};

/// Returns `cloud` with every point mapped by T_out_in; the frame becomes `out_frame`.
PointCloud transformed(const PointCloud& cloud, const Isometry3d& T_out_in,
                       const std::string& out_frame);

/// Keeps the points whose index satisfies `keep[i] != 0`; all channels follow.
PointCloud select(const PointCloud& cloud, const std::vector<std::uint8_t>& keep);

/// Motion compensation in place: moves every point into the sweep-start frame, assuming the sensor
/// moved by T_start_end (start of the sweep to its end, `period_s` later) at constant velocity,
/// SE(3) interpolated by each point's `time`, which becomes 0. A cloud without per-point times is
/// left as it is. Large clouds are done in parts on `num_threads` threads, with the same result
/// for any count.
void deskew(PointCloud& cloud, const Isometry3d& T_start_end, double period_s, int num_threads = 1);

/// A deskewed copy of `cloud` (see deskew).
PointCloud deskewed(const PointCloud& cloud, const Isometry3d& T_start_end, double period_s);

/// Averaging voxel filter: one point per occupied voxel of size `voxel_m` (mean position and
/// intensity; label, time and ring of the first point in the voxel). Deterministic order.
PointCloud voxel_downsample(const PointCloud& cloud, double voxel_m);

}  // namespace ndtkit
