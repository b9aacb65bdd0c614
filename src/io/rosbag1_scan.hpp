// SPDX-License-Identifier: BSD-3-Clause
// A ROS 1 bag read record by record, without its index: for bags that librosbag cannot open
// (cut short, the index lost or damaged). Internal to ndtkit_io.
#pragma once

#include <filesystem>
#include <memory>

#include "ndtkit/io/bag.hpp"

namespace ndtkit::io::detail {

/// The connections and messages of the bag's records up to the first damage, which warnings()
/// names with its file offset; `why` (librosbag's refusal) is said there too. FormatError naming
/// the file when not even one connection is read.
std::unique_ptr<BagReader> scan_rosbag1(const std::filesystem::path& path, const std::string& why);

}  // namespace ndtkit::io::detail
