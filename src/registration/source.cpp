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

namespace {

/// The test of range_filtered(): finite and at least sqrt(r2) from the sensor.
bool in_range(const Eigen::Vector3f& p, float r2) { return p.allFinite() && p.squaredNorm() >= r2; }

}  // namespace

PointCloud range_filtered(const PointCloud& scan, double min_range_m) {
  std::vector<std::uint8_t> keep(scan.size());
  const float r2 = static_cast<float>(min_range_m * min_range_m);
  for (std::size_t i = 0; i < scan.size(); ++i) keep[i] = in_range(scan.xyz[i], r2);
  return select(scan, keep);
}

std::vector<Eigen::Vector3d> prepare_p2d_source(const PointCloud& scan, const SourceConfig& cfg) {
  const PointCloud near_removed = range_filtered(scan, cfg.min_range_m);
  return to_points(cfg.voxel_m > 0.0 ? voxel_downsample(near_removed, cfg.voxel_m) : near_removed);
}

namespace {

/// The source NDTs of a scan: one of all points (class 0), or with split_by_class and labels,
/// one per semantic class, in class order.
std::vector<std::pair<std::uint16_t, map::NdtMap>> source_maps(const PointCloud& scan,
                                                               const SourceConfig& cfg,
                                                               const map::NdtMapConfig& cells) {
  map::NdtMapConfig c = cells;
  c.cell_size_m = cfg.cell_size_m;
  // The points of range_filtered(), inserted as they are found: a filtered copy of the scan
  // first was a third of this function's time (perf, KITTI).
  const float r2 = static_cast<float>(cfg.min_range_m * cfg.min_range_m);
  const auto kept = [&](std::size_t i) { return in_range(scan.xyz[i], r2); };
  std::vector<std::pair<std::uint16_t, map::NdtMap>> out;
  if (!cfg.split_by_class || !scan.has_labels()) {
    map::NdtMap m(c, scan.frame);
    for (std::size_t i = 0; i < scan.size(); ++i) {
      if (kept(i)) m.insert_point(scan.xyz[i].cast<double>(), scan.intensity[i]);
    }
    out.emplace_back(0, std::move(m));
    return out;
  }
  std::map<std::uint16_t, map::NdtMap> per_class;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (!kept(i)) continue;
    const std::uint16_t cls = Label::semantic(scan.label[i]);
    auto it = per_class.try_emplace(cls, c, scan.frame).first;
    it->second.insert_point(scan.xyz[i].cast<double>(), scan.intensity[i]);
  }
  for (auto& [cls, m] : per_class) out.emplace_back(cls, std::move(m));
  return out;
}

/// The usable cells of each map, labelled one-hot with its class when `labelled` (classes
/// 1..255; others unlabelled).
std::vector<Gaussian> gaussians_of(const std::vector<std::pair<std::uint16_t, map::NdtMap>>& maps,
                                   bool labelled) {
  std::vector<Gaussian> out;
  for (const auto& [cls, m] : maps) {
    map::LabelVector lv;
    if (labelled && cls > 0 && cls < 256) {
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

bool one_ndt_per_class(const PointCloud& scan, const SourceConfig& cfg) {
  return cfg.split_by_class && scan.has_labels();
}

}  // namespace

std::vector<Gaussian> prepare_d2d_source(const PointCloud& scan, const SourceConfig& cfg,
                                         const map::NdtMapConfig& cells) {
  return gaussians_of(source_maps(scan, cfg, cells), one_ndt_per_class(scan, cfg));
}

std::vector<std::vector<Gaussian>> prepare_d2d_source_pyramid(const PointCloud& scan,
                                                              const SourceConfig& cfg,
                                                              const map::NdtMapConfig& cells,
                                                              std::span<const int> factors) {
  const auto maps = source_maps(scan, cfg, cells);
  std::vector<std::vector<Gaussian>> out;
  out.push_back(gaussians_of(maps, one_ndt_per_class(scan, cfg)));
  for (const int factor : factors) {
    std::vector<std::pair<std::uint16_t, map::NdtMap>> coarse;
    for (const auto& [cls, m] : maps) coarse.emplace_back(cls, m.coarsened(factor));
    out.push_back(gaussians_of(coarse, one_ndt_per_class(scan, cfg)));
  }
  return out;
}

}  // namespace ndtkit::registration
