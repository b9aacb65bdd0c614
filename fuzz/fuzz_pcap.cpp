// SPDX-License-Identifier: BSD-3-Clause
// Velodyne captures (io/velodyne_pcap.hpp): the first byte picks the model (from the packets,
// VLP-16, HDL-32E); the capture is indexed, described and every scan read.
#include "fuzz_input.hpp"
#include "ndtkit/io/velodyne_pcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ndtkit;
  static const auto in = fuzz::input_path("in.pcap");
  const fuzz::Split s = fuzz::split(data, size, 3);
  const auto& path = fuzz::write_input(in, s.data, s.size);
  io::VelodynePcapConfig cfg;
  if (s.which == 1) cfg.model = io::VelodyneModel::vlp16;
  if (s.which == 2) cfg.model = io::VelodyneModel::hdl32e;
  fuzz::refuse_or_read([&] {
    const io::VelodynePcap pcap(path, cfg);
    (void)pcap.summary();
    for (std::size_t i = 0; i < pcap.size(); ++i) {
      fuzz::refuse_or_read([&] {
        const PointCloud c = pcap.scan(i);
        c.check_consistent();
      });
    }
  });
  return 0;
}
