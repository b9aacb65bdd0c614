// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/scan_source.hpp"

#include <fmt/format.h>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/kitti.hpp"

namespace ndtkit::io {

std::string ScanSource::scan_name(std::size_t i) const {
  return fmt::format("{} scan {}", name(), i);
}

double ScanSource::stamp(std::size_t i) const {
  const std::optional<double> t = recorded_stamp(i);
  return t ? *t : sweep_period_s() * static_cast<double>(i);
}

std::vector<double> ScanSource::stamps() const {
  std::vector<double> t(size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = stamp(i);
  return t;
}

std::vector<Eigen::Isometry3d> ScanSource::lidar_poses() const {
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(size());
  for (std::size_t i = 0; i < size(); ++i) poses.push_back(T_lidar0_lidar(i));
  return poses;
}

WithPoses::WithPoses(const ScanSource& base, std::vector<Eigen::Isometry3d> T_lidar0_lidar,
                     const std::string& origin)
    // The aliasing constructor: a pointer to `base` that owns nothing.
    : WithPoses(std::shared_ptr<const ScanSource>(std::shared_ptr<void>(), &base),
                std::move(T_lidar0_lidar), origin) {}

WithPoses::WithPoses(std::shared_ptr<const ScanSource> base,
                     std::vector<Eigen::Isometry3d> T_lidar0_lidar, const std::string& origin)
    : base_(std::move(base)), poses_(std::move(T_lidar0_lidar)) {
  if (!base_) throw InvalidArgument("WithPoses: no base source");
  if (poses_.size() != base_->size()) {
    throw InvalidArgument(fmt::format("{}: {} poses for the {} scans of {}", origin, poses_.size(),
                                      base_->size(), base_->name()));
  }
}

}  // namespace ndtkit::io
