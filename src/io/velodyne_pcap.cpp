// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/velodyne_pcap.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "pcap_reader.hpp"

namespace ndtkit::io {

namespace {

constexpr double kHour_us = 3600e6;

/// The median of `v` (0 when empty).
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// The data packets of a capture in order, with the sensor's clock unwrapped over the hour. The
/// index and every scan() read packets through this one filter, so both see the same packets.
class DataPackets {
 public:
  DataPackets(detail::PcapReader& reader, const VelodynePcapConfig& config,
              VelodynePcapSummary* summary)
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
      const std::optional<double> t = unwrap(h->timestamp_us);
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
  /// The stamp on the sensor's clock, unwrapped over the hour: a packet comes at most a second
  /// after the last one. A stamp that does not (a damaged packet) is refused, unless three in a
  /// row agree with each other (a recording that paused): then the clock jumps there.
  std::optional<double> unwrap(std::uint32_t raw) {
    const auto step = [](std::uint32_t from, std::uint32_t to) {
      double d = std::fmod(double(to) - double(from), kHour_us);
      if (d < -0.5 * kHour_us) d += kHour_us;
      if (d > 0.5 * kHour_us) d -= kHour_us;
      return d;
    };
    const auto plausible = [](double d) { return d >= 0 && d <= kMaxGap_us; };
    if (!last_) {
      last_ = {raw, double(raw)};
      return last_->second;
    }
    const double d = step(last_->first, raw);
    if (!plausible(d)) {
      agreeing_ = stray_ && plausible(step(*stray_, raw)) ? agreeing_ + 1 : 1;
      stray_ = raw;
      if (agreeing_ < 3) return std::nullopt;
    }
    last_ = {raw, last_->second + (plausible(d) ? d : std::fmod(d + kHour_us, kHour_us))};
    stray_.reset();
    agreeing_ = 0;
    return last_->second;
  }
  void count_other() {
    if (summary_) ++summary_->other_packets;
  }
  void malformed(const detail::PcapRecord& rec, const std::string& why) {
    if (!summary_) return;
    if (summary_->malformed_packets++ == 0)
      summary_->first_malformed = fmt::format("offset {}: {}", rec.offset, why);
  }

  static constexpr double kMaxGap_us = 1e6;
  detail::PcapReader& reader_;
  const VelodynePcapConfig& config_;
  VelodynePcapSummary* summary_;
  std::optional<std::pair<std::uint32_t, double>> last_;  ///< raw and unwrapped stamp
  std::optional<std::uint32_t> stray_;                    ///< the last refused stamp
  int agreeing_ = 0;                                      ///< refused stamps in a row that agree
};

/// Seconds from a packet's first firing to the first firing of block b.
double block_offset_s(VelodyneModel model, VelodyneReturnMode mode, int b) {
  const int stride = mode == VelodyneReturnMode::dual ? 2 : 1;
  return velodyne_packet_period_s(model, mode) * (b / stride) / (12.0 / stride);
}

}  // namespace

VelodynePcap::VelodynePcap(std::filesystem::path path, VelodynePcapConfig config)
    : path_(std::move(path)), config_(std::move(config)) {
  index();
}

void VelodynePcap::index() {
  detail::PcapReader reader(path_);
  DataPackets packets(reader, config_, &summary_);
  detail::PcapRecord rec;
  VelodynePacketHeader h;
  double device_us = 0, first_device_us = 0, first_host_s = 0, last_us = 0;
  std::vector<double> intervals;
  std::vector<Sweep> all;
  std::optional<std::uint16_t> prev_az;
  std::size_t n = 0;
  for (; packets.next(rec, h, device_us); ++n) {
    if (n == 0) {
      first_device_us = device_us, first_host_s = rec.time_s;
      summary_.product_id = h.product_id;
      summary_.return_mode =
          velodyne_return_mode(h.return_byte).value_or(VelodyneReturnMode::strongest);
    } else if (intervals.size() < 2000) {
      intervals.push_back(device_us - last_us);
    }
    last_us = device_us;
    for (int b = 0; b < kVelodyneBlocks; ++b) {
      const std::uint16_t az = h.azimuth_centideg[b];
      if (!prev_az || az < *prev_az)
        all.push_back({rec.offset, n, b, 0, kVelodyneBlocks, device_us, 0, 0});
      else
        all.back().turn_deg += 0.01 * (az - *prev_az);
      prev_az = az;
    }
  }
  summary_.damage = reader.damage();
  if (all.empty())
    throw FormatError(fmt::format("{}: no Velodyne data packet on UDP port {}{}", path_.string(),
                                  config_.data_port,
                                  summary_.damage.empty() ? "" : " before " + summary_.damage));
  summary_.packet_interval_us = median(intervals);
  const std::optional<VelodyneModel> model =
      config_.model ? config_.model
                    : detect_velodyne_model(summary_.product_id, summary_.packet_interval_us,
                                            summary_.return_mode);
  if (!model)
    throw FormatError(
        fmt::format("{}: Velodyne product id 0x{:02x}: ndtkit decodes the VLP-16 and the HDL-32E "
                    "(give the model when the id is wrong)",
                    path_.string(), summary_.product_id));
  summary_.model = *model;
  calibration_ = config_.calibration.empty()
                     ? velodyne_calibration(*model)
                     : read_velodyne_calibration(config_.calibration, *model);
  calibration_.min_range_m = config_.min_range_m;
  calibration_.max_range_m = config_.max_range_m;
  std::vector<double> durations;
  for (std::size_t k = 0; k < all.size(); ++k) {
    Sweep& s = all[k];
    s.stamp_s = first_host_s + 1e-6 * (s.device_us - first_device_us) +
                block_offset_s(*model, summary_.return_mode, s.first_block);
    if (k + 1 < all.size()) {
      s.packets = all[k + 1].first_packet - s.first_packet + 1;
      s.end_block = all[k + 1].first_block;
    } else {
      s.packets = n - s.first_packet;
    }
    if (k > 0 && all[k - 1].turn_deg >= config_.min_sweep_deg)
      durations.push_back(s.stamp_s - all[k - 1].stamp_s);
  }
  summary_.sweep_period_s = durations.empty() ? 0.1 : median(durations);
  for (const Sweep& s : all) {
    if (s.turn_deg >= config_.min_sweep_deg)
      sweeps_.push_back(s);
    else
      ++summary_.partial_sweeps;
  }
}

PointCloud VelodynePcap::scan(std::size_t i, ReadReport* report) const {
  const Sweep& s = sweeps_.at(i);
  detail::PcapReader reader(path_);
  reader.seek(s.offset);
  DataPackets packets(reader, config_, nullptr);
  // The sweep's packets, each with its stamp: a few hundred of 1206 bytes.
  std::vector<std::array<std::uint8_t, kVelodynePacketBytes>> payloads;
  std::vector<double> device_us;
  detail::PcapRecord rec;
  VelodynePacketHeader h;
  double t = 0;
  while (payloads.size() < s.packets && packets.next(rec, h, t)) {
    payloads.emplace_back();
    std::copy(rec.payload.begin(), rec.payload.end(), payloads.back().begin());
    device_us.push_back(t);
  }
  if (payloads.size() < s.packets)
    throw IoError(fmt::format("{}: sweep {} ends early ({})", path_.string(), i, reader.damage()));
  PointCloud cloud;
  cloud.reserve(payloads.size() * 384, false, true, true);
  const double origin =
      1e-6 * device_us[0] + block_offset_s(calibration_.model, summary_.return_mode, s.first_block);
  for (std::size_t k = 0; k < payloads.size(); ++k) {
    std::optional<std::uint16_t> next_az;
    if (k + 1 < payloads.size())
      next_az = parse_velodyne_header(payloads[k + 1])->azimuth_centideg[0];
    decode_velodyne_blocks(payloads[k], calibration_, summary_.return_mode,
                           k == 0 ? s.first_block : 0,
                           k + 1 == payloads.size() ? s.end_block : kVelodyneBlocks, next_az,
                           1e-6 * device_us[k], origin, cloud);
  }
  if (report) *report = ReadReport{cloud.size(), 0, 0};
  return cloud;
}

std::optional<double> VelodynePcap::recorded_stamp(std::size_t i) const {
  return sweeps_.at(i).stamp_s;
}

const Eigen::Isometry3d& VelodynePcap::T_lidar0_lidar(std::size_t) const {
  throw InvalidArgument(fmt::format("{}: a capture holds no reference poses", path_.string()));
}

std::vector<GnssFix> VelodynePcap::gnss(GnssKind kind, Need need) const {
  if (need == Need::required)
    throw IoError(fmt::format("{}: no {} GNSS solutions in a Velodyne capture", path_.string(),
                              to_string(kind)));
  return {};
}

std::vector<ImuSample> VelodynePcap::imu(Need need) const {
  if (need == Need::required)
    throw IoError(fmt::format("{}: no IMU samples in a Velodyne capture", path_.string()));
  return {};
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
  if (!summary_.damage.empty())
    d.warnings.push_back(
        fmt::format("{}: read up to damage at {}", path_.string(), summary_.damage));
  if (summary_.malformed_packets)
    d.warnings.push_back(fmt::format("{}: {} malformed packets skipped, the first at {}",
                                     path_.string(), summary_.malformed_packets,
                                     summary_.first_malformed));
  if (!config_.model && summary_.product_id == 0x21 && summary_.model == VelodyneModel::vlp16)
    d.warnings.push_back(
        fmt::format("{}: product id 0x21 (HDL-32E) with the VLP-16's packet spacing "
                    "({:.0f} us): read as a VLP-16",
                    path_.string(), summary_.packet_interval_us));
  return d;
}

}  // namespace ndtkit::io
