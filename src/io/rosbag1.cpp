// SPDX-License-Identifier: BSD-3-Clause
// ROS 1 bags (format 2.0), read with Debian's librosbag-storage: its index gives every message's
// place, chunks compressed with bz2 or lz4 included. The messages' bytes are decoded by ndtkit's
// ROS 1 deserializer (io/ros_messages.hpp).
#include <fmt/format.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <map>
#include <mutex>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/bag.hpp"
#include "rosbag1_scan.hpp"

namespace ndtkit::io {

namespace {

class Rosbag1 final : public BagReader {
 public:
  explicit Rosbag1(const std::filesystem::path& path) : path_(path) {
    try {
      bag_.open(path.string(), rosbag::bagmode::Read);
      rosbag::View view(bag_);
      std::map<std::string, std::size_t> by_name;
      for (const rosbag::ConnectionInfo* c :
           view.getConnections()) {  // topics without messages too
        if (by_name.emplace(c->topic, topics_.size()).second) {
          topics_.push_back({c->topic, c->datatype, RosEncoding::ros1, 0, true});
          refs_.emplace_back();
        }
      }
      for (const rosbag::MessageInstance& m : view) {
        const auto it = by_name.find(m.getTopic());
        if (it == by_name.end()) continue;
        const ros::Time& t = m.getTime();
        refs_[it->second].push_back(
            {std::int64_t{t.sec} * 1'000'000'000 + t.nsec, 0, std::int64_t(messages_.size())});
        messages_.push_back(m);
      }
    } catch (const std::exception& e) {  // rosbag::BagException and boost's errors
      throw FormatError(fmt::format("{}: ROS 1 bag: {}", path.string(), e.what()));
    }
    for (std::size_t t = 0; t < topics_.size(); ++t) topics_[t].messages = refs_[t].size();
  }

  const std::vector<BagTopic>& topics() const override { return topics_; }
  std::vector<BagMessageRef> messages(std::size_t t) const override { return refs_.at(t); }
  std::vector<std::uint8_t> read(const BagMessageRef& ref) const override {
    std::lock_guard lock(mutex_);  // a Bag reads through one file handle
    try {
      const rosbag::MessageInstance& m = messages_.at(static_cast<std::size_t>(ref.id));
      std::vector<std::uint8_t> out(m.size());
      ros::serialization::OStream s(out.data(), static_cast<std::uint32_t>(out.size()));
      m.write(s);
      return out;
    } catch (const std::exception& e) {
      throw FormatError(fmt::format("{}: message {}: {}", path_.string(), ref.id, e.what()));
    }
  }
  std::string name() const override { return path_.string(); }
  std::string kind() const override { return "ROS 1 bag"; }

 private:
  std::filesystem::path path_;
  rosbag::Bag bag_;
  std::vector<BagTopic> topics_;
  std::vector<std::vector<BagMessageRef>> refs_;
  std::vector<rosbag::MessageInstance> messages_;  ///< each message's connection and index entry
  mutable std::mutex mutex_;
};

}  // namespace

std::unique_ptr<BagReader> open_rosbag1(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path))
    throw IoError(fmt::format("{}: cannot open the ROS 1 bag", path.string()));
  if (const std::string bad = detail::check_rosbag1_index(path); !bad.empty())
    return detail::scan_rosbag1(path, "its index is damaged: " + bad);
  try {
    return std::make_unique<Rosbag1>(path);
  } catch (const FormatError& e) {
    // librosbag reads through the index; without one (a bag cut short) the records are walked.
    std::string why = e.what();
    if (why.starts_with(path.string() + ": ")) why.erase(0, path.string().size() + 2);
    return detail::scan_rosbag1(path, why);
  }
}

}  // namespace ndtkit::io
