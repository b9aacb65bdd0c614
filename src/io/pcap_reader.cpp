// SPDX-License-Identifier: BSD-3-Clause
#include "pcap_reader.hpp"

#include <fmt/format.h>
#include <pcap/pcap.h>

#include <cstdio>

#include "ndtkit/core/error.hpp"

namespace ndtkit::io::detail {

namespace {

std::uint16_t be16(const std::uint8_t* p) { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }

/// Bytes of the link-layer header before the IPv4 header, or -1 when the frame carries no IPv4.
long link_header(int link, const std::uint8_t* p, std::size_t n) {
  switch (link) {
    case DLT_EN10MB: {
      std::size_t at = 12;
      while (at + 2 <= n && (be16(p + at) == 0x8100 || be16(p + at) == 0x88A8)) at += 4;  // VLAN
      return at + 2 <= n && be16(p + at) == 0x0800 ? static_cast<long>(at + 2) : -1;
    }
    case DLT_LINUX_SLL:
      return n >= 16 && be16(p + 14) == 0x0800 ? 16 : -1;
    case DLT_NULL:  // a 4-byte address family in the host's order: 2 is AF_INET
      return n >= 4 && (p[0] == 2 || p[3] == 2) ? 4 : -1;
    default:  // DLT_RAW, DLT_IPV4
      return 0;
  }
}

}  // namespace

PcapReader::PcapReader(const std::filesystem::path& path) : path_(path) {
  char err[PCAP_ERRBUF_SIZE] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError(fmt::format("{}: cannot open the capture", path.string()));
  handle_ = pcap_fopen_offline_with_tstamp_precision(f, PCAP_TSTAMP_PRECISION_NANO, err);
  if (!handle_) {
    std::fclose(f);
    throw FormatError(fmt::format("{}: not a pcap capture ({})", path.string(), err));
  }
  link_ = pcap_datalink(handle_);
  if (link_ != DLT_EN10MB && link_ != DLT_LINUX_SLL && link_ != DLT_NULL && link_ != DLT_RAW &&
      link_ != DLT_IPV4) {
    const std::string name =
        pcap_datalink_val_to_name(link_) ? pcap_datalink_val_to_name(link_) : "?";
    pcap_close(handle_);
    throw FormatError(fmt::format("{}: link layer {} ({}) carries no UDP that ndtkit reads",
                                  path.string(), link_, name));
  }
}

PcapReader::~PcapReader() {
  if (handle_) pcap_close(handle_);
}

void PcapReader::seek(long offset) {
  damage_.clear();
  if (std::fseek(pcap_file(handle_), offset, SEEK_SET) != 0)
    throw IoError(fmt::format("{}: cannot seek to offset {}", path_.string(), offset));
}

bool PcapReader::next(PcapRecord& r) {
  r = PcapRecord{};
  r.offset = std::ftell(pcap_file(handle_));
  pcap_pkthdr* h = nullptr;
  const std::uint8_t* p = nullptr;
  const int rc = pcap_next_ex(handle_, &h, &p);
  if (rc == PCAP_ERROR_BREAK) return false;  // the end of the file
  if (rc != 1) {
    damage_ = fmt::format("offset {}: {}", r.offset, pcap_geterr(handle_));
    return false;
  }
  r.time_s = static_cast<double>(h->ts.tv_sec) + 1e-9 * static_cast<double>(h->ts.tv_usec);
  const std::size_t n = h->caplen;
  const long ip = link_header(link_, p, n);
  if (ip < 0 || n < static_cast<std::size_t>(ip) + 20) return true;
  const std::uint8_t* v4 = p + ip;
  const std::size_t ihl = 4u * (v4[0] & 0x0F);
  if ((v4[0] >> 4) != 4 || ihl < 20 || v4[9] != 17) return true;  // IPv4 carrying UDP only
  if ((be16(v4 + 6) & 0x3FFF) != 0) return true;  // a fragment (more-fragments or an offset)
  // The UDP length, not the IP total length, bounds the payload: early Velodyne firmware sends
  // position packets whose IP header carries the data packets' total length.
  const std::size_t at = static_cast<std::size_t>(ip) + ihl;
  if (n < at + 8) return true;
  const std::uint8_t* udp = p + at;
  const std::size_t udp_len = be16(udp + 4);
  if (udp_len < 8 || at + udp_len > n) return true;  // cut short by the capture
  r.udp = true;
  r.dst_port = be16(udp + 2);
  r.payload = {udp + 8, udp_len - 8};
  return true;
}

}  // namespace ndtkit::io::detail
