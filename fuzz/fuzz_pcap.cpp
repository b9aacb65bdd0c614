// SPDX-License-Identifier: BSD-3-Clause
// Lidar captures. The first byte picks the reader: 0-2 Velodyne (io/velodyne_pcap.hpp; the model
// from the packets, VLP-16, HDL-32E); 3-5 Ouster (io/ouster_pcap.hpp) with the metadata of the
// sample captures' sensors (legacy 32 beams, dual-return 32 beams, low-bandwidth 128 beams),
// partial frames kept; 6 an Ouster metadata JSON. The capture is indexed, described and every
// scan read.
#include <fmt/format.h>

#include <fstream>

#include "fuzz_input.hpp"
#include "ndtkit/io/ouster_pcap.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"

namespace {

/// Flat metadata (firmware 2.x layout) of a 1024-column sensor with `beams` beams.
std::string ouster_metadata(int beams, const char* profile) {
  std::string alt, az;
  for (int b = 0; b < beams; ++b) {
    alt += fmt::format("{}{}", b ? "," : "", 20.0 - 40.0 * b / beams);
    az += fmt::format("{}{}", b ? "," : "", b % 4 - 1.5);
  }
  return fmt::format(
      R"({{"prod_line": "OS-fuzz", "beam_altitude_angles": [{}], "beam_azimuth_angles": [{}],
          "data_format": {{"columns_per_frame": 1024, "columns_per_packet": 16,
          "pixels_per_column": {}{}}}, "lidar_origin_to_beam_origin_mm": 15.8,
          "lidar_to_sensor_transform": [-1,0,0,0, 0,-1,0,0, 0,0,1,36.18, 0,0,0,1]}})",
      alt, az, beams,
      *profile ? fmt::format(R"(, "udp_profile_lidar": "{}")", profile) : std::string());
}

void read_all(const ndtkit::io::ScanSource& d) {
  (void)d.summary();
  for (std::size_t i = 0; i < d.size(); ++i)
    ndtkit::fuzz::refuse_or_read([&] { d.scan(i).check_consistent(); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.pcap");
  static const auto meta = fuzz::input_path("in.json");
  const fuzz::Split s = fuzz::split(data, size, 7);
  if (s.which == 6) {
    fuzz::refuse_or_read([&] {
      const std::string_view text(reinterpret_cast<const char*>(s.data), s.size);
      (void)io::ouster_rays(io::parse_ouster_metadata(text, "in.json"));
    });
    return 0;
  }
  const auto& path = fuzz::write_input(in, s.data, s.size);
  if (s.which >= 3) {
    static const std::string sensors[3] = {ouster_metadata(32, ""),
                                           ouster_metadata(32, "RNG19_RFL8_SIG16_NIR16_DUAL"),
                                           ouster_metadata(128, "RNG15_RFL8_NIR8")};
    std::ofstream(meta) << sensors[s.which - 3];
    io::OusterConfig cfg;
    cfg.metadata = meta;
    cfg.min_frame_share = 0;
    fuzz::refuse_or_read([&] { read_all(io::OusterPcap(path, cfg)); });
    return 0;
  }
  io::VelodynePcapConfig cfg;
  if (s.which == 1) cfg.model = io::VelodyneModel::vlp16;
  if (s.which == 2) cfg.model = io::VelodyneModel::hdl32e;
  fuzz::refuse_or_read([&] { read_all(io::VelodynePcap(path, cfg)); });
  return 0;
}
