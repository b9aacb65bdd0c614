// SPDX-License-Identifier: BSD-3-Clause
// Positioning a whole drive on a map: the start, the class-matching policy, the localizer fed
// scan by scan with the drive's GNSS fixes and gyro, the map window following the vehicle, and
// unreadable scans skipped as dropped frames. `ndtkit localize` and the experiments run this.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/localization/setup.hpp"
#include "ndtkit/map/ndt_map.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/map_window.hpp"

namespace ndtkit::localization {

struct DriveConfig {
  LocalizerConfig localizer;
  registration::RegistrationSettings registration;
  registration::SourceConfig source;  ///< D2D source cells (split by class on an EA-NDT map)
  map::NdtMapConfig source_cells;     ///< how the source cells are built
  StartConfig start;
  bool gyro = true;  ///< the drive's IMU gyro predicts the rotation when it has one
};

/// A scan that could not be read: the vehicle went on from its prediction.
struct SkippedScan {
  std::size_t frame = 0;
  double stamp = 0.0;
  std::string error;  ///< the reader's message (file and problem)
};

/// Every positioned scan (in order) and what the run did.
struct DriveResult {
  io::Trajectory trajectory;        ///< T_map_lidar at each positioned scan, the map's frame
  std::vector<std::size_t> frames;  ///< the drive's index of each positioned scan
  std::vector<ScanEstimate> scans;
  std::vector<SkippedScan> skipped;
  std::size_t ok = 0, recovered = 0, degenerate = 0;
  /// Scans whose GNSS fix or gyro motion the innovation gating set aside (LocalizerConfig).
  std::size_t gnss_gated = 0, gyro_gated = 0;
  std::size_t gyro_spikes = 0;  ///< gyro samples replaced as spikes (io::despike_gyro)
  /// Points the reader dropped (non-finite, or beyond io::kMaxReturnRange_m), over all scans.
  std::size_t dropped_points = 0;
  /// Step times: median and p95 of all scans, the first scan's (it corrects the initial pose),
  /// and p95 of the scans after it (tracking). Milliseconds.
  double median_ms = 0.0, p95_ms = 0.0, first_ms = 0.0, p95_tracking_ms = 0.0;
};

class DriveLocalizer {
 public:
  /// After each positioned scan: its index in `frames` and its estimate.
  using OnScan = std::function<void(std::size_t k, const ScanEstimate& estimate)>;
  using OnSkip = std::function<void(const SkippedScan& skipped)>;

  /// Places the start and loads the first window. `drive` and `window` must outlive the object.
  /// InvalidArgument for an empty `frames` or a start the drive cannot give (start_of).
  DriveLocalizer(const io::ScanSource& drive, std::vector<std::size_t> frames,
                 std::vector<io::GnssFix> fixes, tracking::MapWindow& window, DriveConfig config);

  /// The matching chosen for this map and drive (the caller may want to say why).
  const ClassMatching& class_matching() const { return matching_; }
  std::size_t initial_cells() const { return initial_->size(); }
  std::size_t gyro_samples() const { return gyro_.size(); }

  /// Positions every frame (once: the window has moved on afterwards). FormatError when no scan
  /// could be read.
  DriveResult run(const OnScan& on_scan = {}, const OnSkip& on_skip = {});

 private:
  const io::ScanSource* drive_;
  std::vector<std::size_t> frames_;
  std::vector<io::GnssFix> fixes_;
  tracking::MapWindow* window_;
  DriveConfig config_;
  Start start_;
  ClassMatching matching_;
  std::shared_ptr<const registration::NdtTarget> initial_;
  std::vector<io::ImuSample> gyro_;
  std::size_t gyro_spikes_ = 0;
};

}  // namespace ndtkit::localization
