// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_eandt: EA-NDT against NDT on one posed, labelled sequence, in one run. Maps from
// the map scans (default even), descriptivity on the held-out ones (default odd). Each variant
// is built in a child process of this program so that its peak memory is its own.
//   ndtkit_bench_eandt --sequence DIR [--frames 0::2] [--held-out 1::2] [--threads N] [--json]
// Rows: variant, cells, bytes, size_share_of_ndt, build_s, points_per_s, peak_rss_mb,
// mean_log_likelihood(_covered), coverage, resampled_entropy; plus the geometric labeller's
// agreement with the true labels per group (points); with labels, each EA-NDT row's cells per
// group (cells_per_group) and the NDT 1 m cells built from each group's points alone
// (ndt_1m_cells_per_group).
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/eandt/build.hpp"
#include "ndtkit/eval/descriptivity.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/map_scans.hpp"
#include "ndtkit/registration/target.hpp"

using namespace ndtkit;
namespace fs = std::filesystem;

namespace {

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

/// Builds one variant (ndt@S, ndt-all@S, ea@S or ea-geometric@S; an EA-NDT variant may end in
/// :gG, ground cells of G m; any variant may end in :w, DROR on every scan), writes it to `out`,
/// prints JSON. ndt-all keeps the points of transient classes (vehicles, people, outliers such as
/// snow returns): the voxel NDT map that a mapper without semantics builds from the same scans.
int build_variant(const std::string& variant, const io::ScanSource& seq,
                  const std::vector<std::size_t>& frames, int threads, const fs::path& out) {
  const auto at = variant.find('@');
  const std::string kind = variant.substr(0, at);
  const double cell = std::stod(variant.substr(at + 1));
  const auto g = variant.find(":g", at);
  // :w: DROR on every scan (the unlabelled mapper's weather filter, filters/weather.hpp)
  const bool weather = variant.find(":w", at) != std::string::npos;
  const auto t0 = std::chrono::steady_clock::now();
  map::BuildReport rep;
  if (kind == "ndt" || kind == "ndt-all") {
    map::NdtMapConfig c;
    c.cell_size_m = cell;
    const map::ScanFilter filter{
        .min_range_m = 0.5, .drop_transient = kind == "ndt", .weather_filter = weather};
    map::save_ndt_map(out, map::build_ndt_map(seq, frames, c, filter, threads, &rep));
  } else {
    eandt::EaNdtConfig c;
    c.cell_size_m = cell;
    if (g != std::string::npos) c.ground_cell_size_m = std::stod(variant.substr(g + 2));
    const auto labeller = kind == "ea" ? eandt::Labeller::truth : eandt::Labeller::geometric;
    const map::ScanFilter filter{.weather_filter = weather};
    const auto voxels = eandt::aggregate_scans(seq, frames, c, filter, labeller, threads, &rep);
    eandt::save_ea_ndt_map(out, eandt::build_ea_ndt(voxels, c, threads));
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << nlohmann::json{{"build_s", s},
                              {"points_in", rep.points_in},
                              {"points_per_s", rep.points_in / s},
                              {"peak_rss_mb", peak_rss_mb()}}
                   .dump()
            << "\n";
  return 0;
}

nlohmann::json run_child(const std::string& self, const std::string& args) {
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen((self + " " + args).c_str(), "r"), pclose);
  if (!p) throw std::runtime_error("cannot start " + self);
  std::string text;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p.get())) text += buf.data();
  return nlohmann::json::parse(text);
}

/// Where the NDT 1 m map's cells come from: for each EA-NDT group, the cells (at least
/// min_points_per_cell points) of the NDT map built from that group's points alone, as ndt@1
/// builds (transient classes dropped). A voxel holding several groups counts in each.
nlohmann::json ndt_cells_per_group(const io::ScanSource& seq,
                                   const std::vector<std::size_t>& frames) {
  const eandt::EaNdtConfig cfg;
  const map::NdtMapConfig mc;
  std::array<map::NdtMap, 4> maps{map::NdtMap{mc}, map::NdtMap{mc}, map::NdtMap{mc},
                                  map::NdtMap{mc}};
  for (const auto f : frames) {
    const PointCloud c = map::load_map_scan(seq, f, {.min_range_m = 0.5});
    for (std::size_t i = 0; i < c.size(); ++i) {
      const auto g = static_cast<int>(cfg.groups.group_of(Label::semantic(c.label[i])));
      maps[g].insert_point(c.xyz[i].cast<double>(), c.intensity[i]);
    }
  }
  nlohmann::json j;
  for (int g = 1; g < 4; ++g) {
    std::size_t n = 0;
    for (const auto& cell : maps[g].cells()) n += cell.count >= mc.min_points_per_cell;
    j[eandt::to_string(static_cast<eandt::Group>(g))] = n;
  }
  return j;
}

/// An EA-NDT map's cells per group of their label's top class.
nlohmann::json ea_cells_per_group(const map::MapFileContent& content) {
  const eandt::EaNdtConfig cfg;
  std::array<std::size_t, 4> n{};
  for (const auto& c : content.cells)
    ++n[static_cast<int>(cfg.groups.group_of(map::unpack_label_vector(c.label).class_a))];
  nlohmann::json j;
  for (int g = 1; g < 4; ++g) j[eandt::to_string(static_cast<eandt::Group>(g))] = n[g];
  return j;
}

/// The geometric labeller against the true labels, per EA-NDT group, weighted by points.
nlohmann::json labeller_agreement(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                                  int threads) {
  const eandt::EaNdtConfig cfg;
  const auto truth = eandt::aggregate_scans(seq, frames, cfg, {}, eandt::Labeller::truth, threads);
  std::vector<map::CellStats> stats;
  std::vector<eandt::Group> groups;
  for (const auto& [c, cv] : truth.classes()) {
    stats.insert(stats.end(), cv.stats.begin(), cv.stats.end());
    groups.insert(groups.end(), cv.stats.size(), cfg.groups.group_of(c));
  }
  const auto geo = eandt::label_geometric(stats);
  std::array<std::array<double, 4>, 4> m{};  // [truth][geometric]
  for (std::size_t i = 0; i < stats.size(); ++i) {
    m[static_cast<int>(groups[i])][static_cast<int>(cfg.groups.group_of(geo[i]))] += stats[i].count;
  }
  nlohmann::json j;
  double agree = 0.0, total = 0.0;
  for (int t = 0; t < 4; ++t) {
    double row = 0.0;
    for (int g = 0; g < 4; ++g) row += m[t][g];
    if (t != 0) {
      agree += m[t][t];
      total += row;
    }
    nlohmann::json r;
    for (int g = 0; g < 4; ++g)
      r[eandt::to_string(static_cast<eandt::Group>(g))] = row > 0 ? m[t][g] / row : 0.0;
    j["truth_" + std::string(eandt::to_string(static_cast<eandt::Group>(t)))] = r;
  }
  j["agreement_static_points"] = total > 0 ? agree / total : 0.0;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  ndtkit::retain_freed_memory();  // as the ndtkit program does
  std::string sequence, frames_spec = "0::2", held_spec = "1::2", variant, out_path;
  std::string variants = "ndt@1,ndt-all@1,ndt@1.5,ndt@2,ea@1,ea@1.5,ea-geometric@1";
  int threads = 2;
  bool json = false;
  CLI::App app("ndtkit_bench_eandt: EA-NDT and NDT maps, each built in its own process");
  app.add_option("--sequence", sequence, "sequence (SemanticKITTI layout)")->required();
  app.add_option("--frames", frames_spec, "map scans, A:B[:STEP]");
  app.add_option("--held-out", held_spec, "held-out scans for descriptivity, A:B[:STEP]");
  app.add_option("--threads", threads, "threads")->check(CLI::PositiveNumber);
  app.add_option("--variants", variants,
                 "comma-separated variants: ndt@S, ndt-all@S, ea@S, ea-geometric@S; ea variants "
                 "may end in :gG (ground cells of G m); any variant in :w (DROR weather filter)");
  app.add_option("--variant", variant, "internal: build this one variant (child process)")
      ->group("");
  app.add_option("--out", out_path, "internal: the child's map file")->group("");
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    const io::KittiSequence seq(sequence);
    const auto frames = io::parse_frame_range(frames_spec, seq.size());
    if (!variant.empty()) return build_variant(variant, seq, frames, threads, out_path);
    const auto held = io::parse_frame_range(held_spec, seq.size());
    const fs::path dir =
        fs::temp_directory_path() / ("ndtkit_bench_eandt_" + std::to_string(getpid()));
    fs::create_directories(dir);
    // Held-out points of the classes EA-NDT models (a fair test for both map kinds).
    const eandt::EaNdtConfig cfg;
    std::vector<Eigen::Vector3d> pts;
    for (const auto f : held) {
      const PointCloud c = map::load_map_scan(seq, f, {});
      for (std::size_t i = 0; i < c.size(); ++i) {
        if (c.has_labels() &&
            cfg.groups.group_of(Label::semantic(c.label[i])) == eandt::Group::dropped)
          continue;
        pts.push_back(c.xyz[i].cast<double>());
      }
    }
    nlohmann::json rows = nlohmann::json::array();
    double ndt1_bytes = 0.0, ndt_all1_bytes = 0.0;
    FILE* table = json ? stderr : stdout;  // with --json, stdout holds only the JSON
    std::size_t start = 0;
    while (start < variants.size()) {
      const std::size_t comma = variants.find(',', start);
      const std::string v =
          variants.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      start = comma == std::string::npos ? variants.size() : comma + 1;
      // Without labels there are no true labels, and nothing transient to keep.
      if ((v.rfind("ea@", 0) == 0 || v.rfind("ndt-all@", 0) == 0) && !seq.has_labels()) continue;
      const fs::path file = dir / (v + ".ndtmap");
      nlohmann::json r =
          run_child(argv[0], "--sequence '" + sequence + "' --frames " + frames_spec +
                                 " --threads " + std::to_string(threads) + " --variant " + v +
                                 " --out '" + file.string() + "'");
      const map::MapFileContent content = map::read_map_file(file);
      const auto target = registration::make_target(content);
      const auto ll = eval::map_log_likelihood(target, pts, threads);
      eval::EntropyConfig ec;
      ec.num_threads = threads;
      ec.max_points = 50000;
      const double ent = eval::point_cloud_entropy(eval::sample_map(target, 50000, 1), ec);
      const double bytes = static_cast<double>(content.info.file_bytes);
      if (v == "ndt@1") ndt1_bytes = bytes;
      if (v == "ndt-all@1") ndt_all1_bytes = bytes;
      r["variant"] = v;
      r["cells"] = content.info.cells;
      r["bytes"] = bytes;
      r["size_eq8_bytes"] = content.info.cells * content.info.cell_bytes;
      r["mean_log_likelihood"] = ll.mean_log_likelihood;
      r["mean_log_likelihood_covered"] = ll.mean_log_likelihood_covered;
      r["coverage"] = ll.coverage;
      r["resampled_entropy"] = ent;
      if (v.rfind("ea@", 0) == 0) r["cells_per_group"] = ea_cells_per_group(content);
      rows.push_back(r);
    }
    // Shares of the NDT 1 m map (transient classes dropped) and of ndt-all@1 (every point).
    std::fprintf(table, "%-18s %7s %9s %7s %9s %8s %9s %8s %9s %9s %8s\n", "variant", "cells",
                 "bytes", "share", "share_all", "build_s", "Mpts/s", "rss_MB", "loglik", "ll_cov",
                 "cover%");
    for (auto& r : rows) {
      const double bytes = r["bytes"].get<double>();
      r["size_share_of_ndt"] = ndt1_bytes > 0 ? bytes / ndt1_bytes : 0.0;
      r["size_share_of_ndt_all"] = ndt_all1_bytes > 0 ? bytes / ndt_all1_bytes : 0.0;
      std::fprintf(table, "%-18s %7zu %9.0f %6.1f%% %8.1f%% %8.2f %9.2f %8.0f %9.3f %9.3f %8.2f\n",
                   r["variant"].get<std::string>().c_str(), r["cells"].get<std::size_t>(), bytes,
                   100.0 * r["size_share_of_ndt"].get<double>(),
                   100.0 * r["size_share_of_ndt_all"].get<double>(), r["build_s"].get<double>(),
                   r["points_per_s"].get<double>() / 1e6, r["peak_rss_mb"].get<double>(),
                   r["mean_log_likelihood"].get<double>(),
                   r["mean_log_likelihood_covered"].get<double>(),
                   100.0 * r["coverage"].get<double>());
    }
    nlohmann::json result{{"sequence", sequence},         {"map_frames", frames_spec},
                          {"held_out_frames", held_spec}, {"held_out_points", pts.size()},
                          {"threads", threads},           {"rows", rows}};
    if (seq.has_labels()) {
      // Each group's share of the NDT 1 m map against its EA-NDT cells (true labels): the
      // groups' ratios say where EA-NDT compresses and where k = area / cell area holds it.
      result["ndt_1m_cells_per_group"] = ndt_cells_per_group(seq, frames);
      for (const auto& r : rows) {
        if (!r.contains("cells_per_group")) continue;
        std::fprintf(table, "%-18s cells per group, EA-NDT / NDT 1 m from that group's points:",
                     r["variant"].get<std::string>().c_str());
        for (const auto& [g, n] : r["cells_per_group"].items()) {
          std::fprintf(table, " %s %zu / %zu", g.c_str(), n.get<std::size_t>(),
                       result["ndt_1m_cells_per_group"][g].get<std::size_t>());
        }
        std::fprintf(table, "\n");
      }
      result["geometric_labeller"] = labeller_agreement(seq, frames, threads);
      std::fprintf(table,
                   "geometric labeller agrees with the true labels on %.1f %% of static points\n",
                   100.0 * result["geometric_labeller"]["agreement_static_points"].get<double>());
    }
    fs::remove_all(dir);
    if (json) std::cout << result.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
