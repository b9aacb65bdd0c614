// SPDX-License-Identifier: BSD-3-Clause
// What a positioning run decides before its first scan: where it starts (from the reference
// poses, a GNSS fix or a given pose) with which initial velocity, and whether correspondences
// are class-matched on the map it runs on.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/localization/localizer.hpp"
#include "ndtkit/map/label_vector.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/registration/target.hpp"
#include "ndtkit/registration/types.hpp"

namespace ndtkit::localization {

/// The fix within `max_dt_s` of `t` as a localizer observation, if there is one.
std::optional<GnssObservation> gnss_at(const std::vector<io::GnssFix>& fixes, double t,
                                       double max_dt_s = 0.2);

enum class StartFrom {
  reference,  ///< the drive's reference pose of the first scan, its first motion as velocity
  gnss,       ///< the GNSS fix at the first scan (heading from the reference poses when there
              ///< are any), the velocity from the first two fixes
  pose,       ///< a given pose, no velocity
};

struct StartConfig {
  StartFrom from = StartFrom::reference;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();     ///< for StartFrom::pose
  Eigen::Isometry3d perturb = Eigen::Isometry3d::Identity();  ///< applied in the lidar frame
};

/// The arguments of Localizer::reset for the drive's scans `frames` (at least one).
struct Start {
  Eigen::Isometry3d T_map_lidar = Eigen::Isometry3d::Identity();
  double stamp = 0.0;
  std::optional<Eigen::Isometry3d> motion_per_scan;
  double scan_period_s = 0.1;  ///< between the first two scans (the source's sweep with one)
};

/// InvalidArgument for a reference start on a drive without poses, or a GNSS start without a fix
/// at the first scan.
Start start_of(const io::ScanSource& drive, const std::vector<std::size_t>& frames,
               const std::vector<io::GnssFix>& fixes, const StartConfig& config);

/// How D2D correspondences are matched on a map.
struct ClassMatching {
  bool split_source_by_class = false;  ///< the scan's source cells by class (EA-NDT, D2D)
  registration::ClassMatch match = registration::ClassMatch::off;
  bool labelled_scans_on_geometric_map = false;  ///< matching switched off for that reason
  bool unlabelled_scans = false;                 ///< an EA-NDT map, but the scans carry no labels
};

/// True when every labelled cell of `target` carries one of the geometric labeller's classes:
/// how a version-1 map file, which does not store its label space, is judged.
bool only_geometric_classes(const registration::NdtTarget& target);

/// Class matching for a D2D or P2D run on a map of `type` and `label_space` (`first_window`
/// judges an unstated space): D2D on an EA-NDT map splits the source by class and keeps the
/// configured matching, unless the map's classes are the geometric labeller's while the scans
/// carry semantic labels (a scan's sidewalk is that map's ground), where matching is off.
ClassMatching class_matching(map::MapType type, map::LabelSpace label_space,
                             const registration::NdtTarget& first_window, bool scans_labelled,
                             registration::Method method, registration::ClassMatch configured);

}  // namespace ndtkit::localization
