// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/localization/setup.hpp"

#include "ndtkit/core/error.hpp"

namespace ndtkit::localization {

std::optional<GnssObservation> gnss_at(const std::vector<io::GnssFix>& fixes, double t,
                                       double max_dt_s) {
  const auto f = io::nearest_fix(fixes, t, max_dt_s);
  if (!f) return std::nullopt;
  GnssObservation obs;
  obs.position = f->position;
  obs.sigma_m = f->sigma_m;
  return obs;
}

Start start_of(const io::ScanSource& drive, const std::vector<std::size_t>& frames,
               const std::vector<io::GnssFix>& fixes, const StartConfig& config) {
  if (frames.empty()) throw InvalidArgument("start_of: no scan to start from");
  Start s;
  s.stamp = drive.stamp(frames[0]);
  const bool two = frames.size() > 1;
  std::optional<GnssObservation> first_fix;  // a GNSS start's
  s.scan_period_s = two ? drive.stamp(frames[1]) - s.stamp : drive.sweep_period_s();
  switch (config.from) {
    case StartFrom::reference:
      if (!drive.has_poses()) {
        throw InvalidArgument(drive.name() + ": a start from the reference needs poses");
      }
      s.T_map_lidar = drive.T_lidar0_lidar(frames[0]);
      // The vehicle is moving when positioning starts: the reference's first motion.
      if (two) s.motion_per_scan = s.T_map_lidar.inverse() * drive.T_lidar0_lidar(frames[1]);
      break;
    case StartFrom::gnss: {
      first_fix = gnss_at(fixes, s.stamp);
      if (!first_fix) throw InvalidArgument("GNSS start: no GNSS fix at the first scan");
      s.T_map_lidar.translation() = first_fix->position;
      if (drive.has_poses()) s.T_map_lidar.linear() = drive.T_lidar0_lidar(frames[0]).linear();
      break;
    }
    case StartFrom::pose:
      s.T_map_lidar = config.pose;
      break;
  }
  s.T_map_lidar = s.T_map_lidar * config.perturb;
  if (first_fix && two) {  // the velocity from the first two fixes
    if (const auto b = gnss_at(fixes, drive.stamp(frames[1]))) {
      Eigen::Isometry3d v = Eigen::Isometry3d::Identity();
      v.translation() = s.T_map_lidar.linear().transpose() * (b->position - first_fix->position);
      s.motion_per_scan = v;
    }
  }
  return s;
}

bool only_geometric_classes(const registration::NdtTarget& target) {
  bool labelled = false;
  for (const registration::Gaussian& g : target.cells()) {
    if (g.label == 0) continue;
    labelled = true;
    if (!map::is_geometric_class(map::unpack_label_vector(g.label).top())) return false;
  }
  return labelled;
}

ClassMatching class_matching(map::MapType type, map::LabelSpace label_space,
                             const registration::NdtTarget& first_window, bool scans_labelled,
                             registration::Method method, registration::ClassMatch configured) {
  ClassMatching c;
  c.match = configured;
  if (type != map::MapType::ea_ndt || method != registration::Method::d2d) return c;
  c.split_source_by_class = true;  // class-matched D2D on EA-NDT maps (ROADVIEW D5.7 §3.3.2)
  c.unlabelled_scans = !scans_labelled;
  const bool geometric_map =
      label_space == map::LabelSpace::geometric ||
      (label_space == map::LabelSpace::unstated && only_geometric_classes(first_window));
  if (scans_labelled && configured != registration::ClassMatch::off && geometric_map) {
    // Measured on the simulated suburban drive, June on a geometric map of February: hard
    // matching of the true scan classes 0.0045 m / 0.079 deg, off 0.0056 m / 0.0087 deg.
    c.match = registration::ClassMatch::off;
    c.labelled_scans_on_geometric_map = true;
  }
  return c;
}

}  // namespace ndtkit::localization
