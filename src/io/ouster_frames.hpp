// SPDX-License-Identifier: BSD-3-Clause
// Ouster lidar packets in stream order, from a capture or a recorded topic, grouped into frames
// by their frame id: the index of where each frame starts, and a frame's fields. Internal to
// ndtkit_io.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ndtkit/io/ouster_pcap.hpp"

namespace ndtkit::io::detail {

class OusterFrameIndexer {
 public:
  explicit OusterFrameIndexer(const OusterMetadata& metadata) : m_(metadata) {}
  /// The next packet at stream position `position`, received at `host_s` (the recorder's clock,
  /// seconds since 1970). False, and counted as malformed, when it is no lidar packet of the
  /// metadata's profile.
  bool add(std::int64_t position, std::span<const std::uint8_t> packet, double host_s);
  /// The frames covering at least `min_share` of the column window (the others are counted as
  /// partial) and the summary's figures.
  std::vector<OusterFrameRef> finish(double min_share, OusterStreamSummary& summary);

 private:
  const OusterMetadata& m_;
  std::vector<OusterFrameRef> all_;
  std::vector<bool> seen_;             ///< the current frame's columns
  std::vector<OusterColumn> columns_;  ///< the last packet's, reused
  std::size_t n_ = 0;
};

/// Folds the packets of frame `ref` (those of its frame id, in order) into its fields.
class OusterFrameBuilder {
 public:
  OusterFrameBuilder(const OusterMetadata& metadata, const OusterFrameRef& ref)
      : m_(metadata), ref_(ref), frame_(metadata) {}
  /// The next packet of the stream from ref.position on; false once the frame's packets are in.
  bool add(std::span<const std::uint8_t> packet);
  bool complete() const { return taken_ >= ref_.packets; }
  OusterFrame& frame() { return frame_; }

 private:
  const OusterMetadata& m_;
  const OusterFrameRef& ref_;
  OusterFrame frame_;
  std::size_t taken_ = 0;
};

}  // namespace ndtkit::io::detail
