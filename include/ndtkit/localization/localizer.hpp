// SPDX-License-Identifier: BSD-3-Clause
// Scan-after-scan positioning on a prebuilt NDT map: constant-velocity prediction (deskewing the
// scan with it), dynamic classes dropped, D2D or P2D scan-to-map registration, a judgement of the
// result and recovery from a GNSS fix or a wider search instead of drifting away.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "ndtkit/core/point_cloud.hpp"
#include "ndtkit/filters/weather.hpp"
#include "ndtkit/io/side_files.hpp"
#include "ndtkit/localization/integrity.hpp"
#include "ndtkit/registration/source.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"
#include "ndtkit/tracking/motion_model.hpp"
#include "ndtkit/tracking/preprocess.hpp"

namespace ndtkit::localization {

struct LocalizerConfig {
  registration::Method method = registration::Method::d2d;
  bool drop_dynamic = true;  ///< drop semantic_kitti::is_transient labels (labelled scans)
  /// Remove snow and rain returns first (DROR, filters/weather.hpp); off by default.
  bool weather_filter = false;
  filters::DrorConfig dror;
  bool deskew = true;                     ///< undo motion distortion with the predicted motion
  double min_correspondence_ratio = 0.3;  ///< below: failed (fraction of source elements matched)
  /// A tracked scan's fit scoring below this share of the median score of the last score_window
  /// tracked scans: failed (0 = off). Normal drives stay above 0.73 (docs/registration.md); the
  /// bound is for gross failures. The first scan and recoveries are not compared: their fits
  /// combine terms differently.
  double min_score_ratio = 0.5;
  int score_window = 10;
  /// A fit whose scan has a smaller share of its points on map surfaces (integrity.hpp) is
  /// failed, whatever its start (0 = off). Clean drives stay above 0.72 (simulated suburban
  /// worlds) and 0.95 (KITTI); a scan of junk scores about 0.01 (bench/bench_integrity.cpp).
  double min_inlier_share = 0.6;
  /// Until a scan is accepted after reset(), the first scan and every turned_start_every-th after
  /// it, when they fail, are tried again from their start turned by each multiple of this yaw
  /// step (0 = off); the hypothesis agreeing best with the map is kept.
  double first_scan_yaw_step_deg = 45.0;
  int turned_start_every = 10;
  double max_correction_m = 2.0;             ///< a larger jump from the prediction: failed
  double max_rotation_correction_deg = 6.0;  ///< a larger turn away from the prediction: failed
  /// The first scan after reset() corrects the initial pose: its bounds (m, deg).
  double init_max_correction_m = 5.0;
  double init_max_rotation_correction_deg = 15.0;
  double gnss_gate_m = 5.0;  ///< a prediction this far from a GNSS fix is re-seeded (see below)
  /// Innovation gating of GNSS: right after an accepted scan, a fix farther than gnss_gate_m
  /// from the prediction is an outlier and is not used (ScanEstimate::gnss_gated), unless this
  /// many fixes in a row disagree so; that one is believed and the prediction re-seeded from it.
  int gnss_outlier_fixes = 3;
  /// Innovation gating of the gyro: single samples jumping by more than gyro_spike_radps from
  /// their neighbours' median are replaced by it (io::despike_gyro, DriveLocalizer); a rotation
  /// over a scan interval or sweep that still differs from the constant-velocity one by more
  /// than gyro_gate_deg is an outlier, and the constant-velocity motion is used
  /// (ScanEstimate::gyro_gated). The constant-velocity model lags at the start of a turn by a
  /// few degrees per 0.1 s scan, so the gate is for gross errors (150 deg/s).
  double gyro_spike_radps = 1.0;
  double gyro_gate_deg = 15.0;
  double degenerate_ratio = 1e-3;  ///< translation Hessian eigenvalue ratio: degenerate
  /// Added in quadrature to each axis of the reported position sigma (ScanEstimate::covariance),
  /// m: what the inverse Hessian does not see (the map's own placement error, residuals that
  /// are not independent). Calibrated on the main job's clean drive (map placed by ndtkit
  /// georef, 2 cm off): the inverse Hessian alone covers the true error within 3 sigma on 32-100 %
  /// of the scans (1-4 m source cells), with 0.02 m on 99.5-100 % (docs/BENCHMARK.md).
  double position_sigma_floor_m = 0.02;
  double sweep_period_s = 0.1;  ///< lidar revolution time (for deskewing)
  /// Weight of the newest scan-to-scan motion in the velocity estimate, (0, 1] (1 = no smoothing).
  double velocity_gain = 0.5;
  /// How a D2D source cell's terms combine in the fine fits: every scan from its prediction, and
  /// the first scan's fits after its coarse stage. soft is density-invariant
  /// (registration::D2dMatch, docs/registration.md). The first scan's coarse stage and recovery
  /// keep registration.d2d_match, whose default sum has the wider basin.
  registration::D2dMatch fine_d2d_match = registration::D2dMatch::soft;
  void validate() const;  ///< throws ConfigError naming the field
};

struct GnssObservation {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< map frame, m
  double sigma_m = 1.0;
};

/// Why a registration result was not accepted (judge_fit), in the order it is checked.
enum class Rejection : std::uint8_t {
  none = 0,
  no_correspondences,    ///< the fit found no source element near a map cell
  correspondence_ratio,  ///< too few matched terms per source element
  not_a_minimum,         ///< the Hessian is not positive definite
  score,                 ///< far below the recent tracked scans' median score
  correction,            ///< moved the start further than the translation bound
  rotation_correction,   ///< turned the start further than the rotation bound
  map_agreement,         ///< too few of the scan's points on map surfaces at the result
  stamp,                 ///< the scan is not later than the last one: not registered
  stale,                 ///< the same points as the last scan (a repeated sweep): not registered
};
const char* to_string(Rejection r);  ///< "none", "no_correspondences", ...

/// How a scan ended: registered, registered only after the recovery, or kept at the prediction.
enum class Outcome : std::uint8_t { ok = 0, recovered, failed };
const char* to_string(Outcome o);  ///< "ok", "recovered", "failed"

/// judge_fit's verdict: the reason, and the same in words with the figure that failed
/// ("correspondence ratio 0.12"); empty when accepted.
struct Judgement {
  Rejection reason = Rejection::none;
  std::string detail;
  bool accepted() const { return reason == Rejection::none; }
};

/// What happened to one scan.
struct ScanEstimate {
  Eigen::Isometry3d T_map_lidar = Eigen::Isometry3d::Identity();
  double stamp = 0.0;
  bool ok = false;          ///< registration accepted
  bool recovered = false;   ///< accepted only after a recovery attempt
  bool degenerate = false;  ///< weakly constrained direction (tunnel, open road)
  Outcome outcome = Outcome::failed;
  Rejection rejection = Rejection::none;  ///< why the first fit failed its judgement
  std::string status;    ///< in words: "ok", "recovered", "failed: <detail>" (prediction kept)
  std::string rejected;  ///< the first fit's Judgement::detail ("" if it passed)
  int iterations = 0;
  double score = 0.0, correspondence_ratio = 0.0;
  /// The whole step (filters, deskew, source preparation, registrations, judgement), ms.
  double time_ms = 0.0;
  double registration_ms = 0.0;  ///< of which the registrations (align calls), ms
  /// The inverse Hessian of the fit, position_sigma_floor_m added to the position variances.
  registration::Matrix6d covariance = registration::Matrix6d::Zero();
  /// The preprocessed scan's agreement with the map at T_map_lidar (integrity.hpp).
  MapAgreement agreement;
  bool gnss_gated = false;  ///< the GNSS fix disagreed with the prediction and was not used
  bool gyro_gated = false;  ///< the gyro disagreed with the motion model and was not used
};

/// The gyro's rotations for a scan (io/side_files.hpp): they replace the constant-velocity
/// rotation in the prediction and in the deskew.
using GyroMotion = io::GyroMotion;

/// What a registration result must meet to be accepted (Localizer's judgement).
struct JudgeBounds {
  /// matched terms per source element (the localizer's default)
  double min_correspondence_ratio = LocalizerConfig{}.min_correspondence_ratio;
  double max_correction_m = 0.0;             ///< largest move from the start, m; 0 = unbounded
  double max_rotation_correction_deg = 0.0;  ///< largest turn from the start, deg; 0 = unbounded
  double score_reference = 0.0;              ///< recent scores' median to compare with; 0 = none
  /// share of score_reference the score must reach (the localizer's default)
  double min_score_ratio = LocalizerConfig{}.min_score_ratio;
  double min_inlier_share = 0.0;  ///< MapAgreement::inlier_share at least; 0 = not judged
};

/// Whether `r`, started from `from`, is accepted, and if not why. In order: no correspondences,
/// the correspondence ratio, a Hessian that is not positive definite (the fit did not end in a
/// minimum), the score against the reference, the translation and rotation corrections, and
/// the scan's agreement with the map at the result when `agreement` is given.
Judgement judge_fit(const registration::RegistrationResult& r, const Eigen::Isometry3d& from,
                    const JudgeBounds& bounds, const MapAgreement* agreement = nullptr);

class Localizer {
 public:
  Localizer(const registration::NdtTarget& map, LocalizerConfig config,
            registration::RegistrationSettings settings, registration::SourceConfig source,
            map::NdtMapConfig source_cells);

  /// Sets the pose before the first scan. Without `motion_per_scan` (T_prev^-1 T_cur over
  /// `scan_period_s`) the velocity is unknown until two scans are positioned, and the second scan
  /// is registered from the first scan's pose.
  void reset(const Eigen::Isometry3d& T_map_lidar, double stamp,
             const std::optional<Eigen::Isometry3d>& motion_per_scan = std::nullopt,
             double scan_period_s = 0.1);
  /// Replaces the map (e.g. the next window of a tiled map, map/tiles.hpp); the pose, velocity
  /// and state stay. The target is shared, so a loader thread can build the next one.
  void set_map(std::shared_ptr<const registration::NdtTarget> map);

  /// Positions one scan taken at `stamp` (sweep start; per-point `time` if the scan has it).
  /// A scan not later than the last one (a stale or reordered sweep) is not registered: it is
  /// failed with Rejection::stamp and the state is left as it was; so is a scan holding exactly
  /// the last scan's points (Rejection::stale).
  ScanEstimate step(const PointCloud& scan, double stamp,
                    const std::optional<GnssObservation>& gnss = std::nullopt,
                    const std::optional<GyroMotion>& gyro = std::nullopt);

 private:
  /// The pose a scan at `stamp` is registered from, and the sweep's motion (none: no velocity).
  struct Prediction {
    Eigen::Isometry3d T_map_lidar = Eigen::Isometry3d::Identity();
    std::optional<Eigen::Isometry3d> sweep;
  };
  Prediction predict(double stamp, const std::optional<GnssObservation>& gnss,
                     const std::optional<GyroMotion>& gyro) const;
  /// Innovation gating: drops a GNSS fix or a gyro motion that disagrees with the motion model
  /// (LocalizerConfig::gnss_outlier_fixes, gyro_gate_deg), saying so in `est`.
  void gate(double stamp, std::optional<GnssObservation>& gnss, std::optional<GyroMotion>& gyro,
            ScanEstimate& est);
  /// judge_fit with this scan's bounds; `tracked`: a fit from the prediction (its score is
  /// compared with the recent ones).
  /// `scan` (preprocessed) is placed at the result for the map agreement, which comes back in
  /// `agreement`.
  Judgement judge(const registration::RegistrationResult& r, const Eigen::Isometry3d& from,
                  bool tracked, const PointCloud& scan, MapAgreement& agreement) const;
  /// A scan that failed from `seed` before any was accepted: the fits from `seed` turned by each
  /// yaw step, the accepted one agreeing best with the map (none: nullopt).
  struct Hypothesis {
    registration::RegistrationResult fit;
    MapAgreement agreement;
  };
  std::optional<Hypothesis> turned_starts(const PointCloud& scan,
                                          const Eigen::Isometry3d& seed) const;
  /// Fills `est` from the accepted fit `r`: the pose, the covariance, the degeneracy flag.
  void accept(const registration::RegistrationResult& r, ScanEstimate& est) const;
  registration::RegistrationResult align(const PointCloud& scan, const Eigen::Isometry3d& init,
                                         bool wide) const;
  /// The first scan after reset(): the finest fit from two starts, the better one kept.
  registration::RegistrationResult align_first(const PointCloud& scan,
                                               const Eigen::Isometry3d& init) const;
  const registration::NdtTarget* map_;
  std::shared_ptr<const registration::NdtTarget> owned_map_;  ///< set by set_map()
  LocalizerConfig cfg_;
  registration::RegistrationSettings settings_;
  registration::SourceConfig source_;
  map::NdtMapConfig source_cells_;
  tracking::PreprocessConfig preprocess_;  ///< from cfg_
  Eigen::Isometry3d T_ = Eigen::Isometry3d::Identity();
  tracking::MotionModel motion_;  ///< T_prev^-1 T_cur per scan interval
  double stamp_ = 0.0;
  int steps_ = 0;                     ///< scans positioned since reset()
  bool positioned_ = false;           ///< a scan was accepted since reset()
  bool last_ok_ = false;              ///< the last scan was accepted
  int gnss_disagreements_ = 0;        ///< gated fixes in a row
  std::size_t last_fingerprint_ = 0;  ///< of the last scan's points (stale sweeps)
  std::deque<double> scores_;         ///< scores of the last score_window accepted tracking fits
};

}  // namespace ndtkit::localization
