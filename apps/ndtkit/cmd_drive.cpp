// SPDX-License-Identifier: BSD-3-Clause
// `ndtkit info DRIVE` (what a drive holds) and `ndtkit convert DRIVE -o DIR` (the KITTI layout).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numeric>

#include "common.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/kitti_writer.hpp"
#include "ndtkit/io/recording_writer.hpp"

namespace ndtkit::app {

namespace {

struct InfoOptions {
  std::string drive;
  DriveOption reader;
  bool json = false;
};

struct ConvertOptions {
  std::string drive, out, frames = "0:";
  DriveOption reader;
  PosesOption poses;
  std::string gnss = "online";  ///< the fixes a recording gets as NavSatFix
  int threads = 2;
  bool json = false;
};

/// Points per scan and the per-point time checks, from every scan.
nlohmann::json scan_figures(const io::ScanSource& d) {
  std::vector<double> points;
  std::size_t dropped = 0, non_monotone = 0;
  double max_span = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    io::ReadReport rep;
    const PointCloud c = d.scan(i, &rep);
    points.push_back(double(c.size()));
    dropped += rep.dropped();
    if (!c.has_time()) continue;
    if (!std::is_sorted(c.time.begin(), c.time.end())) ++non_monotone;
    const auto [lo, hi] = std::minmax_element(c.time.begin(), c.time.end());
    if (lo != c.time.end()) max_span = std::max(max_span, double(*hi - *lo));
  }
  std::vector<double> sorted = points;
  std::sort(sorted.begin(), sorted.end());
  nlohmann::json j = {{"points_total", std::accumulate(points.begin(), points.end(), 0.0)},
                      {"points_min", sorted.empty() ? 0 : sorted.front()},
                      {"points_median", sorted.empty() ? 0 : sorted[sorted.size() / 2]},
                      {"points_max", sorted.empty() ? 0 : sorted.back()},
                      {"dropped_points", dropped}};
  if (d.has_point_times()) {
    j["point_time_span_max_s"] = max_span;
    j["scans_with_unordered_point_times"] = non_monotone;
  }
  return j;
}

nlohmann::json drive_info(const io::ScanSource& d) {
  const io::DriveSummary s = d.summary();
  const std::vector<double> t = d.stamps();
  const double duration = t.size() > 1 ? t.back() - t.front() : 0.0;
  nlohmann::json j = {{"drive", d.name()},
                      {"kind", s.kind},
                      {"sensor", s.sensor},
                      {"scans", d.size()},
                      {"first_stamp_s", t.empty() ? 0.0 : t.front()},
                      {"last_stamp_s", t.empty() ? 0.0 : t.back()},
                      {"duration_s", duration},
                      {"rate_hz", duration > 0 ? double(t.size() - 1) / duration : 0.0},
                      {"recorded_stamps", !t.empty() && d.recorded_stamp(0).has_value()},
                      {"has_labels", d.has_labels()},
                      {"has_point_times", d.has_point_times()},
                      {"has_poses", d.has_poses()},
                      {"gnss_ppk", d.gnss(io::GnssKind::ppk).size()},
                      {"gnss_online", d.gnss(io::GnssKind::online).size()},
                      {"imu", d.imu().size()}};
  j.update(scan_figures(d));
  for (const auto& [k, v] : s.facts) j[k] = v;
  for (const auto& [k, v] : s.figures) {  // counts as integers
    if (v == std::floor(v) && std::abs(v) < 9e15)
      j[k] = static_cast<std::int64_t>(v);
    else
      j[k] = v;
  }
  j["warnings"] = s.warnings;
  return j;
}

void run_info(const InfoOptions& o) {
  const auto drive = open_sequence(o.drive, {}, o.reader);
  const nlohmann::json j = drive_info(*drive);
  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  for (const auto& [k, v] : j.items()) {
    if (k == "warnings") continue;
    std::cout << fmt::format("{:34} {}\n", k, v.is_string() ? v.get<std::string>() : v.dump());
  }
}

/// A recording (.mcap, .bag) or the KITTI layout, by the output's name.
void run_convert(const ConvertOptions& o) {
  const auto drive = open_sequence(o.drive, o.poses, o.reader);
  const std::vector<std::size_t> frames = io::parse_frame_range(o.frames, drive->size());
  const bool mcap = o.out.ends_with(".mcap"), bag = o.out.ends_with(".bag");
  nlohmann::json j{{"drive", drive->name()}, {"out", o.out}};
  if (mcap || bag) {
    io::RecordingWriteOptions w;
    w.format = mcap ? io::RecordingFormat::mcap : io::RecordingFormat::rosbag1;
    w.frames = frames;
    w.gnss_kind = o.gnss == "ppk" ? io::GnssKind::ppk : io::GnssKind::online;
    if (!o.reader.geodetic_origin.empty())
      w.geodetic_origin = io::parse_geodetic(o.reader.geodetic_origin, "--geodetic-origin");
    j["scans"] = io::write_recording(*drive, o.out, w);
    if (const auto g = w.geodetic_origin ? w.geodetic_origin : drive->geodetic_origin())
      j["geodetic_origin"] = geodetic_json(*g);
    j["format"] = mcap ? "mcap" : "rosbag1";
  } else {
    io::KittiWriteOptions w;
    w.frames = frames;
    w.num_threads = o.threads;
    const io::KittiWriteReport r = io::write_kitti_drive(*drive, o.out, w);
    j.update({{"format", "kitti"},
              {"scans", r.scans},
              {"points", r.points},
              {"dropped_points", r.dropped},
              {"gnss_ppk", r.gnss_ppk},
              {"gnss_online", r.gnss_online},
              {"imu", r.imu}});
  }
  if (o.json)
    std::cout << j.dump(2) << "\n";
  else
    spdlog::info("{}: {} scans written to {}", drive->name(), j["scans"].get<std::size_t>(), o.out);
}

}  // namespace

void register_drive(CLI::App& app) {
  {
    auto o = std::make_shared<InfoOptions>();
    auto* cmd =
        app.add_subcommand("info", "what a drive holds: kind, sensor, scans, stamps, points");
    cmd->add_option("drive", o->drive, "a KITTI folder, a folder of scan files or a capture")
        ->required();
    add_drive_options(*cmd, o->reader);
    cmd->add_flag("--json", o->json, "print machine-readable JSON on stdout");
    cmd->callback([o] { run_info(*o); });
  }
  {
    auto o = std::make_shared<ConvertOptions>();
    auto* cmd = app.add_subcommand("convert",
                                   "write a drive in the KITTI layout (velodyne/, times.txt, ...)");
    cmd->add_option("drive", o->drive, "a KITTI folder, a folder of scan files or a capture")
        ->required();
    cmd->add_option("-o,--out", o->out, "output: a folder (KITTI layout), OUT.mcap or OUT.bag")
        ->required()
        ->check(CLI::Validator(
            [](std::string& s) {  // a recording is a file, the KITTI layout a folder
              const bool file = s.ends_with(".mcap") || s.ends_with(".bag");
              return (file ? output_file() : output_dir())(s);
            },
            "DIR|FILE"));
    cmd->add_option("--frames", o->frames, "scans A:B[:STEP] (B exclusive)");
    add_drive_options(*cmd, o->reader);
    add_poses_option(*cmd, o->poses, "written as poses.txt");
    cmd->add_option("--gnss", o->gnss,
                    "a recording's NavSatFix topic: the drive's online (default) or ppk fixes, "
                    "placed on Earth by --geodetic-origin (or the drive's own origin)")
        ->check(CLI::IsMember({"online", "ppk"}));
    cmd->add_option("--threads", o->threads, "threads")->check(CLI::Range(1, 64));
    cmd->add_flag("--json", o->json, "print machine-readable JSON on stdout");
    cmd->callback([o] { run_convert(*o); });
  }
}

}  // namespace ndtkit::app
