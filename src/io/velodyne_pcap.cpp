// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/velodyne_pcap.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "pcap_reader.hpp"
#include "velodyne_sweeps.hpp"

namespace ndtkit::io {

namespace {

/// The data packets of a capture in order, with the sensor's clock unwrapped over the hour. The
/// index and every scan() read packets through this one filter, so both see the same packets.
class DataPackets {
 public:
  DataPackets(detail::PcapReader& reader, const VelodynePcapConfig& config,
              VelodyneStreamSummary* summary)
      : reader_(reader), config_(config), summary_(summary) {}

  /// The next accepted data packet: true, or false at the end or damage.
  bool next(detail::PcapRecord& rec, VelodynePacketHeader& header, double& device_us) {
    while (reader_.next(rec)) {
      if (summary_) ++summary_->records;
      if (!rec.udp) {
        count_other();
        continue;
      }
      if (rec.dst_port == config_.position_port) {
        if (summary_) ++summary_->position_packets;
        continue;
      }
      if (rec.dst_port != config_.data_port) {
        count_other();
        continue;
      }
      const std::optional<VelodynePacketHeader> h = parse_velodyne_header(rec.payload);
      if (!h) {
        malformed(rec, fmt::format("{} B, no Velodyne data packet", rec.payload.size()));
        continue;
      }
      const std::optional<double> t = clock_.unwrap(h->timestamp_us);
      if (!t) {
        malformed(rec,
                  fmt::format("its time {} us does not follow the last packet's", h->timestamp_us));
        continue;
      }
      header = *h;
      device_us = *t;
      if (summary_) ++summary_->data_packets;
      return true;
    }
    return false;
  }

 private:
  void count_other() {
    if (summary_) ++summary_->other_packets;
  }
  void malformed(const detail::PcapRecord& rec, const std::string& why) {
    if (!summary_) return;
    if (summary_->malformed_packets++ == 0)
      summary_->first_malformed = fmt::format("offset {}: {}", rec.offset, why);
  }

  detail::PcapReader& reader_;
  const VelodynePcapConfig& config_;
  VelodyneStreamSummary* summary_;
  detail::DeviceClock clock_;
};

}  // namespace

VelodynePcap::VelodynePcap(std::filesystem::path path, VelodynePcapConfig config)
    : LidarCapture(std::move(path), "Velodyne"), config_(std::move(config)) {
  index();
}

void VelodynePcap::index() {
  detail::PcapReader reader(path_);
  DataPackets packets(reader, config_, &summary_);
  detail::SweepIndexer indexer(config_.scan_phase_deg);
  detail::PcapRecord rec;
  VelodynePacketHeader h;
  double device_us = 0;
  while (packets.next(rec, h, device_us)) indexer.add(rec.offset, h, device_us, rec.time_s);
  summary_.damage = reader.damage();
  if (summary_.data_packets == 0 && summary_.damage.empty() && summary_.other_packets > 0)
    throw FormatError(fmt::format(
        "{}: no Velodyne data packet on UDP port {} ({} other packets; an Ouster capture is "
        "read with its sensor's metadata JSON, beside it or given with --lidar-calibration)",
        path_.string(), config_.data_port, summary_.other_packets));
  sweeps_ =
      indexer.finish(config_, fmt::format("{} (UDP port {})", path_.string(), config_.data_port),
                     summary_, calibration_);
}

PointCloud VelodynePcap::scan(std::size_t i, ReadReport* report) const {
  const VelodyneSweep& s = sweeps_.at(i);
  detail::PcapReader reader(path_);
  reader.seek(s.position);
  DataPackets packets(reader, config_, nullptr);
  // The sweep's packets: a few hundred of 1206 bytes.
  std::vector<std::array<std::uint8_t, kVelodynePacketBytes>> payloads;
  std::vector<detail::SweepPacket> list;
  payloads.reserve(s.packets);
  detail::PcapRecord rec;
  VelodynePacketHeader h;
  double t = 0;
  while (payloads.size() < s.packets && packets.next(rec, h, t)) {
    payloads.emplace_back();
    std::copy(rec.payload.begin(), rec.payload.end(), payloads.back().begin());
    list.push_back({payloads.back(), t});
  }
  if (payloads.size() < s.packets)
    throw IoError(fmt::format("{}: sweep {} ends early ({})", path_.string(), i, reader.damage()));
  PointCloud cloud = detail::decode_sweep(list, s, calibration_, summary_.return_mode);
  if (report) *report = ReadReport{cloud.size(), 0, 0};
  return cloud;
}

std::optional<double> VelodynePcap::recorded_stamp(std::size_t i) const {
  return sweeps_.at(i).stamp_s;
}

DriveSummary VelodynePcap::summary() const {
  DriveSummary d{"velodyne pcap", to_string(summary_.model), {}, {}, {}};
  d.facts = {{"return_mode", to_string(summary_.return_mode)},
             {"product_id", fmt::format("0x{:02x}", summary_.product_id)},
             {"calibration",
              config_.calibration.empty() ? "published table" : config_.calibration.string()}};
  d.figures = {{"records", double(summary_.records)},
               {"data_packets", double(summary_.data_packets)},
               {"position_packets", double(summary_.position_packets)},
               {"other_packets", double(summary_.other_packets)},
               {"malformed_packets", double(summary_.malformed_packets)},
               {"partial_sweeps", double(summary_.partial_sweeps)},
               {"packet_interval_us", summary_.packet_interval_us}};
  if (sweeps_.empty())
    d.warnings.push_back(
        fmt::format("{}: no complete turn of the sensor ({} partial sweeps of less than {} deg)",
                    path_.string(), summary_.partial_sweeps, config_.min_sweep_deg));
  for (std::string& w : packet_stream_warnings(
           path_.string(), summary_.damage, summary_.malformed_packets, summary_.first_malformed))
    d.warnings.push_back(std::move(w));
  if (!config_.model && summary_.product_id == 0x21 && summary_.model == VelodyneModel::vlp16)
    d.warnings.push_back(
        fmt::format("{}: product id 0x21 (HDL-32E) with the VLP-16's packet spacing "
                    "({:.0f} us): read as a VLP-16",
                    path_.string(), summary_.packet_interval_us));
  return d;
}

}  // namespace ndtkit::io
