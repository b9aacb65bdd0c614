// SPDX-License-Identifier: BSD-3-Clause
// Loop closures of the map drive (ROADVIEW D5.7 §3.1): candidate scan pairs that come within a
// radius of each other but lie apart in time, each verified by robust point-to-point ICP of two
// local submaps (coarse to fine) and an acceptance test; rejected candidates keep their reason.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/odometry/kiss_icp.hpp"

namespace ndtkit::georef {

struct LoopClosureConfig {
  double search_radius_m = 25.0;  ///< candidates: positions closer than this, m (ROADVIEW D5.7)
  double min_time_gap_s = 20.0;   ///< ... and at least this far apart in time, s
  int candidate_stride = 10;      ///< one query scan every this many scans
  int submap_half_width = 5;      ///< a submap holds the scans within this many of its centre
  double submap_voxel_m = 0.2;    ///< submap points are thinned to one per voxel, m
  double target_voxel_m = 0.5;    ///< voxel of the matched submap's ICP map, m
  /// ICP correspondence thresholds sigma, coarse to fine, m (correspondences within 3 sigma).
  std::vector<double> icp_thresholds_m = {1.0, 0.3, 0.1};
  /// Acceptance: the share of query points within overlap_distance_m of a matched point after
  /// ICP, and the correction of the initial guess no larger than the bounds.
  double overlap_distance_m = 0.3;
  double min_overlap = 0.5;
  double max_correction_m = 3.0;
  double max_correction_deg = 10.0;
  double sigma_m = 0.05;   ///< loop edge standard deviation, translation, m
  double sigma_deg = 0.1;  ///< ... rotation, deg
  void validate() const;   ///< throws ConfigError naming the field
};

struct LoopCandidate {
  std::size_t query = 0, match = 0;  ///< scan indices, match earlier than query
  double distance_m = 0.0;           ///< between the positions that proposed the pair
  bool accepted = false;
  std::string reason;  ///< why it was rejected ("" when accepted)
  Eigen::Isometry3d T_match_query = Eigen::Isometry3d::Identity();
  double overlap = 0.0;  ///< share of query points near a matched point after ICP
  double correction_m = 0.0, correction_deg = 0.0;  ///< registration result vs initial guess
  int iterations = 0;
};

/// For every candidate_stride-th scan, the closest earlier scan within the radius and time gap.
std::vector<LoopCandidate> find_loop_candidates(const std::vector<Eigen::Vector3d>& positions,
                                                const std::vector<double>& stamps,
                                                const LoopClosureConfig& config);

/// Verifies candidates in place: submaps around both scans (the odometry poses place the scans of
/// a submap relative to its centre), ICP from the guess T_match^-1 T_query of `poses`.
void verify_loop_candidates(std::vector<LoopCandidate>& candidates, const io::ScanSource& seq,
                            const std::vector<Eigen::Isometry3d>& odometry_poses,
                            const std::vector<Eigen::Isometry3d>& poses,
                            const odometry::KissIcpConfig& scan_filter,
                            const LoopClosureConfig& config, int num_threads);

}  // namespace ndtkit::georef
