// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit experiment positioning`: ROADVIEW D5.7's positioning experiment (§3.3, Tables 3 and 4).
// Simulated mode: both drives of a scenario are generated; NDT and EA-NDT maps at 1 m come from
// drive 1 and its georeferenced poses (or its true poses, --map-poses truth); drive 2 is
// positioned with D2D at source cells of 1, 2 and 4 m; the online GNSS row is evaluated too.
// KITTI mode (--sequence): maps from the even scans, the odd ones positioned from a perturbed
// start, once with maps and reference from the sequence's poses.txt and once from our lidar
// odometry (the lidar-consistent reference).
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>

#include "experiments.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/georef/georef.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/scenario.hpp"
#include "shared.hpp"

namespace ndtkit::experiments {
using namespace ndtkit::app;  // NOLINT: the shared app helpers
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The reference trajectory of a sequence (poses at the scans' stamps).
io::Trajectory reference(const io::ScanSource& seq, const std::vector<std::size_t>& frames) {
  io::Trajectory t;
  for (const auto f : frames) {
    t.stamps.push_back(seq.stamp(f));
    t.poses.push_back(seq.T_lidar0_lidar(f));
  }
  return t;
}

nlohmann::json eval_row(const io::Trajectory& gt, const io::Trajectory& est, bool rotation) {
  const eval::PosePairs pairs = eval::matched(gt, est, 0.01);
  const eval::PositioningReport r = eval::evaluate_positioning(pairs);
  nlohmann::json j{{"scans", r.scans},
                   {"success_pct", r.success_pct},
                   {"ate_pos_m", r.ate_pos_m},
                   {"ate_pos_success_m", r.ate_pos_success_m}};
  j["ate_rot_deg"] = rotation ? nlohmann::json(r.ate_rot_deg) : nlohmann::json(nullptr);
  j["ate_rot_success_deg"] =
      rotation ? nlohmann::json(r.ate_rot_success_deg) : nlohmann::json(nullptr);
  // Horizontal and height errors (ROADVIEW D5.7 Figure 6), summarised and per scan with the
  // distance travelled along the reference (for scripts/plot_positioning.py).
  std::vector<double> h, v, dist;
  double travelled = 0.0;
  for (std::size_t i = 0; i < r.err_t.size(); ++i) {
    if (i > 0) travelled += (pairs.ref[i].translation() - pairs.ref[i - 1].translation()).norm();
    dist.push_back(travelled);
    h.push_back(r.err_t[i].head<2>().norm());
    v.push_back(std::abs(r.err_t[i].z()));
  }
  const auto hs = eval::statistics(h), vs = eval::statistics(v);
  j["rms_pos_axes_m"] = to_json(r.rms_pos_axes_m);  // along-track, lateral, height (ndtkit eval)
  j["mean_pos_axes_m"] = to_json(r.mean_pos_axes_m);
  if (rotation) {
    j["rms_rot_axes_deg"] = to_json(r.rms_rot_axes_deg);  // roll, pitch, yaw
    j["mean_rot_axes_deg"] = to_json(r.mean_rot_axes_deg);
  }
  j["horizontal_error_m"] = {{"median", hs.median}, {"max", hs.max}};
  j["height_error_m"] = {{"median", vs.median}, {"max", vs.max}};
  j["per_scan"] = {{"distance_m", dist}, {"horizontal_error_m", h}, {"height_error_m", v}};
  return j;
}

/// The online GNSS solution as a trajectory (positions; orientation copied from the reference
/// so that only the position is judged: a single antenna gives no attitude).
io::Trajectory gnss_trajectory(const std::vector<io::GnssFix>& fixes, const io::Trajectory& gt) {
  io::Trajectory t;
  for (const io::GnssFix& f : fixes) {
    for (std::size_t i = 0; i < gt.size(); ++i) {
      if (std::abs(gt.stamps[i] - f.t) < 0.01) {
        Eigen::Isometry3d T = gt.poses[i];
        T.translation() = f.position;
        t.stamps.push_back(f.t);
        t.poses.push_back(T);
        break;
      }
    }
  }
  return t;
}

std::string fmt_or_dash(const nlohmann::json& v, const char* f) {
  return v.is_null() ? "–" : fmt::format(fmt::runtime(f), v.get<double>());
}

std::string table3(const nlohmann::json& rows) {
  std::string s =
      "| Method | Success % | ATE pos (m) | ATE rot (°) | ATE pos, successful (m) | ATE rot, "
      "successful (°) | median ms | p95 ms |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    s += fmt::format("| {} | {:.1f} | {} | {} | {} | {} | {} | {} |\n",
                     r["method"].get<std::string>(), r["success_pct"].get<double>(),
                     fmt_or_dash(r["ate_pos_m"], "{:.3f}"), fmt_or_dash(r["ate_rot_deg"], "{:.3f}"),
                     fmt_or_dash(r["ate_pos_success_m"], "{:.3f}"),
                     fmt_or_dash(r["ate_rot_success_deg"], "{:.3f}"),
                     fmt_or_dash(r.value("median_ms", nlohmann::json()), "{:.1f}"),
                     fmt_or_dash(r.value("p95_ms", nlohmann::json()), "{:.1f}"));
  }
  return s;
}

std::string table4(const nlohmann::json& maps) {
  std::string s =
      "| Map | Cells | Size, Eq. 8 (bytes) | File (bytes) | Share of the NDT map | File, share of "
      "the NDT map's Eq. 8 bytes |\n"
      "|---|---|---|---|---|---|\n";
  double ndt = maps[0]["size_eq8_bytes"].get<double>();
  for (const auto& m : maps) {
    if (m["map_type"] == "ndt") ndt = m["size_eq8_bytes"].get<double>();  // share within each set
    s += fmt::format("| {} | {} | {} | {} | {:.1f} % | {:.1f} % |\n", m["name"].get<std::string>(),
                     m["cells"].get<std::size_t>(), m["size_eq8_bytes"].get<std::size_t>(),
                     m["bytes"].get<std::size_t>(), 100.0 * m["size_eq8_bytes"].get<double>() / ndt,
                     100.0 * m["bytes"].get<double>() / ndt);
  }
  return s;
}

/// One map set of the experiment: maps from one set of poses, judged against one reference.
struct MapSet {
  const config::Config& cfg;
  const PositioningOptions& o;
  fs::path out;
  std::string suffix;     ///< appended to map and method names
  std::string reference;  ///< "ground_truth" (poses.txt / true poses) or "lidar_odometry"
  std::string tag() const { return reference == "ground_truth" ? "" : "_" + reference; }
};

/// NDT and EA-NDT maps at 1 m from `frames` of `seq` (Table 4 rows).
nlohmann::json build_maps(const MapSet& set, const io::ScanSource& seq,
                          const std::vector<std::size_t>& frames) {
  const config::Config& cfg = set.cfg;
  const fs::path ndt_path = set.out / "maps" / ("ndt_1m" + set.tag() + ".ndtmap"),
                 ea_path = set.out / "maps" / ("ea-ndt_1m" + set.tag() + ".ndtmap");
  auto t0 = Clock::now();
  map::NdtMapConfig mc = cfg.map;
  mc.cell_size_m = 1.0;
  map::save_ndt_map(ndt_path,
                    map::build_ndt_map(seq, frames, mc, {.min_range_m = cfg.source.min_range_m},
                                       cfg.registration.num_threads),
                    cfg.map_file);
  spdlog::info("[maps] NDT 1 m{}: {:.1f} s", set.suffix, since(t0));
  t0 = Clock::now();
  eandt::EaNdtConfig ec = cfg.eandt;
  ec.cell_size_m = 1.0;
  map::ScanFilter filter;
  filter.min_range_m = cfg.source.min_range_m;
  const auto labeller = seq.has_labels() ? eandt::Labeller::truth : eandt::Labeller::geometric;
  const auto voxels =
      eandt::aggregate_scans(seq, frames, ec, filter, labeller, cfg.registration.num_threads);
  eandt::save_ea_ndt_map(ea_path, eandt::build_ea_ndt(voxels, ec, cfg.registration.num_threads),
                         cfg.map_file);
  spdlog::info("[maps] EA-NDT 1 m{}: {:.1f} s", set.suffix, since(t0));
  nlohmann::json maps = nlohmann::json::array();
  for (const auto& [name, path] :
       {std::pair{"NDT 1 m", ndt_path}, std::pair{"EA-NDT 1 m", ea_path}}) {
    const auto info = map::read_map_file(path).info;
    maps.push_back({{"name", name + set.suffix},
                    {"map_type", map::to_string(info.type)},
                    {"file", path.string()},
                    {"cells", info.cells},
                    {"bytes", info.file_bytes},
                    {"size_eq8_bytes", info.cells * info.cell_bytes},
                    {"reference", set.reference}});
  }
  return maps;
}

/// Positions `frames` of the sequence at `seq_dir` on every map with every source cell size and
/// evaluates against `ref` (Table 3 rows). `poses` replaces poses.txt as the start reference.
nlohmann::json position(const MapSet& set, const nlohmann::json& maps, const fs::path& seq_dir,
                        const std::string& frames, const std::string& init_perturb,
                        const std::string& gnss, const PosesOption& poses,
                        const io::Trajectory& ref) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& m : maps) {
    for (const double cell : set.o.source_cells) {
      const std::string type = m["map_type"].get<std::string>();
      const std::string tag = fmt::format("{}_{}m{}", type, cell, set.tag());
      PositioningRun run;
      run.map = m["file"].get<std::string>();
      run.drive = seq_dir.string();
      run.frames = frames;
      run.poses = poses;
      run.gnss = gnss;
      run.perturb = parse_pose(init_perturb, "--init-perturb");
      run.source_cell_m = cell;
      run.trajectory = set.out / "estimates" / (tag + ".tum");
      run.report = set.out / "estimates" / (tag + ".json");
      const nlohmann::json s = position_drive(set.cfg, run);
      nlohmann::json row = eval_row(ref, io::read_tum(run.trajectory), true);
      row["method"] = fmt::format("{} {} m{}", type == "ndt" ? "NDT" : "EA-NDT", cell, set.suffix);
      row["map_type"] = type;
      row["source_cell_m"] = cell;
      row["map_bytes"] = m["bytes"];
      row["reference"] = set.reference;
      row["estimate"] = run.trajectory.string();
      row["median_ms"] = s["median_ms"];
      row["p95_ms"] = s["p95_ms"];
      row["first_ms"] = s["first_ms"];
      row["p95_tracking_ms"] = s["p95_tracking_ms"];
      row["registered"] = s["ok"];
      row["recovered"] = s["recovered"];
      spdlog::info(
          "[positioning] {}: success {:.1f} %, ATE {:.3f} m / {:.3f} deg, median {:.1f} ms",
          row["method"].get<std::string>(), row["success_pct"].get<double>(),
          row["ate_pos_m"].get<double>(), row["ate_rot_deg"].get<double>(),
          s["median_ms"].get<double>());
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace

Outcome run_positioning(const PositioningOptions& o) {
  const auto t_all = Clock::now();
  config::Config cfg = load(o.common);
  const fs::path out = o.out;
  fs::create_directories(out / "maps");
  fs::create_directories(out / "estimates");
  fs::path map_seq_dir, loc_seq_dir;
  std::string map_frames = "0:", loc_frames = "0:", init_perturb = o.init_perturb;
  std::string gnss = "online";
  nlohmann::json meta;
  if (o.sequence.empty()) {
    sim::Scenario sc = sim::load_scenario(o.scenario);
    if (o.seed_given) sc.seed = o.seed;
    if (sc.drives.size() < 2) throw InvalidArgument("the scenario needs two drives");
    for (auto& d : sc.drives) {
      if (o.duration > 0.0) d.duration_s = o.duration;
      if (o.weather == "clear") d.weather = sim::Weather{};
    }
    sc.validate();
    for (std::size_t i = 0; i < 2; ++i) {
      const auto t0 = Clock::now();
      spdlog::info("[sim] drive {} '{}': {:.0f} s", i + 1, sc.drives[i].name,
                   sc.drives[i].duration_s);
      sim::write_drive(sc, i, out / "sim" / sc.drives[i].name,
                       std::max(1, cfg.registration.num_threads));
      spdlog::info("[sim]   done in {:.1f} s", since(t0));
    }
    map_seq_dir = out / "sim" / sc.drives[0].name;
    loc_seq_dir = out / "sim" / sc.drives[1].name;
    if (init_perturb.empty()) init_perturb = "0.5 0.3 0 0 0 2";
    meta = {{"scenario", sc.name},
            {"seed", sc.seed},
            {"weather", o.weather},
            {"duration_s", sc.drives[0].duration_s},
            {"map_drive", sc.drives[0].name},
            {"positioning_drive", sc.drives[1].name},
            {"map_poses", "true poses of the map drive"}};
  } else {
    map_seq_dir = loc_seq_dir = o.sequence;
    map_frames = "0::2";
    loc_frames = "1::2";
    gnss = "none";
    if (init_perturb.empty()) init_perturb = "1 0 0 0 0 5";
    meta = {{"sequence", o.sequence},
            {"map_frames", map_frames},
            {"positioning_frames", loc_frames},
            {"map_poses", "the sequence's poses.txt"}};
  }
  meta["init_perturb"] = init_perturb;
  MapSet set{cfg, o, out, "", "ground_truth"};
  std::shared_ptr<const io::ScanSource> map_seq = open_sequence(map_seq_dir.string()),
                                        loc_seq = open_sequence(loc_seq_dir.string());
  if (o.sequence.empty() && o.map_poses == "georef") {
    // ROADVIEW D5.7 builds its maps from the georeferenced map drive (§3.1): the graph of lidar
    // odometry, loops and post-processed GNSS, not from poses no survey would have.
    const auto t0 = Clock::now();
    const georef::GeorefResult g = georef::georeference(*map_seq, map_seq->gnss(io::GnssKind::ppk),
                                                        map_seq->imu(), cfg.georef);
    const georef::GeorefVariant& best = g.best();
    io::Trajectory poses;
    poses.frame = g.frame;
    poses.stamps = g.stamps;
    poses.poses = best.poses;
    const fs::path file = out / "reference" / "map_drive_georef.tum";
    fs::create_directories(file.parent_path());
    io::write_tum(file, poses);
    const io::Trajectory truth = reference(*map_seq, io::parse_frame_range("0:", map_seq->size()));
    const eval::PositioningReport e = eval::evaluate_positioning(eval::matched(truth, poses, 0.01));
    spdlog::info(
        "[georef] map drive: {} poses, ATE {:.3f} m / {:.3f} deg against the truth ({:.1f} s) -> "
        "{}",
        best.name, e.ate_pos_m, e.ate_rot_deg, since(t0), file.string());
    map_seq = std::make_shared<io::WithPoses>(map_seq, best.poses, file.string());
    meta["map_poses"] = fmt::format("ndtkit georef ({}, PPK GNSS) of the map drive", best.name);
    meta["map_poses_file"] = file.string();
    meta["map_poses_ate_pos_m"] = e.ate_pos_m;
    meta["map_poses_ate_rot_deg"] = e.ate_rot_deg;
  }
  const auto mframes = io::parse_frame_range(map_frames, map_seq->size());
  const auto lframes = io::parse_frame_range(loc_frames, loc_seq->size());
  const io::Trajectory gt = reference(*loc_seq, lframes);
  nlohmann::json maps = build_maps(set, *map_seq, mframes);
  nlohmann::json rows = position(set, maps, loc_seq_dir, loc_frames, init_perturb, gnss, {}, gt);
  if (!o.sequence.empty()) {
    // The lidar-consistent reference: KITTI's poses do not fit its own scans exactly,
    // so the same experiment is repeated with maps and reference from our lidar odometry
    // (georef::run_odometry, the poses `ndtkit georef` writes) over all scans.
    const auto t0 = Clock::now();
    io::Trajectory lidar;
    lidar.frame = "lidar0";
    for (const auto& f : georef::run_odometry(*map_seq, {}, {}, cfg.georef))
      lidar.poses.push_back(f.T_odom_lidar);
    lidar.stamps = map_seq->stamps();
    const fs::path ref_file = out / "reference" / "lidar_odometry.tum";
    fs::create_directories(ref_file.parent_path());
    io::write_tum(ref_file, lidar);
    spdlog::info("[reference] lidar odometry over {} scans: {:.1f} s -> {}", lidar.size(),
                 since(t0), ref_file.string());
    map_seq = std::make_shared<io::WithPoses>(map_seq, lidar.poses, ref_file.string());
    loc_seq = std::make_shared<io::WithPoses>(loc_seq, lidar.poses, ref_file.string());
    MapSet lset{cfg, o, out, " (lidar ref.)", "lidar_odometry"};
    nlohmann::json lmaps = build_maps(lset, *map_seq, mframes);
    const nlohmann::json lrows =
        position(lset, lmaps, loc_seq_dir, loc_frames, init_perturb, gnss,
                 PosesOption{ref_file.string(), "tum"}, reference(*loc_seq, lframes));
    for (const auto& m : lmaps) maps.push_back(m);
    for (const auto& r : lrows) rows.push_back(r);
    meta["lidar_reference"] = ref_file.string();
  }
  if (const auto online = loc_seq->gnss(io::GnssKind::online);
      gnss == "online" && !online.empty()) {
    const io::Trajectory g = gnss_trajectory(online, gt);
    nlohmann::json row = eval_row(gt, g, false);
    row["method"] = "Online GNSS";
    row["map_type"] = "gnss";
    row["source_cell_m"] = nullptr;
    row["map_bytes"] = 0;
    rows.push_back(row);
  }
  const std::string t3 = table3(rows), t4 = table4(maps);
  io::write_file_atomic(out / "table3.md", t3);
  io::write_file_atomic(out / "table4.md", t4);
  const nlohmann::json result{{"experiment", "positioning"},
                              {"setup", meta},
                              {"maps", maps},
                              {"rows", rows},
                              {"time_s", since(t_all)}};
  write_results(out, result, cfg);
  spdlog::info("results: {}, {}, {} ({:.0f} s)", (out / "results.json").string(),
               (out / "table3.md").string(), (out / "table4.md").string(), since(t_all));
  return {result, "\nTable 3: positioning on the maps\n\n" + t3 + "\nTable 4: map sizes\n\n" + t4};
}

}  // namespace ndtkit::experiments
