// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/ouster_pcap.hpp"

#include <fmt/format.h>

#include "ndtkit/core/error.hpp"
#include "ouster_frames.hpp"
#include "pcap_reader.hpp"

namespace ndtkit::io {

namespace {

/// The lidar packets of a capture in order: those of the profile's size on any port but the
/// IMU's. The index and every scan() read packets through this one filter.
class LidarPackets {
 public:
  LidarPackets(detail::PcapReader& reader, const OusterMetadata& m, OusterStreamSummary* summary)
      : reader_(reader), m_(m), summary_(summary) {}

  bool next(detail::PcapRecord& rec) {
    while (reader_.next(rec)) {
      if (summary_) ++summary_->records;
      if (!rec.udp) {
        if (summary_) ++summary_->other_packets;
      } else if (rec.dst_port == m_.imu_port) {
        if (summary_) ++summary_->imu_packets;
      } else if (rec.payload.size() == m_.packet_bytes()) {
        if (summary_) ++summary_->lidar_packets;
        return true;
      } else if (rec.dst_port == m_.lidar_port) {
        if (summary_ && summary_->malformed_packets++ == 0)
          summary_->first_malformed =
              fmt::format("offset {}: {} B, not the {} B of a {} packet", rec.offset,
                          rec.payload.size(), m_.packet_bytes(), to_string(m_.profile));
      } else if (summary_) {
        ++summary_->other_packets;
      }
    }
    return false;
  }

 private:
  detail::PcapReader& reader_;
  const OusterMetadata& m_;
  OusterStreamSummary* summary_;
};

bool holds_ouster_metadata(const std::filesystem::path& p) {
  try {
    (void)read_ouster_metadata(p);
    return true;
  } catch (const Error&) {
    return false;
  }
}

}  // namespace

std::optional<std::filesystem::path> find_ouster_metadata(const std::filesystem::path& pcap) {
  namespace fs = std::filesystem;
  const fs::path dir = pcap.has_parent_path() ? pcap.parent_path() : fs::path(".");
  const std::string stem = pcap.stem().string();
  if (const fs::path same = dir / (stem + ".json"); fs::exists(same) && holds_ouster_metadata(same))
    return same;
  std::optional<fs::path> best;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string s = e.path().stem().string();
    if (e.path().extension() != ".json" || !stem.starts_with(s)) continue;
    if (best && best->stem().string().size() >= s.size()) continue;
    if (holds_ouster_metadata(e.path())) best = e.path();
  }
  return best;
}

OusterPcap::OusterPcap(std::filesystem::path path, OusterConfig config)
    : LidarCapture(std::move(path), "Ouster"), config_(std::move(config)) {
  if (config_.metadata.empty()) {
    const auto found = find_ouster_metadata(path_);
    if (!found)
      throw FormatError(fmt::format(
          "{}: no Ouster metadata JSON beside the capture (give it with --lidar-calibration)",
          path_.string()));
    config_.metadata = *found;
  }
  metadata_ = read_ouster_metadata(config_.metadata);
  rays_ = ouster_rays(metadata_);
  detail::PcapReader reader(path_);
  LidarPackets packets(reader, metadata_, &summary_);
  detail::OusterFrameIndexer indexer(metadata_);
  detail::PcapRecord rec;
  while (packets.next(rec)) indexer.add(rec.offset, rec.payload, rec.time_s);
  summary_.damage = reader.damage();
  if (summary_.lidar_packets == 0)
    throw FormatError(fmt::format("{}: no {} B lidar packet of {}'s {} profile", path_.string(),
                                  metadata_.packet_bytes(), config_.metadata.string(),
                                  to_string(metadata_.profile)));
  frames_ = indexer.finish(config_.min_frame_share, summary_);
}

OusterFrame OusterPcap::frame(std::size_t i) const {
  const OusterFrameRef& ref = frames_.at(i);
  detail::PcapReader reader(path_);
  reader.seek(ref.position);
  LidarPackets packets(reader, metadata_, nullptr);
  detail::OusterFrameBuilder builder(metadata_, ref);
  detail::PcapRecord rec;
  while (!builder.complete() && packets.next(rec)) builder.add(rec.payload);
  if (!builder.complete())
    throw IoError(fmt::format("{}: frame {} ends early ({})", path_.string(), i, reader.damage()));
  return std::move(builder.frame());
}

PointCloud OusterPcap::scan(std::size_t i, ReadReport* report) const {
  PointCloud cloud = ouster_cloud(frame(i), rays_, config_.cloud);
  if (report) *report = ReadReport{cloud.size(), 0, 0};
  return cloud;
}

std::optional<double> OusterPcap::recorded_stamp(std::size_t i) const {
  return frames_.at(i).stamp_s;
}

DriveSummary OusterPcap::summary() const {
  const OusterMetadata& m = metadata_;
  DriveSummary d{"ouster pcap", m.product_line, {}, {}, {}};
  d.facts = {{"firmware", m.firmware},
             {"profile", to_string(m.profile)},
             {"resolution", fmt::format("{}x{}", m.columns_per_frame, m.pixels_per_column)},
             {"metadata", config_.metadata.string()}};
  d.figures = {{"records", double(summary_.records)},
               {"lidar_packets", double(summary_.lidar_packets)},
               {"imu_packets", double(summary_.imu_packets)},
               {"other_packets", double(summary_.other_packets)},
               {"malformed_packets", double(summary_.malformed_packets)},
               {"partial_frames", double(summary_.partial_frames)}};
  if (frames_.empty())
    d.warnings.push_back(fmt::format("{}: no frame with {:.0f} % of its columns ({} partial)",
                                     path_.string(), 100 * config_.min_frame_share,
                                     summary_.partial_frames));
  for (std::string& w : packet_stream_warnings(
           path_.string(), summary_.damage, summary_.malformed_packets, summary_.first_malformed))
    d.warnings.push_back(std::move(w));
  return d;
}

}  // namespace ndtkit::io
