// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit experiment update`: the map of drive 1 is updated with drive 2 through an NDT
// occupancy map, checked against the simulator's true scenes, and both maps position drive 3
// (through drive 2's scene). Rows: NDT built and updated with labels; NDT built and updated
// without labels (moving and parked cars must be handled by occupancy alone); EA-NDT with labels.
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>

#include "experiments.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/labels.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"
#include "ndtkit/update/map_update.hpp"
#include "shared.hpp"

namespace ndtkit::experiments {
using namespace ndtkit::app;  // NOLINT: the shared app helpers
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

/// Semantic class of the nearest true surface within `r` of p (14 probe rays), 0 if none.
std::uint16_t surface_near(const sim::Raycaster& rc, const sim::World& w, const Eigen::Vector3d& p,
                           double r) {
  static const Eigen::Vector3d dirs[14] = {{1, 0, 0},
                                           {-1, 0, 0},
                                           {0, 1, 0},
                                           {0, -1, 0},
                                           {0, 0, 1},
                                           {0, 0, -1},
                                           Eigen::Vector3d(1, 1, 1).normalized(),
                                           Eigen::Vector3d(1, 1, -1).normalized(),
                                           Eigen::Vector3d(1, -1, 1).normalized(),
                                           Eigen::Vector3d(1, -1, -1).normalized(),
                                           Eigen::Vector3d(-1, 1, 1).normalized(),
                                           Eigen::Vector3d(-1, 1, -1).normalized(),
                                           Eigen::Vector3d(-1, -1, 1).normalized(),
                                           Eigen::Vector3d(-1, -1, -1).normalized()};
  double best = r;
  std::uint16_t cls = 0;
  for (const auto& d : dirs) {
    if (const auto hit = rc.cast(p, d, best)) {
      best = hit->range;
      cls = w.surfaces[hit->surface].semantic;
    }
  }
  return cls;
}

struct SceneCheck {
  const sim::World& before;
  const sim::World& after;
  const sim::Raycaster& rc_before;
  const sim::Raycaster& rc_after;
  double radius;
  std::uint16_t in_after(const Eigen::Vector3d& p) const {
    return surface_near(rc_after, after, p, radius);
  }
  std::uint16_t in_before(const Eigen::Vector3d& p) const {
    return surface_near(rc_before, before, p, radius);
  }
};

/// Cells of a map with no true surface of the new scene near them, and of those the ones on a
/// parked car of the old scene (a car that has moved away).
nlohmann::json stale_cells(const map::MapFileContent& m, const SceneCheck& sc) {
  std::size_t stale = 0, moved_car = 0;
  for (const auto& c : m.cells) {
    if (sc.in_after(c.mean) != 0) continue;
    ++stale;
    if (sc.in_before(c.mean) == sim::cls::car) ++moved_car;
  }
  return {{"cells", m.cells.size()}, {"not_in_new_scene", stale}, {"on_moved_cars", moved_car}};
}

map::NdtMap build_ndt(const io::ScanSource& seq, bool labels, const config::Config& cfg) {
  map::NdtMapConfig mc = cfg.map;
  mc.cell_size_m = 1.0;
  map::NdtMap m(mc, "lidar0");
  map::ScanFilter f;
  f.min_range_m = cfg.source.min_range_m;
  f.keep_labels = false;
  f.drop_transient = labels;
  const auto frames = io::parse_frame_range("0:", seq.size());
  map::accumulate_map_scans(
      seq, frames, f, cfg.registration.num_threads,
      [&](const PointCloud& c) { return map::build_ndt_map(c, mc); },
      [&](map::NdtMap&& part) { m.merge(part); });
  return m;
}

nlohmann::json position(const UpdateOptions& o, const fs::path& map, const fs::path& seq_dir,
                        const fs::path& out_stem) {
  PositioningRun run;
  run.map = map;
  run.drive = seq_dir.string();
  run.perturb = parse_pose("0.5 0.3 0 0 0 2", "start error");
  run.source_cell_m = o.source_cell;
  run.trajectory = out_stem.string() + ".tum";
  run.report = out_stem.string() + ".json";
  const nlohmann::json s = position_drive(load(o.common), run);
  const io::KittiSequence seq(seq_dir);
  io::Trajectory gt;
  gt.stamps = seq.stamps();
  gt.poses = seq.lidar_poses();
  const eval::PositioningReport r =
      eval::evaluate_positioning(eval::matched(gt, io::read_tum(run.trajectory), 0.01));
  return {{"success_pct", r.success_pct},
          {"ate_pos_m", r.ate_pos_m},
          {"ate_rot_deg", r.ate_rot_deg},
          {"median_ms", s["median_ms"]}};
}

}  // namespace

Outcome run_update(const UpdateOptions& o) {
  const auto t_all = Clock::now();
  config::Config cfg = load(o.common);
  const fs::path out = o.out;
  fs::create_directories(out / "maps");
  sim::Scenario sc = sim::load_scenario(o.scenario);
  if (sc.drives.size() < 3)
    throw InvalidArgument(o.scenario + ": needs three drives (map, update, test)");
  if (o.duration > 0) {
    for (auto& d : sc.drives) d.duration_s = o.duration;
  }
  const fs::path data = o.data.empty() ? out / "sim" : fs::path(o.data);
  for (std::size_t i = 0; i < 3; ++i) {
    if (!o.data.empty()) break;
    const auto t0 = Clock::now();
    sim::write_drive(sc, i, data / sc.drives[i].name, std::max(1, cfg.registration.num_threads));
    spdlog::info("[sim] {}: {:.1f} s", sc.drives[i].name, seconds_since(t0));
  }
  const fs::path d1 = data / sc.drives[0].name, d2 = data / sc.drives[1].name,
                 d3 = data / sc.drives[2].name;
  const io::KittiSequence s1(d1), s2(d2);
  const sim::World w_before = sim::generate_static_world(sc, 0),
                   w_after = sim::generate_static_world(sc, 1);
  const sim::Raycaster rc_before(w_before), rc_after(w_after);
  const SceneCheck check{w_before, w_after, rc_before, rc_after, 0.75};

  struct Variant {
    const char* name;
    bool ea;
    bool labels;
  };
  nlohmann::json rows = nlohmann::json::array();
  for (const Variant v :
       {Variant{"NDT, labels", false, true}, Variant{"NDT, no labels", false, false},
        Variant{"EA-NDT, labels", true, true}}) {
    const std::string tag = std::string(v.ea ? "ea-ndt" : "ndt") + (v.labels ? "" : "_nolabels");
    const fs::path stale_path = out / "maps" / (tag + "_stale.ndtmap");
    const fs::path new_path = out / "maps" / (tag + "_updated.ndtmap");
    auto t0 = Clock::now();
    if (v.ea) {
      eandt::EaNdtConfig ec = cfg.eandt;
      ec.cell_size_m = 1.0;
      map::ScanFilter filter;
      filter.min_range_m = cfg.source.min_range_m;
      const auto voxels =
          eandt::aggregate_scans(s1, io::parse_frame_range("0:", s1.size()), ec, filter,
                                 eandt::Labeller::truth, cfg.registration.num_threads);
      eandt::save_ea_ndt_map(
          stale_path, eandt::build_ea_ndt(voxels, ec, cfg.registration.num_threads), cfg.map_file);
    } else {
      map::save_ndt_map(stale_path, build_ndt(s1, v.labels, cfg), cfg.map_file);
    }
    const double t_build = seconds_since(t0);
    const map::MapFileContent stale = map::read_map_file(stale_path);
    map::ScanFilter filter;
    filter.min_range_m = cfg.source.min_range_m;
    filter.keep_labels = v.labels;
    filter.drop_transient = v.labels;
    update::MapUpdateConfig ucfg = cfg.update;
    ucfg.ndtom = cfg.ndtom;
    ucfg.num_threads = cfg.registration.num_threads;
    if (v.ea) {
      ucfg.keep_class = [&cfg](std::uint16_t c) {
        return cfg.eandt.groups.group_of(c) != eandt::Group::dropped;
      };
    }
    update::MapUpdateReport rep;
    map::MapFileContent updated =
        update::update_map(stale, s2, io::parse_frame_range("0:", s2.size()), ucfg, filter, &rep);
    updated.info.encoding = cfg.map_file;
    map::write_map_file(new_path, updated);
    update::write_change_png(out / (tag + "_changes.png"), rep);
    std::size_t removed_ok = 0, added_static = 0;
    for (const auto& p : rep.removed_at) removed_ok += check.in_after(p) == 0;
    for (const auto& p : rep.added_at) added_static += check.in_after(p) != 0;
    nlohmann::json row{{"variant", v.name},
                       {"map_type", v.ea ? "ea-ndt" : "ndt"},
                       {"labels", v.labels},
                       {"build_s", t_build},
                       {"update_s", rep.seconds},
                       {"ndtom_bytes_per_cell", static_cast<double>(rep.ndtom_bytes) /
                                                    std::max<std::size_t>(1, rep.ndtom_cells)},
                       {"kept", rep.kept},
                       {"changed", rep.changed},
                       {"removed", rep.removed},
                       {"removed_correct", removed_ok},
                       {"added", rep.added},
                       {"added_on_static_surface", added_static},
                       {"rejected_transient", rep.rejected_transient},
                       {"explained_by_old_cells", rep.explained},
                       {"stale_map", stale_cells(stale, check)},
                       {"updated_map", stale_cells(updated, check)}};
    spdlog::info(
        "[{}] {} -> {} cells: removed {} ({} where the new scene has no surface), added {} "
        "({} on a true surface), {} transient voxels rejected",
        v.name, rep.cells_before, rep.cells_after, rep.removed, removed_ok, rep.added, added_static,
        rep.rejected_transient);
    row["positioning_stale"] = position(o, stale_path, d3, out / (tag + "_stale"));
    row["positioning_updated"] = position(o, new_path, d3, out / (tag + "_updated"));
    spdlog::info("[{}] positioning {}: stale {:.1f} % / {:.3f} m, updated {:.1f} % / {:.3f} m",
                 v.name, sc.drives[2].name, row["positioning_stale"]["success_pct"].get<double>(),
                 row["positioning_stale"]["ate_pos_m"].get<double>(),
                 row["positioning_updated"]["success_pct"].get<double>(),
                 row["positioning_updated"]["ate_pos_m"].get<double>());
    rows.push_back(row);
  }
  const nlohmann::json result{{"experiment", "update"},
                              {"scenario", sc.name},
                              {"map_drive", sc.drives[0].name},
                              {"update_drive", sc.drives[1].name},
                              {"test_drive", sc.drives[2].name},
                              {"source_cell_m", o.source_cell},
                              {"rows", rows},
                              {"time_s", seconds_since(t_all)}};
  write_results(out, result, cfg);
  return {result, ""};
}

}  // namespace ndtkit::experiments
