// SPDX-License-Identifier: BSD-3-Clause
// Builds an NDT map from one drive and positions a second drive on it, scan after scan.
//   map_and_localize SCENARIO.yaml [SECONDS]
// Both drives of the scenario (e.g. config/scenarios/suburban.yaml: months apart, the scene
// changed) are generated on demand by the simulator through the scan-source interface, so no file
// is written; a KITTI folder opened with io::open_scan_source goes through the same calls.
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "ndtkit/core/error.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/sim/drive.hpp"

using namespace ndtkit;

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: %s SCENARIO.yaml [SECONDS]\n", argv[0]);
    return 2;
  }
  try {
    sim::Scenario scenario = sim::load_scenario(argv[1]);
    if (scenario.drives.size() < 2)
      throw InvalidArgument(std::string(argv[1]) + ": needs two drives");
    const double seconds = argc == 3 ? std::stod(argv[2]) : 3.0;
    for (auto& d : scenario.drives) d.duration_s = seconds;
    scenario.lidar = sim::LidarModel::hdl64();
    const sim::SimulatedDrive map_drive(scenario, 0), drive(scenario, 1);

    // The map: every scan of the first drive at its reference pose, 1 m NDT cells.
    std::vector<std::size_t> frames(map_drive.size());
    std::iota(frames.begin(), frames.end(), std::size_t{0});
    const map::NdtMapConfig cells{};
    const map::NdtMap ndt = map::build_ndt_map(map_drive, frames, cells, map::ScanFilter{}, 2);
    const auto target =
        std::make_shared<const registration::NdtTarget>(registration::make_target(ndt));
    std::printf("map: %zu cells from %zu scans of %s\n", ndt.size(), frames.size(),
                map_drive.name().c_str());

    // Positioning: D2D with 2 m source cells from the first pose, constant-velocity prediction.
    localization::Localizer loc(*target, {}, {}, {}, cells);
    loc.set_map(target);
    const Isometry3d motion = drive.T_lidar0_lidar(0).inverse() * drive.T_lidar0_lidar(1);
    loc.reset(drive.T_lidar0_lidar(0), drive.stamp(0), motion, drive.stamp(1) - drive.stamp(0));
    std::size_t ok = 0;
    double sum_sq = 0.0;
    for (std::size_t k = 0; k < drive.size(); ++k) {
      const localization::ScanEstimate e = loc.step(drive.scan(k), drive.stamp(k));
      const double err =
          (e.T_map_lidar.translation() - drive.T_lidar0_lidar(k).translation()).norm();
      ok += e.ok;
      sum_sq += err * err;
    }
    const double ate = std::sqrt(sum_sq / double(drive.size()));
    std::printf("positioned %zu of %zu scans of %s, ATE %.3f m\n", ok, drive.size(),
                drive.name().c_str(), ate);
    return ok == drive.size() && ate < 0.1 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
