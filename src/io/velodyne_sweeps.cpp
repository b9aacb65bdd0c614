// SPDX-License-Identifier: BSD-3-Clause
#include "velodyne_sweeps.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io::detail {

namespace {

constexpr double kHour_us = 3600e6;
constexpr double kMaxGap_us = 1e6;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::optional<double> DeviceClock::unwrap(std::uint32_t raw) {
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

SweepIndexer::SweepIndexer(double scan_phase_deg) {
  const double p = std::fmod(std::fmod(scan_phase_deg, 360.0) + 360.0, 360.0);
  phase_ = static_cast<std::uint16_t>(std::lround(100 * p) % 36000);
}

void SweepIndexer::add(std::int64_t position, const VelodynePacketHeader& h, double device_us,
                       double host_s) {
  if (n_ == 0) {
    first_device_us_ = device_us, first_host_s_ = host_s;
    product_id_ = h.product_id, return_byte_ = h.return_byte;
  } else if (intervals_.size() < 2000) {
    intervals_.push_back(device_us - last_us_);
  }
  last_us_ = device_us;
  for (int b = 0; b < kVelodyneBlocks; ++b) {
    seen_deg_[h.azimuth_centideg[b] / 100] = true;
    const auto az = static_cast<std::uint16_t>((h.azimuth_centideg[b] + 36000 - phase_) % 36000);
    if (!prev_az_ || az < *prev_az_)
      all_.push_back({position, n_, b, 0, kVelodyneBlocks, device_us, 0, 0});
    else
      all_.back().turn_deg += 0.01 * (az - *prev_az_);
    prev_az_ = az;
  }
  ++n_;
}

std::vector<VelodyneSweep> SweepIndexer::finish(const VelodynePcapConfig& config,
                                                const std::string& name,
                                                VelodyneStreamSummary& summary,
                                                VelodyneCalibration& calibration) {
  if (all_.empty())
    throw FormatError(fmt::format("{}: no Velodyne data packet{}", name,
                                  summary.damage.empty() ? "" : " before " + summary.damage));
  summary.product_id = product_id_;
  summary.return_mode = velodyne_return_mode(return_byte_).value_or(VelodyneReturnMode::strongest);
  summary.packet_interval_us = median(intervals_);
  const std::optional<VelodyneModel> model =
      config.model
          ? config.model
          : detect_velodyne_model(product_id_, summary.packet_interval_us, summary.return_mode);
  if (!model)
    throw FormatError(
        fmt::format("{}: Velodyne product id 0x{:02x}: ndtkit decodes the VLP-16, the HDL-32E, "
                    "the VLP-32C and the VLS-128 (give the model when the id is wrong)",
                    name, product_id_));
  summary.model = *model;
  if (*model == VelodyneModel::vls128 && summary.return_mode == VelodyneReturnMode::dual)
    throw FormatError(fmt::format("{}: dual-return VLS-128 packets are not decoded", name));
  try {
    calibration = config.calibration.empty()
                      ? velodyne_calibration(*model)
                      : read_velodyne_calibration(config.calibration, *model);
  } catch (const InvalidArgument& e) {
    throw FormatError(fmt::format("{}: {}", name, e.what()));
  }
  calibration.min_range_m = config.min_range_m;
  calibration.max_range_m = config.max_range_m;
  // What a whole sweep covers: a full turn, or the field of view of a sensor that sends only
  // part of each turn, told by the degrees its packets cover once it has turned past the
  // first sweep and through a whole one (three sweeps).
  const double view_deg =
      all_.size() >= 3 ? double(std::count(seen_deg_.begin(), seen_deg_.end(), true)) : 360.0;
  const double min_deg = config.min_sweep_deg * view_deg / 360.0;
  std::vector<double> durations;
  for (std::size_t k = 0; k < all_.size(); ++k) {
    VelodyneSweep& s = all_[k];
    s.stamp_s = first_host_s_ + 1e-6 * (s.device_us - first_device_us_) +
                velodyne_block_offset_s(*model, summary.return_mode, s.first_block);
    if (k + 1 < all_.size()) {
      s.packets = all_[k + 1].first_packet - s.first_packet + 1;
      s.end_block = all_[k + 1].first_block;
    } else {
      s.packets = n_ - s.first_packet;
    }
    if (k > 0 && all_[k - 1].turn_deg >= min_deg)
      durations.push_back(s.stamp_s - all_[k - 1].stamp_s);
  }
  summary.sweep_period_s = durations.empty() ? 0.1 : median(durations);
  std::vector<VelodyneSweep> kept;
  for (const VelodyneSweep& s : all_) {
    if (s.turn_deg >= min_deg)
      kept.push_back(s);
    else
      ++summary.partial_sweeps;
  }
  return kept;
}

PointCloud decode_sweep(const std::vector<SweepPacket>& packets, const VelodyneSweep& s,
                        const VelodyneCalibration& calibration, VelodyneReturnMode mode) {
  PointCloud cloud;
  if (packets.empty()) return cloud;
  cloud.reserve(packets.size() * 384, false, true, true);
  const double origin =
      1e-6 * packets[0].device_us + velodyne_block_offset_s(calibration.model, mode, s.first_block);
  for (std::size_t k = 0; k < packets.size(); ++k) {
    std::optional<std::uint16_t> next_az;
    if (k + 1 < packets.size())
      next_az = parse_velodyne_header(packets[k + 1].payload)->azimuth_centideg[0];
    decode_velodyne_blocks(packets[k].payload, calibration, mode, k == 0 ? s.first_block : 0,
                           k + 1 == packets.size() ? s.end_block : kVelodyneBlocks, next_az,
                           1e-6 * packets[k].device_us, origin, cloud);
  }
  return cloud;
}

}  // namespace ndtkit::io::detail
