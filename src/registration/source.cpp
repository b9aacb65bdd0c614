// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/source.hpp"

#include <fmt/format.h>

#include <map>

#include "ndtkit/core/error.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::registration {

void SourceConfig::validate() const {
  if (!(voxel_m >= 0.0)) throw ConfigError(fmt::format("voxel_m: must be >= 0, got {}", voxel_m));
  if (!(cell_size_m > 0.0)) {
    throw ConfigError(fmt::format("cell_size_m: must be > 0, got {}", cell_size_m));
  }
  if (!(min_range_m >= 0.0)) {
    throw ConfigError(fmt::format("min_range_m: must be >= 0, got {}", min_range_m));
  }
}

PointCloud range_filtered(const PointCloud& scan, double min_range_m) {
  std::vector<std::uint8_t> keep(scan.size());
  const float r2 = static_cast<float>(min_range_m * min_range_m);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    keep[i] = scan.xyz[i].allFinite() && scan.xyz[i].squaredNorm() >= r2;
  }
  return select(scan, keep);
}

std::vector<Eigen::Vector3d> prepare_p2d_source(const PointCloud& scan, const SourceConfig& cfg) {
  const PointCloud near_removed = range_filtered(scan, cfg.min_range_m);
  return to_points(cfg.voxel_m > 0.0 ? voxel_downsample(near_removed, cfg.voxel_m) : near_removed);
}

std::vector<Gaussian> prepare_d2d_source(const PointCloud& scan, const SourceConfig& cfg,
                                         const map::NdtMapConfig& cells) {
  map::NdtMapConfig c = cells;
  c.cell_size_m = cfg.cell_size_m;
  const PointCloud near_removed = range_filtered(scan, cfg.min_range_m);
  if (!cfg.split_by_class || !near_removed.has_labels()) {
    return make_source_gaussians(map::build_ndt_map(near_removed, c));
  }
  std::map<std::uint16_t, map::NdtMap> per_class;
  for (std::size_t i = 0; i < near_removed.size(); ++i) {
    const std::uint16_t cls = Label::semantic(near_removed.label[i]);
    auto it = per_class.try_emplace(cls, c, near_removed.frame).first;
    it->second.insert_point(near_removed.xyz[i].cast<double>(), near_removed.intensity[i]);
  }
  std::vector<Gaussian> out;
  for (const auto& [cls, m] : per_class) {
    map::LabelVector lv;
    if (cls > 0 && cls < 256) {
      lv.class_a = static_cast<std::uint8_t>(cls);
      lv.share_a = 1.0f;
    }
    const std::uint32_t packed = map::pack_label_vector(lv);
    for (Gaussian g : make_source_gaussians(m)) {
      g.label = packed;
      out.push_back(g);
    }
  }
  return out;
}

}  // namespace ndtkit::registration
