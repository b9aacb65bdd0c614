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

/// What librosbag would find wrong with the records it reads when it opens the bag and reads its
/// chunks: the bag header, the index (connection and chunk info records), each chunk's header
/// and the index data after it, every length inside the file and every size it allocates for
/// plausible. Empty when they are sound. librosbag allocates what these lengths say before it
/// checks them against the file, so a bag is only given to it once this passes.
std::string check_rosbag1_index(const std::filesystem::path& path);

}  // namespace ndtkit::io::detail
