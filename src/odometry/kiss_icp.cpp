// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/odometry/kiss_icp.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>
#include <tsl/robin_set.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/core/threads.hpp"
#include "ndtkit/map/map_scans.hpp"

namespace ndtkit::odometry {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

struct Normal {
  Matrix6d JTJ = Matrix6d::Zero();
  Vec6 JTr = Vec6::Zero();
  double sse = 0.0;
  std::size_t n = 0;
  Normal& operator+=(const Normal& o) {
    JTJ += o.JTJ;
    JTr += o.JTr;
    sse += o.sse;
    n += o.n;
    return *this;
  }
};

/// KISS-ICP Eq. 7: the largest displacement a rotation error can cause within max_range, plus
/// the translation error.
double model_error(const Eigen::Isometry3d& deviation, double max_range) {
  const double theta = lie::rotation_angle(deviation.linear());
  return deviation.translation().norm() + 2.0 * max_range * std::sin(0.5 * theta);
}

}  // namespace

void KissIcpConfig::validate() const {
  if (!(max_range_m > 0.0)) throw ConfigError("odometry.max_range_m must be > 0");
  if (!(min_range_m >= 0.0 && min_range_m < max_range_m))
    throw ConfigError("odometry.min_range_m must be in [0, max_range_m)");
  if (!(voxel_size_m >= 0.0)) throw ConfigError("odometry.voxel_size_m must be >= 0");
  if (max_points_per_voxel < 1 || max_points_per_voxel > 255)
    throw ConfigError("odometry.max_points_per_voxel must be in [1, 255]");
  if (max_map_age_scans < 0) throw ConfigError("odometry.max_map_age_scans must be >= 0");
  if (!(initial_threshold_m > 0.0)) throw ConfigError("odometry.initial_threshold_m must be > 0");
  if (!(min_motion_m >= 0.0)) throw ConfigError("odometry.min_motion_m must be >= 0");
  if (max_iterations < 1) throw ConfigError("odometry.max_iterations must be >= 1");
  if (!(convergence > 0.0)) throw ConfigError("odometry.convergence must be > 0");
  if (!(sweep_period_s > 0.0)) throw ConfigError("odometry.sweep_period_s must be > 0");
  if (!valid_thread_count(num_threads)) {
    throw ConfigError("odometry.num_threads must be in [1, " + std::to_string(kMaxThreads) + "]");
  }
}

namespace {

/// T_start_u: constant twist xi (a screw: an arc in a turn), the rotation from the profile if
/// there is one.
Eigen::Isometry3d sweep_pose(const lie::Vec6& xi, const std::vector<Eigen::Matrix3d>& rotations,
                             double v) {
  Eigen::Isometry3d T = lie::se3_exp(xi * v);
  if (rotations.size() < 2) return T;
  const double x = std::clamp(v, 0.0, 1.0) * double(rotations.size() - 1);
  const std::size_t i = std::min(rotations.size() - 2, static_cast<std::size_t>(x));
  const Eigen::Matrix3d dR = rotations[i].transpose() * rotations[i + 1];
  T.linear() = rotations[i] * lie::so3_exp(lie::so3_log(dR) * (x - double(i)));
  return T;
}

}  // namespace

Eigen::Isometry3d Deskew::at(double u) const {
  const lie::Vec6 xi = lie::se3_log(T_start_end);
  const Eigen::Isometry3d T_u = sweep_pose(xi, rotations, u);
  return reference == 0.0 ? T_u : sweep_pose(xi, rotations, reference).inverse() * T_u;
}

std::vector<Eigen::Isometry3d> Deskew::table(int steps) const {
  const lie::Vec6 xi = lie::se3_log(T_start_end);
  const Eigen::Isometry3d T_ref_inv = sweep_pose(xi, rotations, reference).inverse();
  std::vector<Eigen::Isometry3d> out(static_cast<std::size_t>(steps) + 1);
  for (int i = 0; i <= steps; ++i)
    out[i] = T_ref_inv * sweep_pose(xi, rotations, double(i) / steps);
  return out;
}

std::vector<Eigen::Vector3d> preprocess(const PointCloud& scan, const KissIcpConfig& cfg,
                                        const Deskew& deskew_in, double voxel_m) {
  const bool deskew = cfg.deskew && scan.has_time();
  // Deskew (KISS-ICP §III-A), tabulated on kDeskewSteps time steps per sweep (0.1 ms at 10 Hz:
  // under 1 mm at 10 m/s).
  constexpr int kDeskewSteps = 1024;
  std::vector<Eigen::Isometry3d> table;
  if (deskew) {
    table = deskew_in.table(kDeskewSteps);
  }
  const double r2_min = cfg.min_range_m * cfg.min_range_m,
               r2_max = cfg.max_range_m * cfg.max_range_m;
  const bool thin = voxel_m > 0.0;
  const double inv = thin ? 1.0 / voxel_m : 0.0;
  tsl::robin_set<std::uint64_t, VoxelKeyHash> seen;
  if (thin) seen.reserve(scan.size() / 4 + 16);
  std::vector<Eigen::Vector3d> out;
  out.reserve(thin ? scan.size() / 4 + 16 : scan.size());
  const double cv = std::cos(lie::rad(cfg.vertical_correction_deg));
  const double sv = std::sin(lie::rad(cfg.vertical_correction_deg));
  for (std::size_t i = 0; i < scan.size(); ++i) {
    Eigen::Vector3d p = scan.xyz[i].cast<double>();
    const double r2 = p.squaredNorm();
    if (!(r2 >= r2_min && r2 <= r2_max)) continue;  // also drops NaN
    if (sv != 0.0) {
      // Rotate p by the angle about the horizontal axis p x z: its elevation grows by the angle.
      const double h = std::hypot(p.x(), p.y());
      if (h > 0.0) p = cv * p + sv * (Eigen::Vector3d::UnitZ() * r2 - p * p.z()) / h;
    }
    if (cfg.drop_transient && scan.has_labels() &&
        semantic_kitti::is_transient(Label::semantic(scan.label[i]))) {
      continue;
    }
    if (deskew) {
      const double u = std::clamp(scan.time[i] / cfg.sweep_period_s, 0.0, 1.0);
      p = table[static_cast<std::size_t>(std::lround(u * kDeskewSteps))] * p;
    }
    if (thin) {
      const VoxelCoord c = voxel_coord(p, inv);
      if (!voxel_in_range(c) || !seen.insert(pack_voxel(c)).second) continue;
    }
    out.push_back(p);
  }
  return out;
}

std::vector<Eigen::Vector3d> voxel_first_point(const std::vector<Eigen::Vector3d>& points,
                                               double voxel_m) {
  const double inv = 1.0 / voxel_m;
  tsl::robin_set<std::uint64_t, VoxelKeyHash> seen;
  seen.reserve(points.size() / 2 + 16);
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size() / 2 + 16);
  for (const Eigen::Vector3d& p : points) {
    const VoxelCoord c = voxel_coord(p, inv);
    if (voxel_in_range(c) && seen.insert(pack_voxel(c)).second) out.push_back(p);
  }
  return out;
}

IcpResult align_points(const std::vector<Eigen::Vector3d>& source, const VoxelHashMap& map,
                       const Eigen::Isometry3d& T_init, double sigma, const KissIcpConfig& cfg) {
  IcpResult res;
  res.T = T_init;
  if (map.empty() || source.empty()) return res;
  const double max_d2 = 9.0 * sigma * sigma;  // correspondences within 3 sigma
  const double kernel = sigma / 3.0;          // Geman-McClure scale (§III-E)
  const double k2 = kernel * kernel;
  tbb::task_arena arena(cfg.num_threads);
  const auto linearise = [&](const Eigen::Isometry3d& T) {
    return arena.execute([&] {
      return tbb::parallel_deterministic_reduce(
          tbb::blocked_range<std::size_t>(0, source.size(), 1024), Normal{},
          [&](const tbb::blocked_range<std::size_t>& r, Normal acc) {
            Eigen::Vector3d q;
            double d2 = 0.0;
            for (std::size_t i = r.begin(); i < r.end(); ++i) {
              const Eigen::Vector3d p = T * source[i];
              if (!map.nearest(p, q, d2) || d2 > max_d2) continue;
              const Eigen::Vector3d e = p - q;
              // Geman-McClure weight w = k^2 / (k + r^2)^2 as KISS-ICP applies it.
              const double w = k2 / ((kernel + d2) * (kernel + d2));
              Eigen::Matrix<double, 3, 6> J;
              J.leftCols<3>().setIdentity();
              J.rightCols<3>() = -lie::hat(p);
              acc.JTJ.noalias() += w * J.transpose() * J;
              acc.JTr.noalias() += w * J.transpose() * e;
              acc.sse += w * d2;
              ++acc.n;
            }
            return acc;
          },
          [](Normal a, const Normal& b) { return a += b; });
    });
  };
  Normal ne;
  for (int it = 0; it < cfg.max_iterations; ++it) {
    ne = linearise(res.T);
    res.iterations = it + 1;
    if (ne.n < 6) break;
    const Vec6 dx = ne.JTJ.ldlt().solve(-ne.JTr);
    res.T = lie::se3_exp(dx) * res.T;
    if (dx.norm() < cfg.convergence) break;
  }
  ne = linearise(res.T);
  res.H = ne.JTJ;
  res.weighted_sse = ne.sse;
  res.correspondences = ne.n;
  return res;
}

KissIcp::KissIcp(KissIcpConfig config)
    : config_((config.validate(), config)), map_(config_.voxel(), config_.max_points_per_voxel) {}

double KissIcp::threshold() const {
  // §III-D, Eq. 8: sigma = sqrt(mean of the squared model errors seen so far).
  if (model_samples_ == 0) return config_.initial_threshold_m;
  return std::sqrt(model_sse_ / static_cast<double>(model_samples_));
}

Eigen::Isometry3d KissIcp::prediction() const {
  if (poses_.size() < 2) return Eigen::Isometry3d::Identity();
  return poses_[poses_.size() - 2].inverse() * poses_.back();
}

MotionPrior gyro_prior(const Eigen::Isometry3d& cv, const Eigen::Matrix3d& R_prev_curr,
                       const Eigen::Matrix3d& R_sweep) {
  MotionPrior p;
  p.T_prev_curr = cv;
  p.T_prev_curr.linear() = R_prev_curr;
  p.T_start_end = cv;
  p.T_start_end.linear() = R_sweep;
  return p;
}

OdometryFrame KissIcp::register_frame(const PointCloud& scan,
                                      const std::optional<MotionPrior>& prior) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Isometry3d last = poses_.empty() ? Eigen::Isometry3d::Identity() : poses_.back();
  // Constant velocity (§III-A): the last motion predicts this one and deskews its sweep (frame
  // period = sweep period); a prior from another sensor replaces both.
  const Eigen::Isometry3d sweep = prior ? prior->T_start_end : prediction();
  // The scan is registered in its mid-sweep frame, as KISS-ICP does: an error of the deskew
  // velocity then stretches the scan symmetrically instead of shifting it, which would feed the
  // error back into the next velocity (an along-track oscillation on weakly constrained roads).
  const bool deskew = config_.deskew && scan.has_time();
  const Eigen::Isometry3d half =
      deskew
          ? Deskew{sweep, prior ? prior->sweep_rotations : std::vector<Eigen::Matrix3d>{}, 0.0}.at(
                0.5)
          : Eigen::Isometry3d::Identity();
  // A prior's motion is sweep start to sweep start; the poses are mid-sweep. Where the turn
  // rate changes within a sweep (a turn begins) the two differ by half a sweep's rotation.
  const Eigen::Isometry3d delta =
      prior ? last_half_.inverse() * prior->T_prev_curr * half : prediction();
  // Mid-sweep poses; the first scan's sweep start is the odometry frame's origin.
  const Eigen::Isometry3d guess = poses_.empty() ? half : last * delta;
  const double v = config_.voxel();
  Deskew dk{sweep, prior ? prior->sweep_rotations : std::vector<Eigen::Matrix3d>{},
            deskew ? 0.5 : 0.0};
  const std::vector<Eigen::Vector3d> frame = preprocess(scan, config_, dk, 0.5 * v);
  const std::vector<Eigen::Vector3d> source = voxel_first_point(frame, 1.5 * v);

  OdometryFrame out;
  const auto t1 = std::chrono::steady_clock::now();
  out.preprocess_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  out.threshold_m = threshold();
  out.source_points = source.size();
  Eigen::Isometry3d T = guess;
  if (!map_.empty()) {
    const IcpResult icp = align_points(source, map_, guess, out.threshold_m, config_);
    T = icp.T;
    out.registration_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    out.iterations = icp.iterations;
    out.correspondences = icp.correspondences;
    if (icp.correspondences > 6) {
      const double s2 = icp.weighted_sse / static_cast<double>(icp.correspondences - 6);
      const Eigen::FullPivLU<Matrix6d> lu(icp.H);
      if (lu.isInvertible()) {
        // Left (map-frame) covariance moved into the pose's own frame: Ad(T^-1) C Ad(T^-1)^T.
        const Matrix6d C_left = s2 * lu.inverse();
        const Matrix6d A = lie::se3_adjoint(T.inverse());
        out.covariance = A * C_left * A.transpose();
      }
    }
    const Eigen::Isometry3d deviation = guess.inverse() * T;
    const double err = model_error(deviation, config_.max_range_m);
    if (err > config_.min_motion_m) {
      model_sse_ += err * err;
      ++model_samples_;
    }
  }
  // Map update (§III-C): the half-voxel frame in the map frame, far voxels dropped.
  std::vector<Eigen::Vector3d> frame_map(frame.size());
  for (std::size_t i = 0; i < frame.size(); ++i) frame_map[i] = T * frame[i];
  const auto stamp = static_cast<std::uint32_t>(poses_.size());
  map_.add(frame_map, stamp);
  const std::uint32_t age = static_cast<std::uint32_t>(config_.max_map_age_scans);
  map_.remove_far(T.translation(), config_.max_range_m, age > 0 && stamp > age ? stamp - age : 0);
  // Re-orthonormalise: the constant-velocity chain T_k-1 T_k-2^-1 T_k-1 (inverse = transpose)
  // would otherwise amplify rounding errors of R by about 2.4x per scan.
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  poses_.push_back(T);
  last_half_ = half;
  out.T_odom_lidar = T * half.inverse();  // back to the sweep start
  if (poses_.size() == 1 && !prior && deskew)
    first_scan_ = scan;
  else if (poses_.size() == 2 && !prior && deskew && first_scan_)
    restart_deskewed(scan, out);
  else
    first_scan_.reset();
  out.map_points = map_.num_points();
  out.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

void KissIcp::restart_deskewed(const PointCloud& second, OdometryFrame& out) {
  // The first scan's sweep start is the origin, the second's is `motion` from it, and both
  // sweeps are taken to move as much (constant velocity): the map is rebuilt from the first
  // scan deskewed to its mid-sweep frame and the second registered again, deskewed as well.
  const Eigen::Isometry3d motion = poses_[0].inverse() * poses_[1];
  const Deskew dk{motion, {}, 0.5};
  const Eigen::Isometry3d half = Deskew{motion, {}, 0.0}.at(0.5);
  const double v = config_.voxel();
  map_ = VoxelHashMap(v, config_.max_points_per_voxel);
  std::vector<Eigen::Vector3d> first = preprocess(*first_scan_, config_, dk, 0.5 * v);
  for (Eigen::Vector3d& p : first) p = half * p;
  map_.add(first, 0);
  const std::vector<Eigen::Vector3d> frame = preprocess(second, config_, dk, 0.5 * v);
  const IcpResult icp =
      align_points(voxel_first_point(frame, 1.5 * v), map_, motion * half, threshold(), config_);
  std::vector<Eigen::Vector3d> frame_map(frame.size());
  for (std::size_t i = 0; i < frame.size(); ++i) frame_map[i] = icp.T * frame[i];
  map_.add(frame_map, 1);
  poses_ = {half, icp.T};
  last_half_ = half;
  out.T_odom_lidar = icp.T * half.inverse();
  out.iterations += icp.iterations;
  out.correspondences = icp.correspondences;
  out.map_points = map_.num_points();
  first_scan_.reset();
}

}  // namespace ndtkit::odometry
