// SPDX-License-Identifier: BSD-3-Clause
#include "shared.hpp"

#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/localization/drive.hpp"
#include "ndtkit/tracking/map_window.hpp"

namespace ndtkit::experiments {

void write_results(const std::filesystem::path& out_dir, const nlohmann::json& result,
                   const config::Config& cfg) {
  io::write_file_atomic(out_dir / "config.yaml", config::dump_config(cfg));
  io::write_file_atomic(out_dir / "results.json", result.dump(2) + "\n");
}

nlohmann::json position_drive(const config::Config& config, const PositioningRun& run) {
  config::Config cfg = config;
  cfg.source.cell_size_m = run.source_cell_m;
  cfg.validate();
  const registration::Method method = registration::Method::d2d;
  tracking::MapWindow window(run.map, app::map_window_config(cfg, method));
  const std::shared_ptr<const io::ScanSource> drive = app::open_sequence(run.drive, run.poses);
  localization::DriveConfig dc = app::drive_config(cfg, method);
  dc.start.perturb = run.perturb;
  localization::DriveLocalizer loc(*drive, io::parse_frame_range(run.frames, drive->size()),
                                   app::sequence_gnss(*drive, run.gnss, false), window, dc);
  const nlohmann::json header{{"map", run.map.string()},
                              {"sequence", run.drive},
                              {"method", "d2d"},
                              {"source_cell_m", cfg.source.cell_size_m}};
  return app::write_drive(loc.run(), window, header, run.trajectory, run.report);
}

}  // namespace ndtkit::experiments
