// SPDX-License-Identifier: BSD-3-Clause
// The small map that the tile-index target tiles and make_seeds.cpp writes as seeds.
#pragma once

#include "ndtkit/map/map_file.hpp"

namespace ndtkit::fuzz {

/// 16 cells of 1 m on a 4 x 4 m square: in 2 m tiles, four tiles of four cells.
inline map::MapFileContent small_map(map::MapType type = map::MapType::ndt) {
  map::MapFileContent m;
  m.info.type = type;
  m.info.cell_size_m = 1.0;
  m.info.encoding.kind = map::MapEncodingKind::raw;  // version 2; the compact seeds set it
  for (int i = 0; i < 16; ++i) {
    map::StoredCell c;
    c.mean = Eigen::Vector3d(i % 4 + 0.5, i / 4 + 0.5, 0.1 * i);
    c.intensity = 0.25f * static_cast<float>(i);
    c.cov = {0.1f, 0.01f, 0.0f, 0.1f, 0.0f, 0.01f};
    c.count = 10 + i;
    c.label = type == map::MapType::ea_ndt ? 40u + i % 3 : 0u;
    m.cells.push_back(c);
  }
  return m;
}

}  // namespace ndtkit::fuzz
