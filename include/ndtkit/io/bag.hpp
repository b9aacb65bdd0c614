// SPDX-License-Identifier: BSD-3-Clause
// Recordings of ROS topics, read message by message: ROS 1 bags (Debian's librosbag-storage),
// rosbag2 folders, their sqlite3 databases (Debian's libsqlite3) and MCAP files. Each message is
// found again by its reference, so a drive over a recording reads a scan when asked and holds only
// the index.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ndtkit/io/ros_messages.hpp"

namespace ndtkit::io {

struct BagTopic {
  std::string name, type;
  RosEncoding encoding = RosEncoding::cdr;
  std::size_t messages = 0;
  bool decodable = true;  ///< CDR or ROS 1 messages (an MCAP channel may hold JSON, protobuf, ...)
};

/// Where a message is: its file and its place in it, and the time it was recorded.
struct BagMessageRef {
  std::int64_t stamp_ns = 0;  ///< the recorder's clock
  std::uint32_t file = 0;
  std::int64_t id = 0;
};

/// Sorts references into recording order (stable: equal stamps keep their file order).
void sort_by_stamp(std::vector<BagMessageRef>& refs);

class BagReader {
 public:
  virtual ~BagReader() = default;
  virtual const std::vector<BagTopic>& topics() const = 0;
  /// The messages of topic `t` (an index of topics()) in the order they were recorded.
  virtual std::vector<BagMessageRef> messages(std::size_t t) const = 0;
  /// The bytes of a message; FormatError naming the file when it cannot be read. Safe to call
  /// from several threads.
  virtual std::vector<std::uint8_t> read(const BagMessageRef& m) const = 0;
  /// The recording, for messages.
  virtual std::string name() const = 0;
  /// What the recording holds besides its topics ("rosbag2 sqlite3", its files).
  virtual std::string kind() const = 0;
  /// Damage the reader stopped at, each a sentence naming the file.
  virtual std::vector<std::string> warnings() const { return {}; }
};

/// A rosbag2 recording: a folder (metadata.yaml's files, or every .db3 or .mcap in it when it has
/// none), one .db3 file or one .mcap file. sqlite3 storage: both table layouts (before and after
/// Humble). FormatError naming the file when it is neither storage.
std::unique_ptr<BagReader> open_rosbag2(const std::filesystem::path& path);

/// A ROS 1 bag (format 2.0; chunks uncompressed, bz2 or lz4), read with Debian's
/// librosbag-storage through the bag's index. A bag librosbag refuses (cut short, its index
/// lost) is read record by record up to the first damage, which warnings() names with its file
/// offset; FormatError naming the file when not even a connection can be read.
std::unique_ptr<BagReader> open_rosbag1(const std::filesystem::path& path);

/// MCAP files of one recording (`name`, for messages), read to the published specification:
/// chunks uncompressed or compressed with zstd or lz4, CRCs checked, indexed from the summary
/// section when there is one, else by scanning the records (up to any damage, which warnings()
/// names). Files are mapped, not read into memory.
std::unique_ptr<BagReader> open_mcap(const std::vector<std::filesystem::path>& files,
                                     const std::string& name);

}  // namespace ndtkit::io
