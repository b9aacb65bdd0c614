// SPDX-License-Identifier: BSD-3-Clause
#include "ouster_frames.hpp"

#include <algorithm>

namespace ndtkit::io::detail {

namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

bool OusterFrameIndexer::add(std::int64_t position, std::span<const std::uint8_t> packet,
                             double host_s) {
  const std::optional<int> id = ouster_packet_frame_id(packet, m_);
  if (!id) return false;
  if (all_.empty() || all_.back().frame_id != *id) {
    all_.push_back({position, n_, 0, *id, 0, host_s});
    seen_.assign(static_cast<std::size_t>(m_.columns_per_frame), false);
  }
  OusterFrameRef& f = all_.back();
  f.packets = n_ - f.first_packet + 1;
  ++n_;
  // The columns it holds, from the column headers alone.
  ouster_packet_columns(packet, m_, columns_);
  for (const OusterColumn& c : columns_)
    if (c.measurement_id < seen_.size() && !seen_[c.measurement_id])
      seen_[c.measurement_id] = true, ++f.columns;
  return true;
}

std::vector<OusterFrameRef> OusterFrameIndexer::finish(double min_share,
                                                       OusterStreamSummary& summary) {
  std::vector<OusterFrameRef> kept;
  std::vector<double> periods;
  const double window = m_.window_columns();
  for (std::size_t k = 0; k < all_.size(); ++k) {
    const bool whole = double(all_[k].columns) >= min_share * window;
    if (whole)
      kept.push_back(all_[k]);
    else
      ++summary.partial_frames;
    if (k + 1 < all_.size() && whole) periods.push_back(all_[k + 1].stamp_s - all_[k].stamp_s);
  }
  if (!periods.empty()) summary.frame_period_s = median(periods);
  return kept;
}

bool OusterFrameBuilder::add(std::span<const std::uint8_t> packet) {
  const std::optional<int> id = ouster_packet_frame_id(packet, m_);
  if (!id || complete()) return !complete();
  ++taken_;
  if (*id == ref_.frame_id) add_ouster_packet(packet, m_, frame_);
  return !complete();
}

}  // namespace ndtkit::io::detail
