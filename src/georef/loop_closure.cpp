// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/georef/loop_closure.hpp"

#include <fmt/format.h>

#include <limits>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"

namespace ndtkit::georef {
namespace {

/// The scans around `centre` in the centre's lidar frame (the odometry places them and deskews
/// them), thinned to one point per submap voxel.
std::vector<Eigen::Vector3d> submap(const io::ScanSource& seq,
                                    const std::vector<Eigen::Isometry3d>& odom, std::size_t centre,
                                    const odometry::KissIcpConfig& filter,
                                    const LoopClosureConfig& cfg) {
  const std::size_t h = static_cast<std::size_t>(cfg.submap_half_width);
  const std::size_t lo = centre >= h ? centre - h : 0;
  const std::size_t hi = std::min(odom.size() - 1, centre + h);
  const Eigen::Isometry3d T_c_inv = odom[centre].inverse();
  std::vector<Eigen::Vector3d> all;
  for (std::size_t k = lo; k <= hi; ++k) {
    const Eigen::Isometry3d motion =
        k + 1 < odom.size() ? odom[k].inverse() * odom[k + 1] : odom[k - 1].inverse() * odom[k];
    const Eigen::Isometry3d T = T_c_inv * odom[k];
    for (const Eigen::Vector3d& p :
         odometry::preprocess(seq.scan(k), filter, {motion, {}, 0.0}, cfg.submap_voxel_m))
      all.push_back(T * p);
  }
  return odometry::voxel_first_point(all, cfg.submap_voxel_m);
}

}  // namespace

void LoopClosureConfig::validate() const {
  if (!(search_radius_m > 0.0)) throw ConfigError("loops.search_radius_m must be > 0");
  if (!(min_time_gap_s >= 0.0)) throw ConfigError("loops.min_time_gap_s must be >= 0");
  if (candidate_stride < 1) throw ConfigError("loops.candidate_stride must be >= 1");
  if (submap_half_width < 0) throw ConfigError("loops.submap_half_width must be >= 0");
  if (!(submap_voxel_m > 0.0)) throw ConfigError("loops.submap_voxel_m must be > 0");
  if (!(target_voxel_m > 0.0)) throw ConfigError("loops.target_voxel_m must be > 0");
  if (icp_thresholds_m.empty()) throw ConfigError("loops.icp_thresholds_m must not be empty");
  for (const double t : icp_thresholds_m)
    if (!(t > 0.0)) throw ConfigError("loops.icp_thresholds_m must be > 0");
  if (!(overlap_distance_m > 0.0)) throw ConfigError("loops.overlap_distance_m must be > 0");
  if (!(min_overlap >= 0.0 && min_overlap <= 1.0))
    throw ConfigError("loops.min_overlap must be in [0, 1]");
  if (!(max_correction_m > 0.0 && max_correction_deg > 0.0))
    throw ConfigError("loops: correction bounds must be > 0");
  if (!(sigma_m > 0.0 && sigma_deg > 0.0)) throw ConfigError("loops: sigmas must be > 0");
}

std::vector<LoopCandidate> find_loop_candidates(const std::vector<Eigen::Vector3d>& positions,
                                                const std::vector<double>& stamps,
                                                const LoopClosureConfig& cfg) {
  cfg.validate();
  if (positions.size() != stamps.size())
    throw InvalidArgument("loop candidates: positions and stamps differ in length");
  std::vector<LoopCandidate> out;
  for (std::size_t q = 0; q < positions.size();
       q += static_cast<std::size_t>(cfg.candidate_stride)) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t match = 0;
    for (std::size_t m = 0; m < q; ++m) {
      if (stamps[q] - stamps[m] < cfg.min_time_gap_s) break;  // stamps increase
      const double d = (positions[q] - positions[m]).norm();
      if (d < best) {
        best = d;
        match = m;
      }
    }
    if (best <= cfg.search_radius_m) {
      LoopCandidate c;
      c.query = q;
      c.match = match;
      c.distance_m = best;
      out.push_back(c);
    }
  }
  return out;
}

void verify_loop_candidates(std::vector<LoopCandidate>& candidates, const io::ScanSource& seq,
                            const std::vector<Eigen::Isometry3d>& odom,
                            const std::vector<Eigen::Isometry3d>& poses,
                            const odometry::KissIcpConfig& filter, const LoopClosureConfig& cfg,
                            int num_threads) {
  cfg.validate();
  if (odom.size() != poses.size() || odom.size() > seq.size())
    throw InvalidArgument("loop verification: pose lists do not match the sequence");
  odometry::KissIcpConfig icp = filter;
  icp.num_threads = std::max(1, num_threads);
  icp.max_iterations = 100;
  for (LoopCandidate& c : candidates) {
    const auto target_pts = submap(seq, odom, c.match, filter, cfg);
    const auto source_pts = submap(seq, odom, c.query, filter, cfg);
    odometry::VoxelHashMap target(cfg.target_voxel_m, 20);
    target.add(target_pts);
    const Eigen::Isometry3d guess = poses[c.match].inverse() * poses[c.query];
    // Coarse to fine robust point-to-point ICP (the odometry's registration).
    Eigen::Isometry3d T = guess;
    odometry::IcpResult r;
    for (const double sigma : cfg.icp_thresholds_m) {
      r = odometry::align_points(source_pts, target, T, sigma, icp);
      T = r.T;
    }
    // Overlap: share of source points with a target point within overlap_distance_m.
    std::size_t near = 0;
    const double d_ok = cfg.overlap_distance_m;
    for (const Eigen::Vector3d& p : source_pts) {
      Eigen::Vector3d q;
      double d2 = 0.0;
      if (target.nearest(T * p, q, d2) && d2 <= d_ok * d_ok) ++near;
    }
    const Eigen::Isometry3d corr = guess.inverse() * T;
    c.T_match_query = T;
    c.iterations = r.iterations;
    c.overlap = source_pts.empty() ? 0.0 : double(near) / double(source_pts.size());
    c.correction_m = corr.translation().norm();
    c.correction_deg = lie::deg(lie::rotation_angle(corr.linear()));
    if (c.overlap < cfg.min_overlap) {
      c.reason = fmt::format("overlap {:.2f} < {:.2f}", c.overlap, cfg.min_overlap);
    } else if (c.correction_m > cfg.max_correction_m || c.correction_deg > cfg.max_correction_deg) {
      c.reason = fmt::format("correction {:.2f} m / {:.2f} deg beyond the bound", c.correction_m,
                             c.correction_deg);
    }
    c.accepted = c.reason.empty();
  }
}
}  // namespace ndtkit::georef
