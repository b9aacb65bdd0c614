// SPDX-License-Identifier: BSD-3-Clause
// Map file encodings side by side on one core: the raw ROADVIEW D5.7 Eq. 8 records (version 2),
// the same records compressed by zstd alone (the general-purpose peer), and the compact encoding
// (version 3). Bytes per cell, encode time, decode speed in MB/s of raw cells, and the time to
// read each tile of a tiled map.
//
//   ndtkit_bench_map_file --map FILE [--map FILE ...] [--repeat N] [--tile-size M] [--json]
#include <fmt/format.h>
#include <unistd.h>
#include <zstd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/tiles.hpp"

using namespace ndtkit;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Best of `repeat` runs of fn, seconds.
template <typename Fn>
double best_of(int repeat, Fn&& fn) {
  double best = 1e30;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = Clock::now();
    fn();
    best = std::min(best, since(t0));
  }
  return best;
}

/// zstd alone over the raw records of a version-2 file (its cell payload).
nlohmann::json zstd_peer(const std::vector<std::uint8_t>& raw_payload, int repeat) {
  std::vector<std::uint8_t> packed(ZSTD_compressBound(raw_payload.size()));
  const auto t0 = Clock::now();
  const std::size_t n =
      ZSTD_compress(packed.data(), packed.size(), raw_payload.data(), raw_payload.size(), 19);
  const double encode_s = since(t0);
  std::vector<std::uint8_t> out(raw_payload.size());
  const double s =
      best_of(repeat, [&] { ZSTD_decompress(out.data(), out.size(), packed.data(), n); });
  return {{"bytes", n}, {"encode_s", encode_s}, {"decode_mb_s", raw_payload.size() / s / 1e6}};
}

nlohmann::json tile_loads(const map::MapFileContent& m, double tile_size_m, const fs::path& dir) {
  map::write_map_tiles(dir, m, tile_size_m);
  map::MapTiles tiles(dir);
  std::vector<double> ms;
  for (const auto& t : tiles.info().tiles) {
    const auto t0 = Clock::now();
    (void)map::read_map_file(dir / t.file);
    ms.push_back(1e3 * since(t0));
  }
  std::sort(ms.begin(), ms.end());
  return {{"tiles", ms.size()},
          {"tile_size_m", tile_size_m},
          {"median_ms", ms.empty() ? 0.0 : ms[ms.size() / 2]},
          {"max_ms", ms.empty() ? 0.0 : ms.back()}};
}

nlohmann::json bench_map(const fs::path& path, int repeat, double tile_size_m,
                         const fs::path& work) {
  map::MapFileContent m = map::read_map_file(path);
  const double raw_bytes = static_cast<double>(m.cells.size()) * map::cell_bytes(m.info.type);
  m.info.encoding.kind = map::MapEncodingKind::raw;
  const fs::path raw_file = work / "raw.ndtmap", compact_file = work / "compact.ndtmap";
  map::write_map_file(raw_file, m);
  const std::vector<std::uint8_t> raw_all = io::read_file_bytes(raw_file);
  const std::vector<std::uint8_t> raw_payload(raw_all.end() - static_cast<long>(raw_bytes),
                                              raw_all.end());
  m.info.encoding = map::MapEncoding{};  // the default compact encoding
  m.info.cells = m.cells.size();
  auto t0 = Clock::now();
  const std::vector<std::uint8_t> payload = map::encode_cells(m.cells, m.info);
  const double encode_s = since(t0);
  const double decode_s =
      best_of(repeat, [&] { (void)map::decode_cells(payload, m.info, "bench"); });
  map::write_map_file(compact_file, m);
  const double read_raw_s = best_of(repeat, [&] { (void)map::read_map_file(raw_file); });
  const double read_compact_s = best_of(repeat, [&] { (void)map::read_map_file(compact_file); });
  const double file_bytes = static_cast<double>(fs::file_size(compact_file));
  return {{"map", path.string()},
          {"type", map::to_string(m.info.type)},
          {"cells", m.cells.size()},
          {"raw_bytes", raw_bytes},
          {"compact",
           {{"file_bytes", file_bytes},
            {"bytes_per_cell", file_bytes / m.cells.size()},
            {"share_of_raw_pct", 100.0 * file_bytes / raw_bytes},
            {"encode_s", encode_s},
            {"decode_mb_s", raw_bytes / decode_s / 1e6},
            {"read_file_mb_s", raw_bytes / read_compact_s / 1e6}}},
          {"raw", {{"read_file_mb_s", raw_bytes / read_raw_s / 1e6}}},
          {"zstd_19_of_raw", zstd_peer(raw_payload, repeat)},
          {"tile_loads", tile_loads(m, tile_size_m, work / "tiles")}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"map file encodings: bytes, encode time, decode speed, tile loads (one core)"};
  std::vector<std::string> maps;
  int repeat = 5;
  double tile_size_m = 100.0;
  bool json = false;
  app.add_option("--map", maps, "map file (any version; repeat for several)")->required();
  app.add_option("--repeat", repeat, "timed runs, the best counts")->check(CLI::PositiveNumber);
  app.add_option("--tile-size", tile_size_m, "tile edge for the tile loads, m");
  app.add_flag("--json", json, "print JSON");
  CLI11_PARSE(app, argc, argv);
  try {
    const fs::path work =
        fs::temp_directory_path() / ("ndtkit_bench_map_file_" + std::to_string(::getpid()));
    fs::create_directories(work);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& m : maps) out.push_back(bench_map(m, repeat, tile_size_m, work));
    fs::remove_all(work);
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      for (const auto& r : out) {
        std::cout << fmt::format(
            "{} ({}, {} cells): compact {:.2f} B/cell ({:.1f} % of raw), decode {:.0f} MB/s, "
            "zstd alone {:.1f} %, {:.0f} MB/s; tile load max {:.2f} ms\n",
            r["map"].get<std::string>(), r["type"].get<std::string>(), r["cells"].get<int>(),
            r["compact"]["bytes_per_cell"].get<double>(),
            r["compact"]["share_of_raw_pct"].get<double>(),
            r["compact"]["decode_mb_s"].get<double>(),
            100.0 * r["zstd_19_of_raw"]["bytes"].get<double>() / r["raw_bytes"].get<double>(),
            r["zstd_19_of_raw"]["decode_mb_s"].get<double>(),
            r["tile_loads"]["max_ms"].get<double>());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "ndtkit_bench_map_file: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
