// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localization/localizer.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <string_view>
#include <vector>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/map/build.hpp"
#include "ndtkit/registration/align.hpp"

namespace ndtkit::localization {

using registration::RegistrationResult;

void LocalizerConfig::validate() const {
  if (!(min_correspondence_ratio >= 0.0 && min_correspondence_ratio < 1.0)) {
    throw ConfigError("localization.min_correspondence_ratio: must be in [0, 1)");
  }
  if (!(max_correction_m > 0.0)) throw ConfigError("localization.max_correction_m: must be > 0");
  if (!(max_rotation_correction_deg > 0.0)) {
    throw ConfigError("localization.max_rotation_correction_deg: must be > 0");
  }
  if (!(init_max_correction_m > 0.0) || !(init_max_rotation_correction_deg > 0.0)) {
    throw ConfigError("localization.init_max_correction_m / _rotation_correction_deg: must be > 0");
  }
  if (!(min_score_ratio >= 0.0 && min_score_ratio < 1.0)) {
    throw ConfigError("localization.min_score_ratio: must be in [0, 1)");
  }
  if (score_window < 1) throw ConfigError("localization.score_window: must be >= 1");
  if (turned_start_every < 1) throw ConfigError("localization.turned_start_every: must be >= 1");
  if (!(min_inlier_share >= 0.0 && min_inlier_share < 1.0)) {
    throw ConfigError("localization.min_inlier_share: must be in [0, 1)");
  }
  if (!(first_scan_yaw_step_deg >= 0.0 && first_scan_yaw_step_deg <= 180.0)) {
    throw ConfigError("localization.first_scan_yaw_step_deg: must be in [0, 180]");
  }
  if (!(gnss_gate_m > 0.0)) throw ConfigError("localization.gnss_gate_m: must be > 0");
  if (gnss_outlier_fixes < 1) throw ConfigError("localization.gnss_outlier_fixes: must be >= 1");
  if (!(gyro_gate_deg > 0.0)) throw ConfigError("localization.gyro_gate_deg: must be > 0");
  if (!(gyro_spike_radps > 0.0)) throw ConfigError("localization.gyro_spike_radps: must be > 0");
  if (!(position_sigma_floor_m >= 0.0) || !std::isfinite(position_sigma_floor_m))
    throw ConfigError("localization.position_sigma_floor_m: must be finite and >= 0");
  if (!(sweep_period_s > 0.0)) throw ConfigError("localization.sweep_period_s: must be > 0");
  try {  // also when the filter is off: a configuration file may switch it on later
    dror.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(std::string("localization.dror_") + e.what());
  }
  if (!(velocity_gain > 0.0 && velocity_gain <= 1.0)) {
    throw ConfigError("localization.velocity_gain: must be in (0, 1]");
  }
}

Localizer::Localizer(const registration::NdtTarget& map, LocalizerConfig config,
                     registration::RegistrationSettings settings, registration::SourceConfig source,
                     map::NdtMapConfig source_cells)
    : map_(&map),
      cfg_(std::move(config)),
      settings_(settings),
      source_(source),
      source_cells_(source_cells),
      motion_((cfg_.validate(), cfg_.velocity_gain), cfg_.sweep_period_s) {
  preprocess_.weather_filter = cfg_.weather_filter;
  preprocess_.dror = cfg_.dror;
  preprocess_.drop_transient = cfg_.drop_dynamic;
  preprocess_.deskew = cfg_.deskew;
  preprocess_.sweep_period_s = cfg_.sweep_period_s;
  settings_.validate();
  source_.validate();
}

void Localizer::reset(const Eigen::Isometry3d& T_map_lidar, double stamp,
                      const std::optional<Eigen::Isometry3d>& motion_per_scan,
                      double scan_period_s) {
  // The first step() positions the scan at `stamp` itself: start one period earlier so that the
  // prediction lands there.
  const double period = scan_period_s > 0.0 ? scan_period_s : cfg_.sweep_period_s;
  motion_.reset(motion_per_scan, period);
  scores_.clear();
  T_ = motion_per_scan ? T_map_lidar * motion_per_scan->inverse() : T_map_lidar;
  stamp_ = motion_per_scan ? stamp - period : stamp;
  steps_ = 0;  // T_ is not an estimate yet: the velocity is only updated between estimates
  positioned_ = last_ok_ = false;
  gnss_disagreements_ = 0;
  last_fingerprint_ = 0;
}

void Localizer::set_map(std::shared_ptr<const registration::NdtTarget> map) {
  if (!map) throw InvalidArgument("Localizer::set_map: no map");
  owned_map_ = std::move(map);
  map_ = owned_map_.get();
}

RegistrationResult Localizer::align(const PointCloud& scan, const Eigen::Isometry3d& init,
                                    bool wide) const {
  registration::RegistrationSettings s = settings_;
  if (wide) {  // recovery: the widest lookup and more iterations
    s.neighbourhood = s.d2d_neighbourhood = registration::Neighbourhood::k27;
    s.max_iterations *= 2;
  } else {
    s.d2d_match = cfg_.fine_d2d_match;
  }
  if (cfg_.method == registration::Method::p2d) {
    return registration::align_p2d(*map_, registration::prepare_p2d_source(scan, source_), init, s);
  }
  return registration::align_d2d(
      *map_, registration::prepare_d2d_source(scan, source_, source_cells_, s.num_threads), init,
      s);
}

RegistrationResult Localizer::align_first(const PointCloud& scan,
                                          const Eigen::Isometry3d& init) const {
  // The initial pose can be metres and degrees off, and one registration from it can settle in
  // a wrong minimum (measured, in both directions):
  // - D2D with 1 m and 2 m source cells on the simulated suburban map, started 1 m / 5 deg off,
  //   stopped 0.45 m along the road and stayed there for 7-11 scans; 4 m cells found the road;
  // - D2D with 4 m cells on the simulated highway, started 0.5 m / 2 deg off, settled 0.6 m below
  //   the road for the whole drive; 1 m cells found the road.
  // So the finest fit of the scan to the map (P2D, or D2D with source cells of the map's own
  // size) runs twice: from the initial pose and from where coarse D2D cells (kCoarseFactor x the
  // map's) take it. Both ends are minima of the same (summed) cost and the lower one wins. D2D
  // with the configured cells then aligns from there, its terms combined as in tracking
  // (fine_d2d_match; with soft in the two finest fits, 1 of the 12 starts of the test
  // FirstScanFromAStartAlongTheRoadFindsTheRoad ended 0.93 m along the road).
  constexpr int kCoarseFactor = 4;
  using registration::align_d2d;
  const auto cells_of = [&](double size) {
    registration::SourceConfig c = source_;
    c.cell_size_m = size;
    return registration::prepare_d2d_source(scan, c, source_cells_, settings_.num_threads);
  };
  const double leaf = map_->leaf_size();
  const bool p2d = cfg_.method == registration::Method::p2d;
  const double size = source_.cell_size_m;
  // D2D: the coarse and the configured cells merged from the leaf-sized ones
  // (NdtMap::coarsened) where their size is a whole multiple of the leaf, rather than built from
  // the points again (2-3 ms less for a KITTI scan). sets: [0] leaf-sized (D2D), [1] coarse,
  // then the configured cells where they are neither.
  std::vector<std::vector<registration::Gaussian>> sets;
  const double ratio = size / leaf;
  const bool third = ratio != 1.0 && ratio != kCoarseFactor;
  if (p2d) {
    sets = {{}, cells_of(kCoarseFactor * leaf)};
  } else {
    registration::SourceConfig at_leaf = source_;
    at_leaf.cell_size_m = leaf;
    const double sizes[] = {kCoarseFactor * leaf, size};
    sets = registration::prepare_d2d_source_pyramid(scan, at_leaf, source_cells_,
                                                    std::span<const double>(sizes, third ? 2 : 1),
                                                    settings_.num_threads);
  }
  const std::vector<registration::Gaussian>& cells = sets[0];
  const std::vector<registration::Gaussian>& coarse_cells = sets[1];
  const std::vector<registration::Gaussian>& configured =
      !third ? (ratio == 1.0 ? cells : coarse_cells) : sets.back();
  const std::vector<Eigen::Vector3d> points =
      p2d ? registration::prepare_p2d_source(scan, source_) : std::vector<Eigen::Vector3d>{};
  const auto finest = [&](const Eigen::Isometry3d& from) {
    return p2d ? registration::align_p2d(*map_, points, from, settings_)
               : align_d2d(*map_, cells, from, settings_);
  };
  const RegistrationResult coarse = align_d2d(*map_, coarse_cells, init, settings_);
  RegistrationResult best = finest(init);
  double ms = coarse.time_ms + best.time_ms;
  if (coarse.num_correspondences > 0) {
    RegistrationResult other = finest(coarse.T_target_source);
    ms += other.time_ms;
    // score = -cost at the end: higher is better; without correspondences it is 0, the worst
    if (other.num_correspondences > 0 && other.score > best.score) best = std::move(other);
  }
  if (!p2d) {  // the configured cells, combined as in tracking, from the better end
    registration::RegistrationSettings fine = settings_;
    fine.d2d_match = cfg_.fine_d2d_match;
    best = align_d2d(*map_, configured, best.T_target_source, fine);
    ms += best.time_ms;
  }
  best.time_ms = ms;
  return best;
}

std::optional<Localizer::Hypothesis> Localizer::turned_starts(const PointCloud& scan,
                                                              const Eigen::Isometry3d& seed) const {
  if (!(cfg_.first_scan_yaw_step_deg > 0.0)) return std::nullopt;
  const int steps = static_cast<int>(std::floor(360.0 / cfg_.first_scan_yaw_step_deg + 1e-9));
  std::optional<Hypothesis> best;
  double ms = 0.0;
  for (int k = 1; k < steps; ++k) {
    const double yaw = lie::rad(k * cfg_.first_scan_yaw_step_deg);
    const Eigen::Isometry3d from = seed * lie::pose_from_xyzrpy(0, 0, 0, 0, 0, yaw);
    Hypothesis h{align_first(scan, from), {}};
    ms += h.fit.time_ms;
    if (!judge(h.fit, from, false, scan, h.agreement).accepted()) continue;
    if (!best || h.agreement.inlier_share > best->agreement.inlier_share) best = std::move(h);
  }
  if (best) best->fit.time_ms = ms;
  return best;
}

const char* to_string(Rejection r) {
  switch (r) {
    case Rejection::none:
      return "none";
    case Rejection::no_correspondences:
      return "no_correspondences";
    case Rejection::correspondence_ratio:
      return "correspondence_ratio";
    case Rejection::not_a_minimum:
      return "not_a_minimum";
    case Rejection::score:
      return "score";
    case Rejection::correction:
      return "correction";
    case Rejection::rotation_correction:
      return "rotation_correction";
    case Rejection::map_agreement:
      return "map_agreement";
    case Rejection::stamp:
      return "stamp";
    case Rejection::stale:
      return "stale";
  }
  return "none";
}

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::ok:
      return "ok";
    case Outcome::recovered:
      return "recovered";
    case Outcome::failed:
      return "failed";
  }
  return "failed";
}

Judgement judge_fit(const RegistrationResult& r, const Eigen::Isometry3d& from,
                    const JudgeBounds& b, const MapAgreement* agreement) {
  if (r.reason == registration::StopReason::no_correspondences) {
    return {Rejection::no_correspondences, "no correspondences"};
  }
  const double ratio = r.num_source ? double(r.num_correspondences) / r.num_source : 0.0;
  if (ratio < b.min_correspondence_ratio) {
    return {Rejection::correspondence_ratio, fmt::format("correspondence ratio {:.2f}", ratio)};
  }
  // Conditioning: at a minimum of the cost its Hessian is positive definite.
  const double lowest =
      Eigen::SelfAdjointEigenSolver<registration::Matrix6d>(r.H, Eigen::EigenvaluesOnly)
          .eigenvalues()
          .minCoeff();
  if (!(lowest > 0.0) || !r.T_target_source.matrix().allFinite()) {
    return {Rejection::not_a_minimum, "Hessian not positive definite"};
  }
  if (b.score_reference > 0.0 && r.score < b.min_score_ratio * b.score_reference) {
    return {Rejection::score, fmt::format("score {:.0f}, {:.2f} of the recent median", r.score,
                                          r.score / b.score_reference)};
  }
  const double jump = (r.T_target_source.translation() - from.translation()).norm();
  if (b.max_correction_m > 0.0 && jump > b.max_correction_m) {
    return {Rejection::correction, fmt::format("correction {:.2f} m", jump)};
  }
  const double turn =
      lie::deg(lie::rotation_angle(from.linear().transpose() * r.T_target_source.linear()));
  if (b.max_rotation_correction_deg > 0.0 && turn > b.max_rotation_correction_deg) {
    return {Rejection::rotation_correction, fmt::format("rotation correction {:.2f} deg", turn)};
  }
  if (agreement && b.min_inlier_share > 0.0 && agreement->inlier_share < b.min_inlier_share) {
    return {Rejection::map_agreement,
            fmt::format("{:.2f} of the points on the map", agreement->inlier_share)};
  }
  return {};
}

Localizer::Prediction Localizer::predict(double stamp, const std::optional<GnssObservation>& gnss,
                                         const std::optional<GyroMotion>& gyro) const {
  // Constant velocity, scaled to this scan's time step and to one sweep; the gyro's rotations
  // are measured, not extrapolated.
  Prediction p;
  p.T_map_lidar = T_;
  if (motion_.known()) {
    Eigen::Isometry3d motion = motion_.over(stamp - stamp_);
    if (gyro) motion.linear() = gyro->R_prev_curr;
    p.T_map_lidar = T_ * motion;
    p.sweep = motion_.over(cfg_.sweep_period_s);
    if (gyro) p.sweep->linear() = gyro->R_sweep;
  }
  if (gnss && (p.T_map_lidar.translation() - gnss->position).norm() > cfg_.gnss_gate_m) {
    p.T_map_lidar.translation() = gnss->position;  // far off: re-seed from GNSS, keep the heading
  }
  return p;
}

namespace {

/// A hash of a scan's size and of up to 1024 of its points, evenly spread: equal for a sweep
/// delivered twice, different for two sweeps (their noise differs), and cheap.
std::size_t fingerprint_of(const PointCloud& scan) {
  const std::size_t n = scan.xyz.size(), step = std::max<std::size_t>(1, n / 1024);
  std::string bytes;
  bytes.reserve(1024 * sizeof(scan.xyz[0]) + sizeof(n));
  bytes.append(reinterpret_cast<const char*>(&n), sizeof(n));
  for (std::size_t i = 0; i < n; i += step) {
    bytes.append(reinterpret_cast<const char*>(scan.xyz[i].data()), sizeof(scan.xyz[i]));
  }
  return std::hash<std::string_view>{}(bytes);
}

}  // namespace

void Localizer::gate(double stamp, std::optional<GnssObservation>& gnss,
                     std::optional<GyroMotion>& gyro, ScanEstimate& est) {
  if (!motion_.known()) return;  // nothing to check them against yet
  const Eigen::Isometry3d motion = motion_.over(stamp - stamp_);
  // Both of the gyro's rotations: over the interval (the prediction) and over the sweep (the
  // deskew); either one off, and neither is used.
  const auto off = [&](const Eigen::Matrix3d& predicted, const Eigen::Matrix3d& measured) {
    return lie::deg(lie::rotation_angle(predicted.transpose() * measured)) > cfg_.gyro_gate_deg;
  };
  if (gyro && (off(motion.linear(), gyro->R_prev_curr) ||
               off(motion_.over(cfg_.sweep_period_s).linear(), gyro->R_sweep))) {
    gyro.reset();
    est.gyro_gated = true;
  }
  if (!gnss) return;
  // Only an accepted last scan makes the prediction evidence against a fix; lost, the fix leads.
  const bool disagrees = ((T_ * motion).translation() - gnss->position).norm() > cfg_.gnss_gate_m;
  if (last_ok_ && disagrees && ++gnss_disagreements_ < cfg_.gnss_outlier_fixes) {
    gnss.reset();
    est.gnss_gated = true;
    return;
  }
  gnss_disagreements_ = 0;
}

Judgement Localizer::judge(const RegistrationResult& r, const Eigen::Isometry3d& from, bool tracked,
                           const PointCloud& scan, MapAgreement& agreement) const {
  // The first scan after reset() corrects the initial pose, whose error is larger than a
  // prediction's: it is judged against the wider initialisation bounds. Without a velocity the
  // start is no prediction, and the corrections are not bounded.
  const bool first = steps_ == 0, moving = motion_.known();
  JudgeBounds b;
  b.min_correspondence_ratio = cfg_.min_correspondence_ratio;
  b.max_correction_m = !moving ? 0.0 : first ? cfg_.init_max_correction_m : cfg_.max_correction_m;
  b.max_rotation_correction_deg = !moving ? 0.0
                                  : first ? cfg_.init_max_rotation_correction_deg
                                          : cfg_.max_rotation_correction_deg;
  // `tracked`: a fit from the prediction, whose score compares with the recent ones' median.
  if (tracked && !scores_.empty() && cfg_.min_score_ratio > 0.0) {
    std::vector<double> v(scores_.begin(), scores_.end());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    b.score_reference = v[v.size() / 2];
  }
  b.min_score_ratio = cfg_.min_score_ratio;
  b.min_inlier_share = cfg_.min_inlier_share;
  AgreementConfig ac;
  ac.neighbourhood = cfg_.method == registration::Method::p2d ? settings_.neighbourhood
                                                              : settings_.d2d_neighbourhood;
  agreement = r.reason == registration::StopReason::no_correspondences
                  ? MapAgreement{}
                  : map_agreement(*map_, scan, r.T_target_source, ac);
  return judge_fit(r, from, b, &agreement);
}

void Localizer::accept(const RegistrationResult& r, ScanEstimate& est) const {
  est.ok = true;
  est.outcome = est.recovered ? Outcome::recovered : Outcome::ok;
  est.status = to_string(est.outcome);
  est.T_map_lidar = r.T_target_source;
  // Covariance from the Hessian of the cost (its inverse), and degeneracy of the translation.
  est.covariance = r.H.inverse();  // positive definite: judged
  est.covariance.topLeftCorner<3, 3>().diagonal().array() +=
      cfg_.position_sigma_floor_m * cfg_.position_sigma_floor_m;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> et(r.H.topLeftCorner<3, 3>());
  const Eigen::Vector3d ev = et.eigenvalues().cwiseAbs();
  est.degenerate = ev.minCoeff() < cfg_.degenerate_ratio * ev.maxCoeff();
}

ScanEstimate Localizer::step(const PointCloud& raw, double stamp,
                             const std::optional<GnssObservation>& gnss,
                             const std::optional<GyroMotion>& gyro) {
  const auto t_start = std::chrono::steady_clock::now();
  ScanEstimate est;
  est.stamp = stamp;
  const std::size_t fingerprint = fingerprint_of(raw);
  if (steps_ > 0 && (!(stamp > stamp_) || fingerprint == last_fingerprint_)) {
    // Out of order, or the last sweep again: nothing to register, the state stays.
    est.rejection = stamp > stamp_ ? Rejection::stale : Rejection::stamp;
    est.rejected =
        est.rejection == Rejection::stale
            ? std::string("the same points as the last scan")
            : fmt::format("stamp {:.6f} s is not after the last scan's {:.6f} s", stamp, stamp_);
    est.status = "failed: " + est.rejected;
    est.T_map_lidar = predict(std::max(stamp, stamp_), std::nullopt, std::nullopt).T_map_lidar;
    return est;
  }
  last_fingerprint_ = fingerprint;
  std::optional<GnssObservation> fix = gnss;
  std::optional<GyroMotion> turn = gyro;
  gate(stamp, fix, turn, est);
  const Prediction p = predict(stamp, fix, turn);
  PointCloud work;
  const PointCloud& scan =
      tracking::preprocess_scan(raw, preprocess_, p.sweep, settings_.num_threads, work);
  const bool first = steps_ == 0;
  RegistrationResult r =
      first ? align_first(scan, p.T_map_lidar) : align(scan, p.T_map_lidar, false);
  est.registration_ms += r.time_ms;
  MapAgreement agreement;
  Judgement j = judge(r, p.T_map_lidar, !first, scan, agreement);
  est.rejection = j.reason;
  est.rejected = j.detail;
  if (!j.accepted()) {
    // Recovery: from the GNSS fix when there is one, with the widest search; until a scan is
    // accepted also from the start turned by each yaw step (a heading that may be anything).
    Eigen::Isometry3d seed = p.T_map_lidar;
    if (fix) seed.translation() = fix->position;
    RegistrationResult r2 = align(scan, seed, true);
    est.registration_ms += r2.time_ms;
    MapAgreement a2;
    if (judge(r2, seed, false, scan, a2).accepted()) {
      r = std::move(r2);
      agreement = a2;
      j = {};
      est.recovered = true;
    } else if (!positioned_ && steps_ % cfg_.turned_start_every == 0) {
      if (std::optional<Hypothesis> h = turned_starts(scan, seed)) {
        est.registration_ms += h->fit.time_ms;
        r = std::move(h->fit);
        agreement = h->agreement;
        j = {};
        est.recovered = true;
      }
    }
  }
  est.iterations = r.iterations;
  est.score = r.score;
  est.correspondence_ratio = r.num_source ? double(r.num_correspondences) / r.num_source : 0.0;
  if (j.accepted()) {
    accept(r, est);
  } else {
    est.outcome = Outcome::failed;
    est.status = "failed: " + j.detail;
    est.T_map_lidar = p.T_map_lidar;  // dead reckoning until the next scan registers
  }
  // A tracked scan updates the velocity (smoothed on se(3), measured over this scan's time
  // step) and the recent scores. A failed scan keeps the last good velocity; so does a
  // recovered one, whose pose does not follow from the last by the vehicle's motion.
  if (est.ok && !first && !est.recovered) {
    scores_.push_back(r.score);
    if (scores_.size() > static_cast<std::size_t>(cfg_.score_window)) scores_.pop_front();
    motion_.update(T_.inverse() * est.T_map_lidar, stamp - stamp_);
  }
  est.agreement = agreement;  // at the accepted fit, or the last one tried
  positioned_ = positioned_ || est.ok;
  last_ok_ = est.ok;
  T_ = est.T_map_lidar;
  stamp_ = stamp;
  ++steps_;
  est.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  return est;
}

}  // namespace ndtkit::localization
