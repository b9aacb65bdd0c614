// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/registration/source.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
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

using ClassMaps = std::vector<std::pair<std::uint16_t, map::NdtMap>>;

/// Points per part of a source NDT. The parts are built in parallel and merged in part order, so
/// the cells do not depend on the thread count.
constexpr std::size_t kPartPoints = 32768;

/// The source NDTs of points [begin, end) of a scan that pass the range gate (squared range
/// r2): one of all points (class 0), or by_class one per semantic class, in class order.
ClassMaps part_maps(const PointCloud& scan, std::size_t begin, std::size_t end, bool by_class,
                    const map::NdtMapConfig& c, float r2) {
  // The points of range_filtered(), inserted as they are found: a filtered copy of the scan
  // first was a third of this function's time (perf, KITTI).
  const auto kept = [&](std::size_t i) { return in_range(scan.xyz[i], r2); };
  ClassMaps out;
  if (!by_class) {
    map::NdtMap m(c, scan.frame);
    for (std::size_t i = begin; i < end; ++i) {
      if (kept(i)) m.insert_point(scan.xyz[i].cast<double>(), scan.intensity[i]);
    }
    out.emplace_back(0, std::move(m));
    return out;
  }
  std::map<std::uint16_t, map::NdtMap> per_class;
  for (std::size_t i = begin; i < end; ++i) {
    if (!kept(i)) continue;
    const std::uint16_t cls = Label::semantic(scan.label[i]);
    auto it = per_class.try_emplace(cls, c, scan.frame).first;
    it->second.insert_point(scan.xyz[i].cast<double>(), scan.intensity[i]);
  }
  for (auto& [cls, m] : per_class) out.emplace_back(cls, std::move(m));
  return out;
}

/// Merges `part` into `into`, both in class order (Saarinen et al. (IROS 2013) Eq. 1-2, exact up to
/// rounding).
void merge_into(ClassMaps& into, ClassMaps&& part) {
  for (auto& [cls, m] : part) {
    auto it = std::lower_bound(into.begin(), into.end(), cls,
                               [](const auto& e, std::uint16_t c) { return e.first < c; });
    if (it != into.end() && it->first == cls) {
      it->second.merge(m);
    } else {
      into.emplace(it, cls, std::move(m));
    }
  }
}

/// The source NDTs of a scan: one of all points (class 0), or with split_by_class and labels,
/// one per semantic class, in class order. Built in parts of kPartPoints points on num_threads.
ClassMaps source_maps(const PointCloud& scan, const SourceConfig& cfg,
                      const map::NdtMapConfig& cells, int num_threads) {
  map::NdtMapConfig c = cells;
  c.cell_size_m = cfg.cell_size_m;
  const float r2 = static_cast<float>(cfg.min_range_m * cfg.min_range_m);
  const bool by_class = cfg.split_by_class && scan.has_labels();
  const std::size_t parts = std::max<std::size_t>(1, (scan.size() + kPartPoints - 1) / kPartPoints);
  if (parts == 1) return part_maps(scan, 0, scan.size(), by_class, c, r2);
  std::vector<ClassMaps> built(parts);
  tbb::task_arena arena(std::max(1, num_threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, parts, [&](std::size_t k) {
      built[k] = part_maps(scan, k * kPartPoints, std::min(scan.size(), (k + 1) * kPartPoints),
                           by_class, c, r2);
    });
  });
  ClassMaps out = std::move(built[0]);
  for (std::size_t k = 1; k < parts; ++k) merge_into(out, std::move(built[k]));
  return out;
}

/// The usable cells of each map, labelled one-hot with its class when `labelled` (classes
/// 1..255; others unlabelled).
std::vector<Gaussian> gaussians_of(const ClassMaps& maps, bool labelled) {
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
                                         const map::NdtMapConfig& cells, int num_threads) {
  return gaussians_of(source_maps(scan, cfg, cells, num_threads), one_ndt_per_class(scan, cfg));
}

std::vector<std::vector<Gaussian>> prepare_d2d_source_pyramid(const PointCloud& scan,
                                                              const SourceConfig& cfg,
                                                              const map::NdtMapConfig& cells,
                                                              std::span<const double> sizes,
                                                              int num_threads) {
  const auto maps = source_maps(scan, cfg, cells, num_threads);
  const bool labelled = one_ndt_per_class(scan, cfg);
  std::vector<std::vector<Gaussian>> out;
  out.push_back(gaussians_of(maps, labelled));
  for (const double size : sizes) {
    const double ratio = size / cfg.cell_size_m;
    if (ratio >= 1.0 && ratio == std::round(ratio)) {  // merged, not built from the points again
      ClassMaps coarse;
      for (const auto& [cls, m] : maps)
        coarse.emplace_back(cls, m.coarsened(static_cast<int>(ratio)));
      out.push_back(gaussians_of(coarse, labelled));
    } else {
      SourceConfig c = cfg;
      c.cell_size_m = size;
      out.push_back(prepare_d2d_source(scan, c, cells, num_threads));
    }
  }
  return out;
}

}  // namespace ndtkit::registration
