// SPDX-License-Identifier: BSD-3-Clause
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "common.hpp"
#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/eval/descriptivity.hpp"
#include "ndtkit/interop/autoware.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/map/tiles.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/update/map_update.hpp"

namespace ndtkit::app {
namespace {

struct BuildOptions {
  CommonOptions common;
  std::string sequence, frames = "0:", type = "ndt", output, labeller = "auto", dump;
  std::string weather_filter = "none";
  std::string cloud, cloud_frame = "map";  ///< --cloud: a posed cloud instead of a sequence
  PosesOption poses;
  DriveOption drive;
  double cell_size = 0.0;
};

map::Progress progress_logger() {
  auto last =
      std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [last](std::size_t done, std::size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (done == total || now - *last > std::chrono::seconds(2)) {
      spdlog::info("  scan {}/{}", done, total);
      *last = now;
    }
  };
}

map::ScanFilter scan_filter(const BuildOptions& o, const config::Config& cfg) {
  return map_scan_filter(cfg, o.weather_filter == "dror");
}

eandt::Labeller labeller_for(const BuildOptions& o, bool labelled) {
  return map_labeller(o.labeller, labelled);
}

/// The EA-NDT map's 10 cm voxels from the scans of a sequence.
eandt::SemanticVoxels sequence_voxels(const BuildOptions& o, const config::Config& cfg,
                                      const io::ScanSource& seq,
                                      const std::vector<std::size_t>& frames,
                                      map::BuildReport& rep) {
  return eandt::aggregate_scans(seq, frames, cfg.eandt, scan_filter(o, cfg),
                                labeller_for(o, seq.has_labels()), cfg.registration.num_threads,
                                &rep, progress_logger());
}

/// Builds the EA-NDT map of `voxels`, writes it in `frame` (and the stage dumps), returns its
/// JSON extras.
nlohmann::json build_ea(const BuildOptions& o, const config::Config& cfg,
                        const eandt::SemanticVoxels& voxels, const std::string& frame, double t_agg,
                        const std::optional<io::Geodetic>& geodetic = std::nullopt) {
  const bool geometric = voxels.label_space() == map::LabelSpace::geometric;
  spdlog::info("  {} voxels of {} m in {} classes ({} labels), {:.2f} s", voxels.voxels(),
               cfg.eandt.voxel_m, voxels.classes().size(), geometric ? "geometric" : "true", t_agg);
  eandt::EaNdtReport er;
  eandt::StageDump dump;
  eandt::EaNdtMap m = eandt::build_ea_ndt(voxels, cfg.eandt, cfg.registration.num_threads, &er,
                                          o.dump.empty() ? nullptr : &dump);
  m.frame = frame;
  spdlog::info("  {} instances -> {} planes, {} cylinders, {} scattered -> {} cells", er.instances,
               er.planes, er.cylinders, er.scattered, er.cells);
  eandt::save_ea_ndt_map(o.output, m, cfg.map_file, geodetic);
  if (!o.dump.empty()) {
    std::filesystem::create_directories(o.dump);
    std::vector<std::int32_t> sem(dump.semantic.begin(), dump.semantic.end());
    io::write_id_ply(std::filesystem::path(o.dump) / "semantic.ply", dump.pos, sem);
    io::write_id_ply(std::filesystem::path(o.dump) / "instances.ply", dump.pos, dump.instance);
    io::write_id_ply(std::filesystem::path(o.dump) / "primitives.ply", dump.pos, dump.primitive);
    io::write_id_ply(std::filesystem::path(o.dump) / "cells.ply", dump.pos, dump.cell);
    spdlog::info("  stage dumps in {}", o.dump);
  }
  return {{"labeller", geometric ? "geometric" : "truth"},
          {"voxels", er.voxels},
          {"instances", er.instances},
          {"planes", er.planes},
          {"cylinders", er.cylinders},
          {"scattered", er.scattered},
          {"points_dropped_class", er.points_dropped_class},
          {"points_dropped_small", er.points_dropped_small},
          {"points_unexplained", er.points_unexplained},
          {"points_dropped_cells", er.points_dropped_cells},
          {"time_aggregate_s", t_agg},
          {"time_cluster_s", er.time_cluster_s},
          {"time_primitives_s", er.time_primitives_s},
          {"time_cells_s", er.time_cells_s}};
}

/// A map file's name, type, label space and size keys (ROADVIEW D5.7 Eq. 8 and on disk), as
/// `map build` and `map info` print them.
nlohmann::json size_json(const std::string& path, const map::MapFileInfo& info) {
  return {{"map", path},
          {"type", map::to_string(info.type)},
          {"label_space", map::to_string(info.label_space)},
          {"cells", info.cells},
          {"cell_bytes", info.cell_bytes},
          {"bytes", info.file_bytes},
          {"size_eq8_bytes", info.cells * info.cell_bytes},
          {"file_bytes", info.file_bytes},
          {"bytes_per_cell_on_disk",
           info.cells > 0 ? static_cast<double>(info.file_bytes) / info.cells : 0.0},
          {"encoding", map::to_string(info.encoding.kind)},
          {"cell_size_m", info.cell_size_m},
          {"geodetic_origin",
           info.geodetic_origin ? geodetic_json(*info.geodetic_origin) : nlohmann::json()}};
}

/// The quantisation of a compact map file and the largest error it allows per field.
nlohmann::json encoding_json(const map::MapFileInfo& info) {
  const map::MapEncoding& e = info.encoding;
  if (e.kind != map::MapEncodingKind::compact) return nlohmann::json::object();
  return {{"mean_levels", e.mean_levels},
          {"eigen_steps_per_octave", e.eigen_steps_per_octave},
          {"rotation_levels", e.rotation_levels},
          {"cells_per_block", e.cells_per_block},
          {"zstd_level", e.zstd_level},
          {"mean_tolerance_m", e.mean_tolerance_m(info.cell_size_m)},
          {"eigen_tolerance", e.eigen_tolerance()},
          {"rotation_tolerance", e.rotation_tolerance()}};
}

/// Writes the map of a cloud in the map frame (--cloud); returns the EA-NDT JSON extras. A cloud
/// has no sensor origin: no poses, no frame selection, no range gate, no DROR (its radius
/// follows the range from the sensor).
nlohmann::json build_from_cloud(const BuildOptions& o, const config::Config& cfg,
                                map::BuildReport& rep) {
  if (!o.poses.file.empty() || o.frames != "0:" || o.weather_filter != "none") {
    throw InvalidArgument("--poses, --frames and --weather-filter apply to --sequence only: " +
                          o.cloud + " is a cloud in the map frame");
  }
  const auto t0 = std::chrono::steady_clock::now();
  io::CloudReadReport read;
  const bool autoware = interop::is_autoware_tiles(o.cloud);
  PointCloud cloud =
      autoware ? interop::read_autoware_tiles(o.cloud) : io::read_cloud(o.cloud, &read);
  if (autoware) read.points_read = cloud.size();
  if (cloud.empty()) throw FormatError(o.cloud + ": no finite points");
  cloud.frame = o.cloud_frame;
  rep.points_in = read.points_read;
  rep.dropped_non_finite = read.dropped_non_finite;
  if (read.invalid_labels + read.invalid_rings > 0) {
    spdlog::warn(
        "{}: {} labels that are no label id and {} rings that are no ring number read as 0",
        o.cloud, read.invalid_labels, read.invalid_rings);
  }
  const bool ea = o.type == "ea-ndt";
  spdlog::info("building {} map from {} ({} points{}) at {} m", o.type, o.cloud, cloud.size(),
               cloud.has_labels() ? ", labelled" : "",
               ea ? cfg.eandt.cell_size_m : cfg.map.cell_size_m);
  if (ea) {
    const eandt::Labeller labeller = labeller_for(o, cloud.has_labels());
    eandt::SemanticVoxels voxels(cfg.eandt.voxel_m);
    try {
      voxels = eandt::aggregate_cloud(std::move(cloud), cfg.eandt, labeller);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(o.cloud + ": " + e.what());
    }
    rep.points_used = voxels.points();
    return build_ea(o, cfg, voxels, o.cloud_frame, seconds_since(t0));
  }
  if (cloud.has_labels()) cloud = map::without_transient(cloud);  // as from scans
  rep.points_used = cloud.size();
  map::save_ndt_map(o.output, map::build_ndt_map(cloud, cfg.map), cfg.map_file);
  return nlohmann::json::object();
}

/// Writes the map of a posed scan sequence (--sequence); returns the EA-NDT JSON extras.
nlohmann::json build_from_sequence(const BuildOptions& o, const config::Config& cfg,
                                   map::BuildReport& rep) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence, o.poses, o.drive);
  const io::ScanSource& seq = *drive;
  if (!seq.has_poses())
    throw InvalidArgument(o.sequence + ": map build needs poses.txt or --poses");
  const auto frames = io::parse_frame_range(o.frames, seq.size());
  const bool ea = o.type == "ea-ndt";
  spdlog::info("building {} map from {} scans of {} at {} m", o.type, frames.size(), o.sequence,
               ea ? cfg.eandt.cell_size_m : cfg.map.cell_size_m);
  // Poses in a recording's GNSS frame (georef's) place the map on Earth.
  const std::optional<io::Geodetic> geodetic = poses_geodetic_origin(o.poses);
  if (geodetic) spdlog::info("  the map frame's geodetic origin: {}", io::to_string(*geodetic));
  if (ea) {
    const eandt::SemanticVoxels voxels = sequence_voxels(o, cfg, seq, frames, rep);
    return build_ea(o, cfg, voxels, "lidar0", seconds_since(t0), geodetic);
  }
  const map::NdtMap m = map::build_ndt_map(seq, frames, cfg.map, scan_filter(o, cfg),
                                           cfg.registration.num_threads, &rep, progress_logger());
  map::save_ndt_map(o.output, m, cfg.map_file, geodetic);
  return nlohmann::json::object();
}

void run_build(const BuildOptions& o) {
  config::Config cfg = load(o.common);
  if (o.cell_size > 0.0) {
    cfg.map.cell_size_m = o.cell_size;
    cfg.eandt.cell_size_m = o.cell_size;
  }
  cfg.validate();
  if (o.sequence.empty() == o.cloud.empty()) {
    throw InvalidArgument("map build: give either --sequence DIR or --cloud FILE");
  }
  map::BuildReport rep;
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json extra =
      o.cloud.empty() ? build_from_sequence(o, cfg, rep) : build_from_cloud(o, cfg, rep);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const map::MapFileInfo info = map::read_map_file(o.output).info;
  if (rep.dropped_non_finite + rep.dropped_out_of_range > 0) {
    spdlog::warn("dropped {} non-finite points and {} beyond {:.0f} m", rep.dropped_non_finite,
                 rep.dropped_out_of_range, io::kMaxReturnRange_m);
  }
  spdlog::info("wrote {}: {} cells, {} B ({:.1f} s, {:.2f} M points/s)", o.output, info.cells,
               info.file_bytes, secs, rep.points_in / secs / 1e6);
  if (o.common.json) {
    nlohmann::json j = size_json(o.output, info);
    j.update({{"scans", rep.scans},
              {"points_in", rep.points_in},
              {"points_used", rep.points_used},
              {"weather_filter", o.weather_filter},
              {"dropped_non_finite", rep.dropped_non_finite},
              {"dropped_out_of_range", rep.dropped_out_of_range},
              {"time_s", secs},
              {"points_per_s", rep.points_in / secs}});
    if (!o.cloud.empty()) j["cloud"] = o.cloud;
    j.update(extra);
    std::cout << j.dump(2) << "\n";
  }
}

void run_info(const std::string& path, bool json) {
  const map::MapFileContent content = map::read_map_file(path);
  const map::MapFileInfo& info = content.info;
  nlohmann::json j = size_json(path, info);
  j.update({{"version", info.version},
            {"frame", info.frame},
            {"min_points_per_cell", info.min_points_per_cell},
            {"origin", {info.origin.x(), info.origin.y(), info.origin.z()}}});
  if (info.encoding.kind == map::MapEncodingKind::compact) j["quantisation"] = encoding_json(info);
  if (info.type == map::MapType::ea_ndt) {
    // Cells by the top class of their label vector (SemanticKITTI id as the key; "0": none).
    std::map<int, std::uint64_t> per_class;
    for (const auto& c : content.cells) ++per_class[map::unpack_label_vector(c.label).top()];
    nlohmann::json by = nlohmann::json::object();
    for (const auto& [id, n] : per_class) by[std::to_string(id)] = n;
    j["cells_per_class"] = by;
  }
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    for (const auto& [k, v] : j.items()) std::cout << k << ": " << v.dump() << "\n";
  }
}

struct ScoreOptions {
  CommonOptions common;
  std::string map, sequence, frames = "1::2", points = "mapped";
  std::size_t samples = 200000;
};

/// Descriptivity of a map on held-out scans: log-likelihood, coverage, entropy of
/// points resampled from the map.
void run_score(const ScoreOptions& o) {
  config::Config cfg = load(o.common);
  const map::MapFileContent content = map::read_map_file(o.map);
  const registration::NdtTarget target = registration::make_target(content);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence);
  const io::ScanSource& seq = *drive;
  if (!seq.has_poses()) throw InvalidArgument(o.sequence + ": map score needs poses.txt");
  const auto frames = io::parse_frame_range(o.frames, seq.size());
  map::ScanFilter filter;
  filter.min_range_m = cfg.source.min_range_m;
  std::vector<Eigen::Vector3d> pts;
  const bool mapped_only = o.points == "mapped" && seq.has_labels();
  map::accumulate_map_scans(
      seq, frames, filter, cfg.registration.num_threads,
      [&](const PointCloud& c) {
        std::vector<Eigen::Vector3d> v;
        v.reserve(c.size());
        for (std::size_t i = 0; i < c.size(); ++i) {
          if (mapped_only &&
              cfg.eandt.groups.group_of(Label::semantic(c.label[i])) == eandt::Group::dropped) {
            continue;
          }
          v.push_back(c.xyz[i].cast<double>());
        }
        return v;
      },
      [&](std::vector<Eigen::Vector3d>&& v) { pts.insert(pts.end(), v.begin(), v.end()); });
  const auto ll = eval::map_log_likelihood(target, pts, cfg.registration.num_threads);
  eval::EntropyConfig ec;
  ec.num_threads = cfg.registration.num_threads;
  ec.max_points = o.samples;
  const auto resampled = eval::sample_map(target, std::min(o.samples, pts.size()), 1);
  const double e_map = eval::point_cloud_entropy(resampled, ec);
  const double e_data = eval::point_cloud_entropy(pts, ec);
  const nlohmann::json j{{"map", o.map},
                         {"type", map::to_string(content.info.type)},
                         {"cells", content.info.cells},
                         {"bytes", content.info.file_bytes},
                         {"size_eq8_bytes", content.info.cells * content.info.cell_bytes},
                         {"held_out_points", pts.size()},
                         {"points", mapped_only ? "mapped classes" : "all"},
                         {"mean_log_likelihood", ll.mean_log_likelihood},
                         {"coverage", ll.coverage},
                         {"mean_log_likelihood_covered", ll.mean_log_likelihood_covered},
                         {"resampled_entropy", e_map},
                         {"data_entropy", e_data}};
  spdlog::info(
      "{}: {} cells, log-likelihood {:.3f} nats/point ({:.3f} on the {:.1f} % covered), "
      "entropy of resampled points {:.2f} (data {:.2f})",
      o.map, content.info.cells, ll.mean_log_likelihood, ll.mean_log_likelihood_covered,
      100.0 * ll.coverage, e_map, e_data);
  if (o.common.json) std::cout << j.dump(2) << "\n";
}

struct TileOptions {
  std::string map, output;
  double tile_size_m = 100.0;
  bool json = false;
};

/// `ndtkit map tile`: a map as tiles for windowed loading (map/tiles.hpp; localize --map DIR).
void run_tile(const TileOptions& o) {
  const map::MapFileContent m = map::read_map_file(o.map);
  const map::MapTilesInfo t = map::write_map_tiles(o.output, m, o.tile_size_m);
  std::size_t largest = 0;
  for (const auto& tile : t.tiles) largest = std::max<std::size_t>(largest, tile.cells);
  const nlohmann::json j{{"map", o.map},
                         {"output", o.output},
                         {"type", map::to_string(t.type)},
                         {"tile_size_m", t.tile_size_m},
                         {"tiles", t.tiles.size()},
                         {"cells", t.cells},
                         {"largest_tile_cells", largest}};
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    spdlog::info("{}: {} cells in {} tiles of {:.0f} m -> {}", o.map, t.cells, t.tiles.size(),
                 t.tile_size_m, o.output);
  }
}

struct EncodeOptions {
  CommonOptions common;
  std::string map, output, encoding;
};

/// `ndtkit map encode`: the same map with its cells stored as the configuration's map_file:
/// section (or --encoding) says, e.g. a raw map made compact.
void run_encode(const EncodeOptions& o) {
  const config::Config cfg = load(o.common);
  map::MapFileContent m = map::read_map_file(o.map);
  const map::MapFileInfo before = m.info;
  m.info.encoding = cfg.map_file;
  if (!o.encoding.empty()) m.info.encoding.kind = map::map_encoding_kind_from_string(o.encoding);
  const auto t0 = std::chrono::steady_clock::now();
  map::write_map_file(o.output, m);
  const double secs = seconds_since(t0);
  const map::MapFileInfo after = map::read_map_file(o.output).info;
  nlohmann::json j = size_json(o.output, after);
  j.update({{"input", size_json(o.map, before)}, {"encode_s", secs}});
  if (after.encoding.kind == map::MapEncodingKind::compact)
    j["quantisation"] = encoding_json(after);
  if (o.common.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    spdlog::info("{}: {} cells, {} B ({}) -> {}: {} B ({}, {:.1f} B per cell)", o.map, before.cells,
                 before.file_bytes, map::to_string(before.encoding.kind), o.output,
                 after.file_bytes, map::to_string(after.encoding.kind),
                 j["bytes_per_cell_on_disk"].get<double>());
  }
}

struct UpdateOptions {
  CommonOptions common;
  std::string map, sequence, output, frames = "0:", report, png, labels = "use";
  double min_static_s = -1.0;
};

/// `ndtkit map update`: folds a drive into a map with an NDT occupancy map.
void run_update(const UpdateOptions& o) {
  config::Config cfg = load(o.common);
  if (o.min_static_s >= 0) cfg.update.min_static_s = o.min_static_s;
  cfg.update.ndtom = cfg.ndtom;
  cfg.update.num_threads = cfg.registration.num_threads;
  cfg.validate();
  const map::MapFileContent old = map::read_map_file(o.map);
  const std::shared_ptr<const io::ScanSource> drive = open_sequence(o.sequence);
  const io::ScanSource& seq = *drive;
  const auto frames = io::parse_frame_range(o.frames, seq.size());
  map::ScanFilter filter;
  filter.min_range_m = cfg.source.min_range_m;
  filter.keep_labels = o.labels == "use";
  // Ignoring labels means the transient classes are not dropped either: the occupancy map alone
  // must keep moving objects out.
  filter.drop_transient = o.labels == "use";
  spdlog::info("updating {} ({} cells, {} m) with {} scans of {}", o.map, old.cells.size(),
               old.info.cell_size_m, frames.size(), o.sequence);
  if (old.info.type == map::MapType::ea_ndt) {
    // New EA-NDT cells only for the classes EA-NDT models.
    cfg.update.keep_class = [&cfg](std::uint16_t c) {
      return cfg.eandt.groups.group_of(c) != eandt::Group::dropped;
    };
  }
  update::MapUpdateReport rep;
  map::MapFileContent updated =
      update::update_map(old, seq, frames, cfg.update, filter, &rep, progress_logger());
  updated.info.encoding = cfg.map_file;
  map::write_map_file(o.output, updated);
  if (!o.png.empty()) update::write_change_png(o.png, rep);
  const nlohmann::json j{{"map", o.map},
                         {"output", o.output},
                         {"type", map::to_string(old.info.type)},
                         {"scans", rep.scans},
                         {"points", rep.points},
                         {"labels", o.labels},
                         {"cells_before", rep.cells_before},
                         {"cells_after", rep.cells_after},
                         {"kept", rep.kept},
                         {"removed", rep.removed},
                         {"added", rep.added},
                         {"changed", rep.changed},
                         {"rejected_transient", rep.rejected_transient},
                         {"explained_by_old_cells", rep.explained},
                         {"ndtom_cells", rep.ndtom_cells},
                         {"ndtom_bytes", rep.ndtom_bytes},
                         {"time_s", rep.seconds},
                         {"png", o.png}};
  if (!o.report.empty()) io::write_file_atomic(o.report, j.dump(2) + "\n");
  spdlog::info(
      "wrote {}: {} -> {} cells ({} kept, {} changed, {} removed, {} added, {} transient "
      "voxels rejected), {:.1f} s",
      o.output, rep.cells_before, rep.cells_after, rep.kept, rep.changed, rep.removed, rep.added,
      rep.rejected_transient, rep.seconds);
  if (o.common.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void register_map(CLI::App& app) {
  auto* map_cmd = app.add_subcommand("map", "build and inspect NDT maps");
  map_cmd->require_subcommand(1);
  auto bo = std::make_shared<BuildOptions>();
  auto* build = map_cmd->add_subcommand(
      "build", "build a map from a posed scan sequence or from a cloud in the map frame");
  build->add_option("--sequence", bo->sequence,
                    "the drive: a KITTI folder, a folder of scan files, a capture or a recording "
                    "(docs/drives.md)");
  add_drive_options(*build, bo->drive);
  build->add_option(
      "--cloud", bo->cloud,
      "instead of --sequence: a cloud in the map frame (.pcd or .ply; x y z, "
      "intensity and label when present), e.g. OUT/cloud.pcd of ndtkit georef, or "
      "a folder of Autoware's divided point-cloud map (pointcloud_map_metadata.yaml)");
  build->add_option("--cloud-frame", bo->cloud_frame,
                    "--cloud: the name of its frame, stored in the map file (default map)");
  build->add_option("--frames", bo->frames, "A:B[:STEP], B exclusive (default: all)");
  build->add_option("--type", bo->type, "map type")->check(CLI::IsMember({"ndt", "ea-ndt"}));
  build->add_option("--cell-size", bo->cell_size, "cell size, metres (default: config)");
  build
      ->add_option("--labeller", bo->labeller,
                   "EA-NDT labels: truth (the scans' labels), geometric, or auto (truth when "
                   "the sequence has labels)")
      ->check(CLI::IsMember({"auto", "truth", "geometric"}));
  build
      ->add_option(
          "--weather-filter", bo->weather_filter,
          "none, or dror: drop snow and rain returns from every scan before it enters "
          "the map (settings: localization.dror_*; for unlabelled scans, labelled ones drop "
          "the outlier class)")
      ->check(CLI::IsMember({"none", "dror"}));
  build
      ->add_option("--dump", bo->dump,
                   "EA-NDT: write the stage outputs (semantic, instances, primitives, cells) "
                   "as PLY into this directory")
      ->check(output_dir());
  build->add_option("-o,--output", bo->output, "map file to write")
      ->required()
      ->check(output_file());
  add_poses_option(*build, bo->poses, "e.g. OUT/poses.tum of ndtkit georef");
  add_common(*build, bo->common);
  build->callback([bo] { run_build(*bo); });

  auto so = std::make_shared<ScoreOptions>();
  auto* score = map_cmd->add_subcommand(
      "score", "descriptivity of a map on held-out scans: log-likelihood, coverage, entropy");
  score->add_option("--map", so->map, "map file (NDT or EA-NDT)")->required();
  score->add_option("--sequence", so->sequence, "posed sequence with the held-out scans")
      ->required();
  score->add_option("--frames", so->frames, "held-out scans A:B[:STEP] (default: odd, 1::2)");
  score
      ->add_option("--points", so->points,
                   "mapped: only points of classes EA-NDT models (labelled data), all: every "
                   "point")
      ->check(CLI::IsMember({"mapped", "all"}));
  score->add_option("--samples", so->samples, "points resampled from the map for the entropy");
  add_common(*score, so->common);
  score->callback([so] { run_score(*so); });

  auto uo = std::make_shared<UpdateOptions>();
  auto* upd = map_cmd->add_subcommand(
      "update", "fold a new drive into a map: remove what is gone, add new static structure");
  upd->add_option("--map", uo->map, "map file to update (NDT or EA-NDT)")->required();
  upd->add_option("--sequence", uo->sequence, "the new drive, posed in the map frame")->required();
  upd->add_option("-o,--output", uo->output, "updated map file")->required()->check(output_file());
  upd->add_option("--frames", uo->frames, "A:B[:STEP] of the new drive (default: all)");
  upd->add_option("--report", uo->report, "change report (JSON)");
  upd->add_option("--png", uo->png,
                  "top-down change image: kept grey, removed red, added green, changed orange");
  upd->add_option(
         "--labels", uo->labels,
         "use: drop the transient classes of labelled scans; ignore: treat the scans as unlabelled")
      ->check(CLI::IsMember({"use", "ignore"}));
  upd->add_option("--min-static-s", uo->min_static_s, "override update.min_static_s, s");
  add_common(*upd, uo->common);
  upd->callback([uo] { run_update(*uo); });

  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* info = map_cmd->add_subcommand("info", "print a map file's header and size");
  info->add_option("map", *path, "map file")->required();
  info->add_flag("--json", *json, "print JSON");
  info->callback([path, json] { run_info(*path, *json); });

  auto eo = std::make_shared<EncodeOptions>();
  auto* enc = map_cmd->add_subcommand(
      "encode", "rewrite a map file with its cells stored compact or raw (map_file: section)");
  enc->add_option("--map", eo->map, "map file (NDT or EA-NDT, any version)")->required();
  enc->add_option("-o,--output", eo->output, "map file to write")->required()->check(output_file());
  enc->add_option("--encoding", eo->encoding, "compact or raw (default: map_file.encoding)")
      ->check(CLI::IsMember({"compact", "raw"}));
  add_common(*enc, eo->common);
  enc->callback([eo] { run_encode(*eo); });

  auto to = std::make_shared<TileOptions>();
  auto* tile = map_cmd->add_subcommand(
      "tile", "split a map into square ground tiles (DIR/tiles.yaml) for windowed loading");
  tile->add_option("--map", to->map, "map file (NDT or EA-NDT)")->required();
  tile->add_option("-o,--output", to->output,
                   "tile directory to write (a tiling already there is replaced whole)")
      ->required()
      ->check(output_dir());
  tile->add_option("--tile-size", to->tile_size_m, "tile edge, m (default 100)")
      ->check(CLI::PositiveNumber);
  tile->add_flag("--json", to->json, "print JSON");
  tile->callback([to] { run_tile(*to); });
  register_map_export(*map_cmd);
}

}  // namespace ndtkit::app
