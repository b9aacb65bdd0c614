// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/update/map_update.hpp"

#include <fmt/format.h>
#include <tsl/robin_map.h>

#include <algorithm>
#include <array>
#include <chrono>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/core/threads.hpp"
#include "ndtkit/io/png.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/ndtom/sensor_model.hpp"

namespace ndtkit::update {
namespace {

/// What the drive did to a voxel that was not in the old map.
struct Candidate {
  double first_t = 0.0, last_t = 0.0;
  double intensity_sum = 0.0;
  std::uint32_t intensity_n = 0;
  std::uint16_t vote = 0;  ///< Boyer-Moore majority of the points' classes
  std::uint32_t vote_count = 0;
};

double similarity(const map::CellStats& a, const ndtom::CellView& b, double res) {
  const Eigen::Matrix3d floor = ndtom::covariance_floor(res);
  return ndtom::l2_similarity(a.mean, a.covariance() + floor, b.mean, b.cov + floor);
}

}  // namespace

void MapUpdateConfig::validate() const {
  const auto bad = [](const char* f, const char* why) {
    throw ConfigError(fmt::format("update.{}: {}", f, why));
  };
  if (!(prior_logodds > 0)) bad("prior_logodds", "must be > 0");
  if (!(remove_logodds < 0)) bad("remove_logodds", "must be < 0");
  if (!(add_logodds > 0)) bad("add_logodds", "must be > 0");
  if (!(min_static_s >= 0)) bad("min_static_s", "must be >= 0");
  if (!(changed_l2 >= 0 && changed_l2 <= 1)) bad("changed_l2", "must be in [0, 1]");
  if (!valid_thread_count(num_threads))
    bad("num_threads", fmt::format("must be in [1, {}]", kMaxThreads).c_str());
}

namespace {

/// The old map's cells grouped by voxel: by_voxel holds (voxel key, cell index) sorted, each
/// voxel a range of it with the cells' merged Gaussian (Eq. 1-2).
struct OldVoxels {
  struct Voxel {
    std::uint64_t key;
    std::uint32_t begin, end;  // range in by_voxel
    map::CellStats stats;
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> by_voxel;
  std::vector<Voxel> voxels;
  tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> index;  ///< key -> voxels[i]
};

/// 1. Seed: the old cells of each voxel merged into one Gaussian, occupied a priori in `om`.
OldVoxels seed_old_cells(const map::MapFileContent& old, double inv, double prior_logodds,
                         ndtom::NdtOmMap& om) {
  OldVoxels o;
  o.by_voxel.reserve(old.cells.size());
  for (std::uint32_t i = 0; i < old.cells.size(); ++i) {
    const VoxelCoord c = voxel_coord(old.cells[i].mean, inv);
    if (!voxel_in_range(c))
      throw InvalidArgument("map update: a cell lies outside the voxel key range");
    o.by_voxel.emplace_back(pack_voxel(c), i);
  }
  std::sort(o.by_voxel.begin(), o.by_voxel.end());
  for (std::uint32_t b = 0; b < o.by_voxel.size();) {
    std::uint32_t e = b;
    map::CellStats s;
    while (e < o.by_voxel.size() && o.by_voxel[e].first == o.by_voxel[b].first) {
      const map::StoredCell& c = old.cells[o.by_voxel[e].second];
      s.merge(map::CellStats::from_moments(std::max<std::uint32_t>(c.count, 1), c.mean,
                                           map::unpack_cov(c.cov), c.intensity));
      ++e;
    }
    o.index.emplace(o.by_voxel[b].first, static_cast<std::uint32_t>(o.voxels.size()));
    o.voxels.push_back({o.by_voxel[b].first, b, e, s});
    om.seed(s, static_cast<float>(prior_logodds));
    b = e;
  }
  return o;
}

using Candidates = tsl::robin_map<std::uint64_t, Candidate, VoxelKeyHash>;

/// 2. The new drive, scan by scan in order: ray casting and RCU, then the bookkeeping of voxels
///    that the old map did not have (when they were hit, their intensity and class votes).
Candidates observe_drive(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                         const MapUpdateConfig& cfg, const map::ScanFilter& filter,
                         const OldVoxels& old, ndtom::NdtOmMap& om, MapUpdateReport& rep,
                         const map::Progress& progress) {
  const double inv = 1.0 / cfg.ndtom.resolution_m;
  Candidates candidates;
  std::size_t next = 0;
  std::vector<Eigen::Vector3d> pts;
  map::BuildReport build;
  map::accumulate_map_scans(
      seq, frames, filter, cfg.num_threads, [](const PointCloud& cloud) { return cloud; },
      [&](PointCloud&& cloud) {
        const std::size_t f = frames[next++];
        const double t = seq.stamp(f);
        // Rays start mid-sweep: the points are motion-compensated, the sensor moved meanwhile.
        Eigen::Vector3d origin = seq.T_lidar0_lidar(f).translation();
        if (f + 1 < seq.size()) origin = 0.5 * (origin + seq.T_lidar0_lidar(f + 1).translation());
        pts.clear();
        for (const auto& p : cloud.xyz) pts.push_back(p.cast<double>());
        om.insert_points(pts, origin);
        rep.points += pts.size();
        for (const auto& sc : om.last_scan_cells()) {
          const std::uint64_t key = pack_voxel(sc.coord);
          if (old.index.count(key)) continue;
          auto [it, inserted] = candidates.try_emplace(key, Candidate{t, t});
          it.value().last_t = t;
        }
        for (std::size_t i = 0; i < cloud.size(); ++i) {
          const auto it = candidates.find(pack_voxel(voxel_coord(pts[i], inv)));
          if (it == candidates.end()) continue;
          Candidate& c = it.value();
          c.intensity_sum += cloud.intensity[i];
          ++c.intensity_n;
          if (!cloud.has_labels()) continue;
          const std::uint16_t cls = Label::semantic(cloud.label[i]);
          if (c.vote_count == 0) {
            c.vote = cls;
            c.vote_count = 1;
          } else {
            c.vote_count += c.vote == cls ? 1 : -1;
          }
        }
      },
      &build, progress);
  rep.scans = build.scans;
  return candidates;
}

/// 3a. Each old voxel: removed when observed free enough, else kept (NDT cells take the fused
///     Gaussian when it holds min_points; EA-NDT cells keep their shape), counted as changed when
///     the drive's Gaussian no longer resembles it.
void decide_old_voxels(const map::MapFileContent& old, const OldVoxels& o,
                       const ndtom::NdtOmMap& om, const MapUpdateConfig& cfg,
                       std::uint32_t min_points, map::MapFileContent& out, MapUpdateReport& rep) {
  const double res = cfg.ndtom.resolution_m;
  const bool ea = old.info.type == map::MapType::ea_ndt;
  for (const OldVoxels::Voxel& v : o.voxels) {
    ndtom::CellView c;
    const bool seen = om.cell(unpack_voxel(v.key), c);
    if (seen && c.logodds <= cfg.remove_logodds) {
      rep.removed += v.end - v.begin;
      for (std::uint32_t k = v.begin; k < v.end; ++k)
        rep.removed_at.push_back(old.cells[o.by_voxel[k].second].mean);
      continue;
    }
    const bool changed = seen && c.has_gaussian && similarity(v.stats, c, res) < cfg.changed_l2;
    if (!ea && seen && c.has_gaussian && c.count >= min_points) {
      map::StoredCell s;
      s.mean = c.mean;
      s.cov = map::pack_cov(c.cov);
      s.count = static_cast<std::uint32_t>(c.count);
      s.intensity = static_cast<float>(v.stats.intensity_mean);
      out.cells.push_back(s);
      ++rep.kept;
      (changed ? rep.changed_at : rep.kept_at).push_back(s.mean);
    } else {
      for (std::uint32_t k = v.begin; k < v.end; ++k) {
        out.cells.push_back(old.cells[o.by_voxel[k].second]);
        ++rep.kept;
        (changed ? rep.changed_at : rep.kept_at).push_back(out.cells.back().mean);
      }
    }
    if (changed) ++rep.changed;
  }
}

/// Whether an old cell already explains a new voxel's mean `m` (within 3 sigma): EA-NDT cells
/// span several voxels but seed only the voxel of their mean.
class OldCellCover {
 public:
  OldCellCover(const map::MapFileContent& old, const OldVoxels& o, double res)
      : old_(old), o_(o), inv_(1.0 / res), icov_(old.cells.size()) {
    for (std::size_t i = 0; i < old.cells.size(); ++i) {
      icov_[i] = (map::unpack_cov(old.cells[i].cov) + ndtom::covariance_floor(res)).inverse();
    }
  }
  bool explains(const Eigen::Vector3d& m) const {
    const VoxelCoord c = voxel_coord(m, inv_);
    for (int dz = -2; dz <= 2; ++dz)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const auto it = o_.index.find(pack_voxel(c + VoxelCoord(dx, dy, dz)));
          if (it == o_.index.end()) continue;
          const OldVoxels::Voxel& v = o_.voxels[it->second];
          for (std::uint32_t k = v.begin; k < v.end; ++k) {
            const std::uint32_t i = o_.by_voxel[k].second;
            const Eigen::Vector3d d = m - old_.cells[i].mean;
            if (d.dot(icov_[i] * d) < 9.0) return true;
          }
        }
    return false;
  }

 private:
  const map::MapFileContent& old_;
  const OldVoxels& o_;
  double inv_;
  std::vector<Eigen::Matrix3d> icov_;
};

/// 3b. New voxels, in key order: added when occupied enough, static long enough, of a kept
///     class and not explained by an old cell.
void add_new_cells(const map::MapFileContent& old, const OldVoxels& o, const Candidates& candidates,
                   const ndtom::NdtOmMap& om, const MapUpdateConfig& cfg, std::uint32_t min_points,
                   map::MapFileContent& out, MapUpdateReport& rep) {
  const OldCellCover cover(old, o, cfg.ndtom.resolution_m);
  // A scan's classes are semantic: they label new cells only of a map in that label space (a
  // geometric map's new cells stay unlabelled, and match every class).
  const bool label_new_cells =
      old.info.type == map::MapType::ea_ndt && old.info.label_space != map::LabelSpace::geometric;
  std::vector<std::pair<std::uint64_t, Candidate>> sorted(candidates.begin(), candidates.end());
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [key, cand] : sorted) {
    ndtom::CellView c;
    if (!om.cell(unpack_voxel(key), c) || !c.occupied() || c.logodds < cfg.add_logodds ||
        c.count < min_points) {
      continue;
    }
    if (cand.last_t - cand.first_t < cfg.min_static_s) {
      ++rep.rejected_transient;
      continue;
    }
    if (cfg.keep_class && cand.vote_count > 0 && !cfg.keep_class(cand.vote)) continue;
    if (cover.explains(c.mean)) {
      ++rep.explained;
      continue;
    }
    map::StoredCell s;
    s.mean = c.mean;
    s.cov = map::pack_cov(c.cov);
    s.count = static_cast<std::uint32_t>(c.count);
    s.intensity =
        cand.intensity_n > 0 ? static_cast<float>(cand.intensity_sum / cand.intensity_n) : 0.0f;
    if (label_new_cells && cand.vote_count > 0 && cand.vote < 256) {
      map::LabelVector lv;
      lv.class_a = static_cast<std::uint8_t>(cand.vote);
      lv.share_a = 1.0f;
      s.label = map::pack_label_vector(lv);
    }
    out.cells.push_back(s);
    rep.added_at.push_back(s.mean);
    ++rep.added;
  }
}

}  // namespace

map::MapFileContent update_map(const map::MapFileContent& old, const io::ScanSource& seq,
                               const std::vector<std::size_t>& frames,
                               const MapUpdateConfig& cfg_in, const map::ScanFilter& filter,
                               MapUpdateReport* report, const map::Progress& progress) {
  cfg_in.validate();
  if (!seq.has_poses()) throw InvalidArgument(seq.name() + ": map update needs poses (poses.txt)");
  const auto t_start = std::chrono::steady_clock::now();
  MapUpdateConfig cfg = cfg_in;
  cfg.ndtom.resolution_m = old.info.cell_size_m;
  const std::uint32_t min_points =
      cfg.min_points > 0 ? cfg.min_points : old.info.min_points_per_cell;
  ndtom::NdtOmMap om(cfg.ndtom);
  MapUpdateReport rep;
  rep.cells_before = old.cells.size();
  const OldVoxels o = seed_old_cells(old, 1.0 / cfg.ndtom.resolution_m, cfg.prior_logodds, om);
  const Candidates candidates = observe_drive(seq, frames, cfg, filter, o, om, rep, progress);
  map::MapFileContent out;
  out.info = old.info;
  decide_old_voxels(old, o, om, cfg, min_points, out, rep);
  add_new_cells(old, o, candidates, om, cfg, min_points, out, rep);
  rep.cells_after = out.cells.size();
  rep.ndtom_cells = om.num_cells();
  rep.ndtom_bytes = om.memory_bytes();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (report) *report = std::move(rep);
  return out;
}

void write_change_png(const std::filesystem::path& png, const MapUpdateReport& r, double px) {
  Eigen::AlignedBox2d box;
  for (const auto* v : {&r.kept_at, &r.changed_at, &r.removed_at, &r.added_at}) {
    for (const auto& p : *v) box.extend(p.head<2>());
  }
  if (box.isEmpty()) box.extend(Eigen::Vector2d::Zero());
  box.extend(box.min() - Eigen::Vector2d::Constant(5));
  box.extend(box.max() + Eigen::Vector2d::Constant(5));
  const int W = static_cast<int>(box.sizes().x() / px) + 1,
            H = static_cast<int>(box.sizes().y() / px) + 1;
  if (static_cast<double>(W) * H > 1e8)
    throw InvalidArgument(png.string() + ": image too large; use a coarser pixel");
  std::vector<std::uint8_t> img(static_cast<std::size_t>(W) * H * 3, 255);
  const auto draw = [&](const std::vector<Eigen::Vector3d>& pts, std::array<std::uint8_t, 3> col,
                        int rad) {
    for (const auto& p : pts) {
      const int c = static_cast<int>((p.x() - box.min().x()) / px),
                row = static_cast<int>((box.max().y() - p.y()) / px);
      for (int dr = -rad; dr <= rad; ++dr)
        for (int dc = -rad; dc <= rad; ++dc) {
          if (row + dr < 0 || row + dr >= H || c + dc < 0 || c + dc >= W) continue;
          std::copy(col.begin(), col.end(),
                    img.begin() + 3 * (static_cast<std::size_t>(row + dr) * W + c + dc));
        }
    }
  };
  draw(r.kept_at, {170, 170, 170}, 0);
  draw(r.changed_at, {255, 150, 0}, 1);
  draw(r.removed_at, {220, 0, 0}, 1);
  draw(r.added_at, {0, 170, 0}, 1);
  io::write_png_rgb(png, W, H, img);
}

}  // namespace ndtkit::update
