// SPDX-License-Identifier: BSD-3-Clause
// Writing a simulated drive in SemanticKITTI layout with its side files (see docs/simulation.md).
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "ndtkit/sim/scenario.hpp"

namespace ndtkit::sim {

struct DriveReport {
  std::string name;
  std::size_t scans = 0, points = 0, rays = 0, particle_returns = 0;
  std::size_t gnss_ppk = 0, gnss_online = 0, imu = 0;
  double seconds = 0.0;  ///< wall time to simulate and write
};

/// Simulates drive `drive_index` of `sc` into `dir` (created). Scans run in parallel on
/// `num_threads`; the bytes written do not depend on the thread count.
/// `progress(done, total)` is called from the calling thread after each batch.
DriveReport write_drive(const Scenario& sc, std::size_t drive_index, const std::filesystem::path& dir,
                        int num_threads,
                        const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Top-down PNG of the drive-`drive_index` world coloured by class, with every drive's true
/// trajectory drawn on top.
void write_topdown_png(const Scenario& sc, std::size_t drive_index,
                       const std::filesystem::path& png, double pixel_m = 0.5);

}  // namespace ndtkit::sim
