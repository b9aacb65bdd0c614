// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/georef/georef.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/threads.hpp"
#include "ndtkit/eval/metrics.hpp"

namespace ndtkit::georef {
namespace {

/// How well positions with noise `sigma_m` fix a rotation fitted to them: about the axis of
/// their least in-plane spread, the angle is known to about sigma / sqrt(n lambda_2), rad
/// (lambda_2: the middle eigenvalue of their covariance). On a straight stretch lambda_2 is the
/// noise alone, and any roll about the line fits the positions equally well.
double rotation_sigma_rad(const std::vector<Eigen::Vector3d>& pts, double sigma_m) {
  if (pts.size() < 3) return std::numeric_limits<double>::infinity();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  cov /= static_cast<double>(pts.size());
  const double lambda2 =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(1);
  return sigma_m / std::sqrt(std::max(lambda2, 1e-300) * static_cast<double>(pts.size()));
}

struct FitToFixes {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<AttitudePrior> attitude;  ///< what holds the graphs' orientation (may be none)
};

/// The odometry, anchored at the first GNSS/INS pose (attitude R_world_start), fitted to the
/// fixes: rotated too where the fixes know the rotation better than the first scan's GNSS/INS
/// attitude does (cfg.start_attitude_sigma_deg), else only moved. There (a straight stretch, or
/// under 3 fixes) any roll about the line fits the fixes as well: a 2 s drive of the simulation
/// came out rolled by 136-155 deg. The GNSS/INS attitude of the first scan then holds the graphs'
/// orientation (test Georef.AStraightDriveKeepsItsOrientationWithGnss).
FitToFixes fit_to_fixes(const std::vector<Eigen::Isometry3d>& odom_world,
                        const std::vector<PositionPrior>& priors,
                        const Eigen::Matrix3d& R_world_start, const GeorefConfig& cfg) {
  FitToFixes out{odom_world, {}};
  std::vector<Eigen::Vector3d> from, to;
  std::vector<double> sigmas;
  for (const auto& p : priors) {
    from.push_back(odom_world[p.node].translation());
    to.push_back(p.position);
    sigmas.push_back(p.sigma_m);
  }
  std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
  const double attitude_sigma_rad = lie::rad(cfg.start_attitude_sigma_deg);
  if (rotation_sigma_rad(to, sigmas[sigmas.size() / 2]) < attitude_sigma_rad) {
    const Eigen::Affine3d A = eval::umeyama(from, to, false);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = A.linear();
    T.translation() = A.translation();
    for (auto& P : out.poses) P = T * P;
    return out;
  }
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) shift += to[i] - from[i];
  shift /= static_cast<double>(from.size());
  for (auto& P : out.poses) P.translation() += shift;
  out.attitude.push_back({0, R_world_start, attitude_sigma_rad});
  return out;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<Eigen::Vector3d> positions(const std::vector<Eigen::Isometry3d>& poses) {
  std::vector<Eigen::Vector3d> p;
  p.reserve(poses.size());
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

/// Odometry edges k-1 -> k; the covariance of scan k's ICP (its own frame) scaled and floored.
std::vector<RelativeEdge> odometry_edges(const GeorefResult& r, const GeorefConfig& cfg) {
  std::vector<RelativeEdge> edges;
  const double st2 = cfg.odometry_min_sigma_m * cfg.odometry_min_sigma_m;
  const double sr = lie::rad(cfg.odometry_min_sigma_deg);
  for (std::size_t k = 1; k < r.odometry.size(); ++k) {
    RelativeEdge e;
    e.from = k - 1;
    e.to = k;
    e.T_from_to = r.odometry[k - 1].T_odom_lidar.inverse() * r.odometry[k].T_odom_lidar;
    Matrix6d C = cfg.odometry_covariance_scale * r.odometry[k].covariance;
    C.diagonal().head<3>().array() += st2;
    C.diagonal().tail<3>().array() += sr * sr;
    e.information = C.inverse();
    edges.push_back(e);
  }
  return edges;
}

/// Gyro edges k-1 -> k: the rotation between the sweep starts, integrated from the gyro (the IMU
/// is in the lidar frame).
std::vector<RotationEdge> gyro_edges(const std::vector<io::ImuSample>& imu,
                                     const std::vector<double>& stamps, double sigma_deg) {
  std::vector<RotationEdge> edges;
  if (imu.empty() || !(sigma_deg > 0.0)) return edges;
  for (std::size_t k = 1; k < stamps.size(); ++k) {
    if (stamps[k - 1] < imu.front().t || stamps[k] > imu.back().t) continue;  // not covered
    edges.push_back(
        {k - 1, k, io::integrate_gyro(imu, stamps[k - 1], stamps[k]), lie::rad(sigma_deg)});
  }
  return edges;
}

std::vector<RelativeEdge> loop_edges(const std::vector<LoopCandidate>& loops,
                                     const LoopClosureConfig& c) {
  Matrix6d info = Matrix6d::Zero();
  info.diagonal().head<3>().setConstant(1.0 / (c.sigma_m * c.sigma_m));
  info.diagonal().tail<3>().setConstant(1.0 / std::pow(lie::rad(c.sigma_deg), 2));
  std::vector<RelativeEdge> edges;
  for (const LoopCandidate& l : loops) {
    if (!l.accepted) continue;
    edges.push_back({l.match, l.query, l.T_match_query, info, true});
  }
  return edges;
}

}  // namespace

void GnssDeskewConfig::validate() const {
  if (!(window_s > 0.0)) throw ConfigError("georef.gnss_deskew_window_s must be > 0");
  if (!(max_sigma_mps >= 0.0)) throw ConfigError("georef.gnss_deskew_max_sigma_mps must be >= 0");
}

void GeorefConfig::validate() const {
  odometry.validate();
  gnss_deskew.validate();
  loops.validate();
  graph.validate();
  if (!(odometry_covariance_scale > 0.0))
    throw ConfigError("georef.odometry_covariance_scale must be > 0");
  if (!(odometry_min_sigma_m > 0.0 && odometry_min_sigma_deg > 0.0))
    throw ConfigError("georef: odometry sigma floors must be > 0");
  if (!(gnss_min_sigma_m > 0.0)) throw ConfigError("georef.gnss_min_sigma_m must be > 0");
  if (!(gnss_vertical_factor > 0.0)) throw ConfigError("georef.gnss_vertical_factor must be > 0");
  if (!(start_attitude_sigma_deg > 0.0)) {
    throw ConfigError("georef.start_attitude_sigma_deg must be > 0");
  }
  if (!(gyro_sigma_deg >= 0.0)) throw ConfigError("georef.gyro_sigma_deg must be >= 0");
  if (!valid_thread_count(num_threads)) {
    throw ConfigError("georef.num_threads must be in [1, " + std::to_string(kMaxThreads) + "]");
  }
}

const GeorefVariant* GeorefResult::find(const std::string& name) const {
  for (const auto& v : variants)
    if (v.name == name) return &v;
  return nullptr;
}

const GeorefVariant& GeorefResult::best() const {
  for (const char* n : {"graph_gnss", "graph_loops", "odometry"})
    if (const auto* v = find(n)) return *v;
  throw InvalidArgument("georef result holds no trajectory");
}

std::vector<std::optional<Eigen::Vector3d>> gnss_sweep_translations(
    const std::vector<double>& stamps, double sweep_period_s, const std::vector<io::GnssFix>& gnss,
    const std::vector<io::ImuSample>& imu, const GnssDeskewConfig& cfg,
    const GnssInsConfig& gi_cfg) {
  cfg.validate();
  std::vector<std::optional<Eigen::Vector3d>> out(stamps.size());
  if (gnss.empty() || stamps.empty() || cfg.max_sigma_mps == 0.0) return out;
  // The GNSS/INS attitude at each sweep start turns the world velocity into the lidar frame.
  const GnssInsTrajectory gi = gnss_ins_trajectory(stamps, gnss, imu, gi_cfg);
  for (std::size_t k = 0; k < stamps.size(); ++k) {
    const auto v =
        gnss_velocity(gnss, stamps[k] + 0.5 * sweep_period_s, cfg.window_s, gi_cfg.max_gap_s);
    if (v && v->sigma_mps <= cfg.max_sigma_mps)
      out[k] = gi.T_world_lidar[k].linear().transpose() * v->v_world * sweep_period_s;
  }
  return out;
}

std::vector<odometry::OdometryFrame> run_odometry(const io::ScanSource& seq,
                                                  const std::vector<io::ImuSample>& imu,
                                                  const std::vector<io::GnssFix>& gnss,
                                                  const GeorefConfig& georef_config,
                                                  const map::Progress& progress) {
  georef_config.validate();
  odometry::KissIcpConfig config = georef_config.odometry;
  config.num_threads = georef_config.num_threads;
  odometry::KissIcp odo(config);
  std::vector<odometry::OdometryFrame> frames;
  const std::size_t n = seq.size();
  const double T = config.sweep_period_s;
  const auto stamp = [&](std::size_t k) { return seq.stamp(k); };
  std::optional<Eigen::Vector3d> initial_velocity;
  std::vector<std::optional<Eigen::Vector3d>> gnss_sweep(n);
  if (!gnss.empty() && n > 1) {
    const std::vector<double> first{stamp(0), stamp(1)};
    initial_velocity =
        initial_velocity_of(gnss_ins_trajectory(first, gnss, imu, georef_config.gnss_ins), first);
    std::vector<double> stamps(n);
    for (std::size_t k = 0; k < n; ++k) stamps[k] = stamp(k);
    gnss_sweep = gnss_sweep_translations(stamps, T, gnss, imu, georef_config.gnss_deskew,
                                         georef_config.gnss_ins);
  }
  for (std::size_t k = 0; k < n; ++k) {
    std::optional<odometry::MotionPrior> prior;
    Eigen::Isometry3d cv = odo.prediction();
    if (k <= 1 && initial_velocity) {
      cv.translation() = *initial_velocity * config.sweep_period_s;
      prior = odometry::MotionPrior{k == 0 ? Eigen::Isometry3d::Identity() : cv, cv, {}};
    }
    if (!imu.empty()) {
      // The gyro's rotation profile over the sweep, in 32 steps.
      const double t = stamp(k);
      constexpr int kSteps = 32;
      std::vector<Eigen::Matrix3d> profile{Eigen::Matrix3d::Identity()};
      for (int i = 1; i <= kSteps; ++i) {
        const double a = t + config.sweep_period_s * (i - 1) / kSteps,
                     b = t + config.sweep_period_s * i / kSteps;
        profile.push_back(profile.back() * io::integrate_gyro(imu, a, b));
      }
      if (k > 0) {
        prior = odometry::gyro_prior(cv, io::integrate_gyro(imu, stamp(k - 1), t), profile.back());
      } else if (prior) {
        prior->T_start_end.linear() = profile.back();
      }
      if (prior) prior->sweep_rotations = std::move(profile);
    }
    if (const auto& t_sweep = gnss_sweep[k]) {
      if (!prior)
        prior = odometry::MotionPrior{k == 0 ? Eigen::Isometry3d::Identity() : cv, cv, {}};
      prior->T_start_end.translation() = *t_sweep;
    }
    frames.push_back(odo.register_frame(seq.scan(k), prior));
    if (progress) progress(k + 1, n);
  }
  return frames;
}

GeorefResult georeference(const io::ScanSource& seq, const std::vector<io::GnssFix>& gnss,
                          const std::vector<io::ImuSample>& imu, const GeorefConfig& cfg_in,
                          const map::Progress& progress) {
  GeorefConfig cfg = cfg_in;
  cfg.odometry.num_threads = cfg.num_threads;
  cfg.graph.num_threads = cfg.num_threads;
  cfg.validate();
  if (seq.size() == 0) throw InvalidArgument(seq.name() + ": no scans");
  GeorefResult r;
  const std::size_t n = seq.size();
  r.stamps = seq.stamps();

  // 1. GNSS/INS (the odometry is anchored at its first pose and starts at its velocity).
  const bool with_gnss = !gnss.empty();
  r.frame = with_gnss ? "world" : "lidar0";
  std::vector<PositionPrior> priors;
  Eigen::Isometry3d T_world_odom = Eigen::Isometry3d::Identity();
  if (with_gnss) {
    const GnssInsTrajectory gi = gnss_ins_trajectory(r.stamps, gnss, imu, cfg.gnss_ins);
    r.variants.push_back({"gnss_ins", gi.T_world_lidar});
    T_world_odom = gi.T_world_lidar.front();
    for (std::size_t k = 0; k < n; ++k) {
      if (const auto f = io::interpolate_fix(gnss, r.stamps[k], cfg.gnss_ins.max_gap_s)) {
        const double sigma = std::max(cfg.gnss_min_sigma_m, f->sigma_m);
        priors.push_back({k, f->position, sigma, sigma * cfg.gnss_vertical_factor});
      }
    }
  }
  // 2. Odometry (deskewed by its constant-velocity prediction, gyro-aided where there is one).
  auto t0 = std::chrono::steady_clock::now();
  r.odometry = run_odometry(seq, imu, gnss, cfg, progress);
  r.odometry_ms = ms_since(t0);
  std::vector<Eigen::Isometry3d> odom;
  for (const auto& f : r.odometry) odom.push_back(f.T_odom_lidar);

  std::vector<Eigen::Isometry3d> odom_world;
  for (const auto& T : odom) odom_world.push_back(T_world_odom * T);
  r.variants.push_back({"odometry", odom_world});
  const std::vector<RelativeEdge> odo_edges = odometry_edges(r, cfg);
  const std::vector<RotationEdge> gyro = gyro_edges(imu, r.stamps, cfg.gyro_sigma_deg);

  // 3. A first fusion without loops gives the loop candidates' initial guesses.
  t0 = std::chrono::steady_clock::now();
  std::vector<Eigen::Isometry3d> guess = odom_world;
  std::vector<AttitudePrior> attitude;
  if (with_gnss && !priors.empty()) {
    const FitToFixes fit = fit_to_fixes(odom_world, priors, T_world_odom.linear(), cfg);
    attitude = fit.attitude;
    guess = optimize_pose_graph(fit.poses, odo_edges, priors, cfg.graph, gyro, attitude).poses;
  }
  double graph_ms = ms_since(t0);

  // 4. Loop closures: candidates from the GNSS/INS positions (odometry without GNSS).
  t0 = std::chrono::steady_clock::now();
  if (cfg.loop_closures) {
    const auto& proposer = with_gnss ? r.variants.front().poses : odom;
    r.loops = find_loop_candidates(positions(proposer), r.stamps, cfg.loops);
    verify_loop_candidates(r.loops, seq, odom, guess, cfg.odometry, cfg.loops, cfg.num_threads);
  }
  r.loops_ms = ms_since(t0);

  // 5. The graphs with loops, without and with GNSS.
  t0 = std::chrono::steady_clock::now();
  std::vector<RelativeEdge> edges = odo_edges;
  const auto le = loop_edges(r.loops, cfg.loops);
  edges.insert(edges.end(), le.begin(), le.end());
  r.graph_loops = optimize_pose_graph(odom_world, edges, {}, cfg.graph, gyro);
  r.variants.push_back({"graph_loops", r.graph_loops.poses});
  if (with_gnss && !priors.empty()) {
    r.graph_gnss = optimize_pose_graph(guess, edges, priors, cfg.graph, gyro, attitude);
    r.variants.push_back({"graph_gnss", r.graph_gnss.poses});
  }
  r.graph_ms = graph_ms + ms_since(t0);
  return r;
}

PointCloud accumulate_cloud(const io::ScanSource& seq, const std::vector<Eigen::Isometry3d>& poses,
                            const CloudConfig& cfg, const std::string& frame, int num_threads) {
  if (poses.size() > seq.size()) throw InvalidArgument("accumulate_cloud: more poses than scans");
  if (cfg.scan_stride == 0) throw InvalidArgument("accumulate_cloud: scan_stride must be >= 1");
  std::vector<std::size_t> frames;
  for (std::size_t k = 0; k < poses.size(); k += cfg.scan_stride) frames.push_back(k);
  std::vector<PointCloud> parts(frames.size());
  tbb::task_arena arena(std::max(1, num_threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, frames.size(), [&](std::size_t i) {
      const std::size_t k = frames[i];
      PointCloud scan = seq.scan(k);
      if (scan.has_time() && poses.size() > 1) {
        const Eigen::Isometry3d motion = k + 1 < poses.size() ? poses[k].inverse() * poses[k + 1]
                                                              : poses[k - 1].inverse() * poses[k];
        deskew(scan, motion, cfg.sweep_period_s);
      }
      std::vector<std::uint8_t> keep(scan.size(), 0);
      const double lo = cfg.min_range_m * cfg.min_range_m, hi = cfg.max_range_m * cfg.max_range_m;
      for (std::size_t j = 0; j < scan.size(); ++j) {
        const double r2 = scan.xyz[j].cast<double>().squaredNorm();
        bool ok = r2 >= lo && r2 <= hi;
        if (ok && cfg.drop_transient && scan.has_labels())
          ok = !semantic_kitti::is_transient(Label::semantic(scan.label[j]));
        keep[j] = ok;
      }
      scan = select(scan, keep);
      if (cfg.voxel_m > 0.0) scan = voxel_downsample(scan, cfg.voxel_m);
      scan.time.clear();
      scan.ring.clear();
      parts[i] = transformed(scan, poses[k], frame);
    });
  });
  PointCloud out;
  out.frame = frame;
  const bool labels = !parts.empty() && parts.front().has_labels();
  std::size_t total = 0;
  for (const auto& p : parts) total += p.size();
  out.reserve(total, labels);
  for (const auto& p : parts) {
    out.xyz.insert(out.xyz.end(), p.xyz.begin(), p.xyz.end());
    out.intensity.insert(out.intensity.end(), p.intensity.begin(), p.intensity.end());
    if (labels) out.label.insert(out.label.end(), p.label.begin(), p.label.end());
  }
  return out;
}

}  // namespace ndtkit::georef
