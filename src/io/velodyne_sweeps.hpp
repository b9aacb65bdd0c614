// SPDX-License-Identifier: BSD-3-Clause
// Velodyne packets in stream order, from a capture or a recorded topic, turned into sweeps: the
// sensor's clock unwrapped, the index of where each sweep starts, and a sweep's points. Internal
// to ndtkit_io.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "ndtkit/io/velodyne_pcap.hpp"

namespace ndtkit::io::detail {

/// The stamp on the sensor's clock (microseconds past the hour) unwrapped over the hour: a packet
/// comes at most a second after the last one. A stamp that does not (a damaged packet) is
/// refused, unless three in a row agree with each other (a recording that paused): then the
/// clock jumps there.
class DeviceClock {
 public:
  std::optional<double> unwrap(std::uint32_t raw);

 private:
  std::optional<std::pair<std::uint32_t, double>> last_;  ///< raw and unwrapped stamp
  std::optional<std::uint32_t> stray_;                    ///< the last refused stamp
  int agreeing_ = 0;                                      ///< refused stamps in a row that agree
};

/// The sweep index of a packet stream, packet by packet.
class SweepIndexer {
 public:
  /// Sweeps cut where the azimuth passes `scan_phase_deg`.
  explicit SweepIndexer(double scan_phase_deg = 0.0);
  /// The next data packet: its stream position, header, unwrapped device time and the
  /// recorder's time of it (seconds since 1970).
  void add(std::int64_t position, const VelodynePacketHeader& h, double device_us, double host_s);
  /// The model (the config's, else detected), the calibration, each sweep's stamp and packet
  /// span, and the summary's figures; sweeps under config.min_sweep_deg are left out and
  /// counted. FormatError naming `name` without packets or for an unknown model.
  std::vector<VelodyneSweep> finish(const VelodynePcapConfig& config, const std::string& name,
                                    VelodyneStreamSummary& summary,
                                    VelodyneCalibration& calibration);

 private:
  std::vector<VelodyneSweep> all_;
  std::vector<double> intervals_;
  std::optional<std::uint16_t> prev_az_;
  std::size_t n_ = 0;
  double first_device_us_ = 0, first_host_s_ = 0, last_us_ = 0;
  std::uint8_t product_id_ = 0, return_byte_ = 0;
  std::uint16_t phase_ = 0;                                     ///< centidegrees
  std::vector<bool> seen_deg_ = std::vector<bool>(360, false);  ///< azimuths the packets cover
};

/// One packet of a sweep: its payload and its unwrapped device time.
struct SweepPacket {
  std::span<const std::uint8_t> payload;
  double device_us = 0;
};

/// The points of sweep `s` from its packets (s.packets of them, in order).
PointCloud decode_sweep(const std::vector<SweepPacket>& packets, const VelodyneSweep& s,
                        const VelodyneCalibration& calibration, VelodyneReturnMode mode);

}  // namespace ndtkit::io::detail
