// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_sim: ray-casting throughput of the simulated lidar (rays per second) and the time
// to simulate one kilometre of driving, on 1 and N threads, without file output.
//   ndtkit_bench_sim [--scenario YAML] [--scans N] [--threads N] [--json]
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "ndtkit/sim/lidar.hpp"
#include "ndtkit/sim/raycaster.hpp"
#include "ndtkit/sim/world_gen.hpp"

using namespace ndtkit::sim;

namespace {

/// Simulates `scans` sweeps at 1, 2, 4 .. max_threads threads. The table goes to stdout, or to
/// stderr with --json (stdout then holds only the JSON).
void run(const std::string& scenario, int scans, int max_threads, bool json) {
  const Scenario sc = load_scenario(scenario);
  FILE* table = json ? stderr : stdout;
  const auto t0 = std::chrono::steady_clock::now();
  const World world = generate_static_world(sc, 0);
  const Raycaster rc(world);
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Route route = sc.route();
  const DriveSpec& drive = sc.drives[0];
  nlohmann::json rows = nlohmann::json::array();
  std::fprintf(table,
               "scenario %s: %zu primitives, BVH built in %.2f s; lidar %s (%zu x %d rays/scan)\n",
               sc.name.c_str(), world.primitive_count(), build_s, sc.lidar.name.c_str(),
               sc.lidar.elevations_deg.size(), sc.lidar.columns);
  std::fprintf(table, "%8s %12s %14s %16s\n", "threads", "Mrays/s", "ms/scan", "s per km (10 Hz)");
  for (int th = 1; th <= max_threads; th *= 2) {
    std::vector<std::size_t> rays(scans);
    tbb::task_arena arena(th);
    const auto a = std::chrono::steady_clock::now();
    arena.execute([&] {
      tbb::parallel_for(0, scans, [&](int k) {
        std::mt19937_64 rng(k);
        SweepStats st;
        const PoseFn pose = [&](double t) { return vehicle_pose(route, drive.profile, t); };
        simulate_sweep(rc, world, nullptr, nullptr, pose, k * sc.lidar.period_s(), sc.lidar,
                       drive.weather, rng, &st);
        rays[k] = st.rays;
      });
    });
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    std::size_t total = 0;
    for (auto r : rays) total += r;
    const double per_km = secs / scans * (1000.0 / drive.profile.speed_mps) * sc.lidar.rate_hz;
    std::fprintf(table, "%8d %12.2f %14.1f %16.1f\n", th, total / secs / 1e6, 1000 * secs / scans,
                 per_km);
    rows.push_back({{"threads", th},
                    {"mrays_per_s", total / secs / 1e6},
                    {"ms_per_scan", 1000 * secs / scans},
                    {"s_per_km", per_km}});
  }
  if (json) std::cout << rows.dump(2) << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario = NDTKIT_SCENARIO_DIR "/highway.yaml";
  int scans = 40, max_threads = 2;
  bool json = false;
  CLI::App app("ndtkit_bench_sim: simulated lidar throughput");
  app.add_option("--scenario", scenario, "scenario YAML");
  app.add_option("--scans", scans, "scans simulated per thread count")->check(CLI::PositiveNumber);
  app.add_option("--threads", max_threads, "largest thread count")->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  try {
    run(scenario, scans, max_threads, json);
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_sim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
