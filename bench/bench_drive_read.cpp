// SPDX-License-Identifier: BSD-3-Clause
// Reading drives on one core: each drive is opened (indexed) and every scan decoded, best of
// --repeat; the same scans written as a KITTI folder (plain float32 records, the simplest reader
// there is) are read beside it. Scans and points per second, and the capture's MB/s.
//
//   ndtkit_bench_drive_read --drive PATH [--drive PATH ...] [--repeat N] [--json]
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "ndtkit/core/allocator.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/kitti_writer.hpp"
#include "ndtkit/io/open_drive.hpp"

using namespace ndtkit;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

/// Best of `repeat` reads of every scan: seconds and points.
std::pair<double, std::size_t> read_every_scan(const io::ScanSource& d, int repeat) {
  double best = 1e30;
  std::size_t points = 0;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    points = 0;
    for (std::size_t i = 0; i < d.size(); ++i) points += d.scan(i).size();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return {best, points};
}

nlohmann::json bench_drive(const fs::path& path, int repeat) {
  const auto t0 = Clock::now();
  const auto drive = io::open_scan_source(path, {});
  const double open_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto [read_s, points] = read_every_scan(*drive, repeat);
  const fs::path tmp = fs::temp_directory_path() / fmt::format("ndtkit_bench_drive_{}", ::getpid());
  io::write_kitti_drive(*drive, tmp);
  const io::KittiSequence kitti(tmp);
  const auto [kitti_s, kitti_points] = read_every_scan(kitti, repeat);
  fs::remove_all(tmp);
  const double bytes = fs::is_regular_file(path) ? double(fs::file_size(path)) : 0.0;
  const double n = double(drive->size());
  return {{"drive", path.string()},
          {"kind", drive->summary().kind},
          {"sensor", drive->summary().sensor},
          {"scans", drive->size()},
          {"points", points},
          {"open_ms", 1e3 * open_s},
          {"read_ms", 1e3 * read_s},
          {"scans_per_s", n / read_s},
          {"mpoints_per_s", 1e-6 * double(points) / read_s},
          {"file_mb_per_s", 1e-6 * bytes / (open_s + read_s)},
          {"kitti_read_ms", 1e3 * kitti_s},
          {"kitti_mpoints_per_s", 1e-6 * double(kitti_points) / kitti_s},
          {"read_time_vs_kitti", read_s / kitti_s}};
}

}  // namespace

int main(int argc, char** argv) {
  retain_freed_memory();  // as the ndtkit program does
  CLI::App app{"ndtkit_bench_drive_read: reading drives, one core"};
  std::vector<std::string> drives;
  int repeat = 5;
  bool json = false;
  app.add_option("--drive", drives, "a drive (a capture, a scan folder, a KITTI folder)")
      ->required();
  app.add_option("--repeat", repeat, "best of N reads")->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  nlohmann::json rows = nlohmann::json::array();
  try {
    for (const std::string& d : drives) rows.push_back(bench_drive(d, repeat));
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_drive_read: " << e.what() << "\n";
    return 1;
  }
  if (json) {
    std::cout << nlohmann::json{{"repeat", repeat}, {"drives", rows}}.dump(2) << "\n";
    return 0;
  }
  for (const auto& r : rows) {
    std::cout << fmt::format(
        "{:60} {:3} scans {:8.1f} scans/s {:6.1f} Mpts/s (KITTI folder {:6.1f}) open {:.1f} ms\n",
        r["drive"].get<std::string>(), r["scans"].get<std::size_t>(),
        r["scans_per_s"].get<double>(), r["mpoints_per_s"].get<double>(),
        r["kitti_mpoints_per_s"].get<double>(), r["open_ms"].get<double>());
  }
  return 0;
}
