// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/lidar_capture.hpp"

#include <fmt/format.h>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io {

std::vector<std::string> packet_stream_warnings(const std::string& name, const std::string& damage,
                                                std::size_t malformed,
                                                const std::string& first_malformed) {
  std::vector<std::string> w;
  if (!damage.empty()) w.push_back(fmt::format("{}: read up to damage at {}", name, damage));
  if (malformed)
    w.push_back(fmt::format("{}: {} malformed packets skipped, the first at {}", name, malformed,
                            first_malformed));
  return w;
}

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
