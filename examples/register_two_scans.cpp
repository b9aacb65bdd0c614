// SPDX-License-Identifier: BSD-3-Clause
// Registers two scans with D2D-NDT, coarse to fine (4 m source cells, then 2 m, on a 1 m map).
//   register_two_scans TARGET SOURCE        two clouds (.pcd, .ply or KITTI .bin)
//   register_two_scans --scenario FILE.yaml two consecutive sweeps of a simulated drive
// Prints the estimated T_target_source and, for the simulated pair, its error against the truth.
#include <cstdio>
#include <exception>
#include <optional>
#include <string>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/sim/drive.hpp"

using namespace ndtkit;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s TARGET SOURCE | --scenario FILE.yaml\n", argv[0]);
    return 2;
  }
  try {
    PointCloud target_scan, source_scan;
    std::optional<Isometry3d> truth;  // T_target_source, when known
    if (std::string(argv[1]) == "--scenario") {
      const sim::SimulatedDrive drive(sim::load_scenario(argv[2]), 0);  // generated, not read
      target_scan = drive.scan(0);
      source_scan = drive.scan(1);
      truth = drive.T_lidar0_lidar(0).inverse() * drive.T_lidar0_lidar(1);
    } else {
      target_scan = io::read_cloud(argv[1]);
      source_scan = io::read_cloud(argv[2]);
    }
    const map::NdtMapConfig cells{};  // 1 m cells
    const registration::NdtTarget target =
        registration::make_target(map::build_ndt_map(target_scan, cells));
    registration::SourceConfig source;
    source.cell_size_m = 2.0;
    const registration::RegistrationResult r = registration::align_d2d_coarse_to_fine(
        target, source_scan, source, cells, Isometry3d::Identity(), {}, 4.0);
    const Eigen::Matrix4d& T = r.T_target_source.matrix();
    std::printf("converged %d after %d iterations, %zu correspondences\nT_target_source =\n",
                int(r.converged), r.iterations, r.num_correspondences);
    for (int i = 0; i < 4; ++i)
      std::printf("  %9.5f %9.5f %9.5f %9.5f\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
    if (truth) {
      const Isometry3d e = truth->inverse() * r.T_target_source;
      const double err_m = e.translation().norm();
      const double err_deg = lie::deg(Eigen::AngleAxisd(e.linear()).angle());
      std::printf("error against the simulated truth: %.4f m, %.4f deg\n", err_m, err_deg);
      if (!r.converged || err_m > 0.05 || err_deg > 0.2) return 1;
    }
    return r.converged ? 0 : 1;
  } catch (const Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
