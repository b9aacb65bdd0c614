// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_occupancy: time per scan and memory of inserting the same scans with known poses
// into our NDT occupancy map (ndtom/occupancy_map.hpp, cluster-mean ray casting) and into
// OctoMap's OcTree::insertPointCloud (the peer, Debian liboctomap-dev), plain and discretised, at
// several resolutions, in one process. Also times NDT-OM's per-ray update and reports how well
// the cluster-mean map agrees with it (Saarinen et al. (IROS 2013) Eq. 9).
//   ndtkit_bench_occupancy [--sequence DIR | --scenario suburban] [--scans N] [--stride K]
//                          [--repeat R] [--resolutions 0.2,0.4,1.0] [--no-per-ray] [--json]
#include <fmt/format.h>
#include <octomap/OcTree.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>

#include "ndtkit/core/error.hpp"
#include "ndtkit/eval/metrics.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/ndtom/consistency.hpp"
#include "ndtkit/ndtom/occupancy_map.hpp"
#include "ndtkit/sim/drive.hpp"
#include "ndtkit/sim/scenario.hpp"

using namespace ndtkit;

namespace {

struct Scan {
  std::vector<Eigen::Vector3d> points;  // map frame
  Eigen::Vector3d origin;
};

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Scan to_scan(const PointCloud& cloud, const Eigen::Isometry3d& T_map_lidar) {
  Scan s{{}, T_map_lidar.translation()};
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    if (p.allFinite()) s.points.push_back(T_map_lidar * p);
  }
  return s;
}

struct NdtOmRun {
  std::vector<double> ms;
  double bytes_per_cell = 0;
  std::size_t cells = 0, gaussians = 0, rays = 0, visits = 0;
};

void run_ndtom(const std::vector<Scan>& scans, ndtom::NdtOmMap& map, NdtOmRun& r) {
  r.rays = r.visits = 0;
  for (const Scan& s : scans) {
    const auto t0 = std::chrono::steady_clock::now();
    const ndtom::InsertStats st = map.insert_points(s.points, s.origin);
    r.ms.push_back(ms_since(t0));
    r.rays += st.rays;
    r.visits += st.visits;
  }
  r.cells = map.num_cells();
  r.gaussians = map.num_gaussians();
  r.bytes_per_cell = static_cast<double>(map.memory_bytes()) / std::max<std::size_t>(1, r.cells);
}

struct OctoRun {
  std::vector<double> ms;
  double bytes_per_cell = 0;
  std::size_t leaves = 0;
};

void run_octomap(const std::vector<Scan>& scans, const std::vector<octomap::Pointcloud>& clouds,
                 double res, bool discretize, OctoRun& r) {
  octomap::OcTree tree(res);
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const auto& o = scans[k].origin;
    const auto t0 = std::chrono::steady_clock::now();
    tree.insertPointCloud(clouds[k], octomap::point3d(float(o.x()), float(o.y()), float(o.z())),
                          -1.0, false, discretize);
    r.ms.push_back(ms_since(t0));
  }
  r.leaves = tree.getNumLeafNodes();
  r.bytes_per_cell = static_cast<double>(tree.memoryUsage()) / std::max<std::size_t>(1, r.leaves);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ndtkit_bench_occupancy");
  std::string sequence, scenario = "suburban";
  std::size_t n_scans = 10, stride = 1;
  int repeat = 2;
  std::vector<double> resolutions = {0.2, 0.4, 1.0};
  bool json = false, skip_per_ray = false;
  app.add_option("--sequence", sequence,
                 "KITTI-layout sequence with poses (default: the simulated world)");
  app.add_option("--scenario", scenario,
                 "simulated scenario when no --sequence (highway|suburban|FILE)");
  app.add_option("--scans", n_scans, "scans to insert")->check(CLI::PositiveNumber);
  app.add_option("--stride", stride, "take every K-th scan")->check(CLI::PositiveNumber);
  app.add_option("--repeat", repeat, "interleaved repetitions; times are medians over all")
      ->check(CLI::PositiveNumber);
  app.add_option("--resolutions", resolutions, "voxel sizes, metres")->delimiter(',');
  app.add_flag("--no-per-ray", skip_per_ray, "skip NDT-OM's per-ray reference run");
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<Scan> scans;
    std::string data;
    if (!sequence.empty()) {
      const io::KittiSequence seq(sequence);
      if (!seq.has_poses())
        throw InvalidArgument(sequence + ": no poses.txt (known poses are needed)");
      for (std::size_t k = 0; k < seq.size() && scans.size() < n_scans; k += stride) {
        scans.push_back(to_scan(seq.scan(k), seq.T_lidar0_lidar(k)));
      }
      data = sequence;
    } else {
      const std::string path =
          scenario.find('/') == std::string::npos && scenario.find(".yaml") == std::string::npos
              ? std::string(NDTKIT_SCENARIO_DIR) + "/" + scenario + ".yaml"
              : scenario;
      const sim::Scenario sc = sim::load_scenario(path);
      const sim::DriveSimulator drive(sc, 0);
      for (std::size_t k = 0; k < drive.size() && scans.size() < n_scans; k += stride) {
        const sim::SimScan s = drive.scan(k);
        scans.push_back(to_scan(s.cloud, s.T_world_lidar));
      }
      data = fmt::format("sim:{} drive {} ({})", sc.name, sc.drives[0].name, sc.lidar.name);
    }
    std::size_t points = 0;
    for (const Scan& s : scans) points += s.points.size();
    const double mean_points = static_cast<double>(points) / std::max<std::size_t>(1, scans.size());
    std::vector<octomap::Pointcloud> clouds(scans.size());
    for (std::size_t k = 0; k < scans.size(); ++k) {
      clouds[k].reserve(scans[k].points.size());
      for (const auto& p : scans[k].points)
        clouds[k].push_back(float(p.x()), float(p.y()), float(p.z()));
    }

    nlohmann::json rows = nlohmann::json::array();
    for (const double res : resolutions) {
      ndtom::NdtOmConfig cfg;
      cfg.resolution_m = res;
      // Interleaved repetitions (fresh maps each time) so that drift of this shared machine
      // hits all three alike; the last repetition's maps are kept for the comparison below.
      NdtOmRun nd;
      OctoRun oc, od;
      ndtom::NdtOmMap clusters(cfg);
      for (int r = 0; r < repeat; ++r) {
        clusters = ndtom::NdtOmMap(cfg);
        run_ndtom(scans, clusters, nd);
        run_octomap(scans, clouds, res, false, oc);
        run_octomap(scans, clouds, res, true, od);
      }
      nlohmann::json row = {
          {"resolution_m", res},
          {"ndtom_ms", eval::percentile(nd.ms, 0.5)},
          {"ndtom_p95_ms", eval::percentile(nd.ms, 0.95)},
          {"octomap_ms", eval::percentile(oc.ms, 0.5)},
          {"octomap_discrete_ms", eval::percentile(od.ms, 0.5)},
          {"bytes_per_cell", nd.bytes_per_cell},
          {"octomap_bytes_per_cell", oc.bytes_per_cell},
          {"ndtom_cells", nd.cells},
          {"ndtom_gaussians", nd.gaussians},
          {"ndtom_rays_per_scan", static_cast<double>(nd.rays) / scans.size()},
          {"ndtom_visits_per_scan", static_cast<double>(nd.visits) / scans.size()},
          {"octomap_leaves", oc.leaves}};
      row["speedup_vs_octomap_discrete"] =
          row["octomap_discrete_ms"].get<double>() / row["ndtom_ms"].get<double>();
      row["speedup_vs_octomap"] = row["octomap_ms"].get<double>() / row["ndtom_ms"].get<double>();
      if (!skip_per_ray) {
        cfg.cluster_means = false;
        ndtom::NdtOmMap per_ray(cfg);
        NdtOmRun pr;
        run_ndtom(scans, per_ray, pr);
        const ndtom::ConsistencyScore s = ndtom::consistency_score(per_ray, clusters);
        row["ndtom_per_ray_ms"] = eval::percentile(pr.ms, 0.5);
        row["cluster_vs_per_ray_consistency"] = s.score;
        row["cluster_vs_per_ray_mean_l2"] = s.mean_l2;
      }
      rows.push_back(row);
    }
    nlohmann::json out = {{"data", data},
                          {"scans", scans.size()},
                          {"repeat", repeat},
                          {"mean_points_per_scan", mean_points},
                          {"rows", rows}};
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      fmt::print("{}: {} scans, {:.0f} points per scan\n", data, scans.size(), mean_points);
      fmt::print("{:>6} {:>9} {:>11} {:>13} {:>8} {:>9} {:>10} {:>9}\n", "res_m", "ndtom_ms",
                 "octomap_ms", "octo_disc_ms", "speedup", "B/cell", "octo_B/cell", "per_ray");
      for (const auto& r : rows) {
        fmt::print("{:>6.2f} {:>9.2f} {:>11.2f} {:>13.2f} {:>7.2f}x {:>9.1f} {:>10.1f} {:>9.2f}\n",
                   r["resolution_m"].get<double>(), r["ndtom_ms"].get<double>(),
                   r["octomap_ms"].get<double>(), r["octomap_discrete_ms"].get<double>(),
                   r["speedup_vs_octomap_discrete"].get<double>(),
                   r["bytes_per_cell"].get<double>(), r["octomap_bytes_per_cell"].get<double>(),
                   r.value("ndtom_per_ray_ms", 0.0));
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_occupancy: " << e.what() << "\n";
    return 1;
  }
}
