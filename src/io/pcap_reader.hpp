// SPDX-License-Identifier: BSD-3-Clause
// UDP datagrams of a capture, record by record, read with Debian's libpcap (classic pcap and
// pcapng). The link layers of lidar recordings are taken apart here: Ethernet (with 802.1Q
// tags), Linux cooked (SLL), raw IPv4 and BSD loopback, then IPv4 and UDP. Internal to ndtkit_io.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

struct pcap;

namespace ndtkit::io::detail {

/// One record of a capture.
struct PcapRecord {
  long offset = 0;                        ///< file offset of the record (for seek())
  double time_s = 0;                      ///< capture clock, seconds since 1970
  bool udp = false;                       ///< an unfragmented IPv4 UDP datagram
  std::uint16_t dst_port = 0;             ///< when udp
  std::span<const std::uint8_t> payload;  ///< when udp; valid until the next call
};

class PcapReader {
 public:
  /// IoError when the file cannot be opened, FormatError when libpcap does not read it as a
  /// capture or its link layer is none of the above; both name the file.
  explicit PcapReader(const std::filesystem::path& path);
  ~PcapReader();
  PcapReader(const PcapReader&) = delete;
  PcapReader& operator=(const PcapReader&) = delete;

  /// The next record: true, or false at the end or at damage (then damage() says what, with the
  /// offset of the broken record).
  bool next(PcapRecord& record);
  /// Continues at a record offset returned before.
  void seek(long offset);
  const std::string& damage() const { return damage_; }

 private:
  std::filesystem::path path_;
  pcap* handle_ = nullptr;
  int link_ = 0;
  std::string damage_;
};

}  // namespace ndtkit::io::detail
