// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/lidar_capture.hpp"

#include <fmt/format.h>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {

const Eigen::Isometry3d& LidarCapture::T_lidar0_lidar(std::size_t) const {
  throw InvalidArgument(fmt::format("{}: a capture holds no reference poses", path_.string()));
}

std::vector<GnssFix> LidarCapture::gnss(GnssKind kind, Need need) const {
  if (need == Need::required)
    throw IoError(fmt::format("{}: no {} GNSS solutions in a {} capture", path_.string(),
                              to_string(kind), sensor_));
  return {};
}

std::vector<ImuSample> LidarCapture::imu(Need need) const {
  if (need == Need::required)
    throw IoError(
        fmt::format("{}: no IMU samples read from a {} capture", path_.string(), sensor_));
  return {};
}

}  // namespace ndtkit::io
