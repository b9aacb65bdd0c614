// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/eval/metrics.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/lie.hpp"

namespace ndtkit::eval {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(
      v.size() - 1, static_cast<std::size_t>(std::max(0.0, q) * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

ErrorStats statistics(const std::vector<double>& e) {
  ErrorStats s;
  s.count = e.size();
  if (e.empty()) return s;
  std::vector<double> sorted = e;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0;
  for (double x : e) {
    sum += x;
    s.sse += x * x;
  }
  const double n = static_cast<double>(e.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(s.sse / n);
  double var = 0.0;
  for (double x : e) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);  // population std, as numpy's default
  s.min = sorted.front();
  s.max = sorted.back();
  const std::size_t m = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
  return s;
}

Eigen::Affine3d umeyama(const std::vector<Eigen::Vector3d>& x,
                        const std::vector<Eigen::Vector3d>& y, bool with_scale) {
  if (x.size() != y.size() || x.size() < 3) {
    throw InvalidArgument(
        fmt::format("umeyama: needs >= 3 matched points, got {} and {}", x.size(), y.size()));
  }
  const double n = static_cast<double>(x.size());
  Eigen::Vector3d mx = Eigen::Vector3d::Zero(), my = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sigma_x = 0.0;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    sigma_x += (x[i] - mx).squaredNorm();
    cov += (y[i] - my) * (x[i] - mx).transpose();
  }
  sigma_x /= n;
  cov /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
  const Eigen::Matrix3d R = svd.matrixU() * S * svd.matrixV().transpose();
  const double c = with_scale ? (svd.singularValues().asDiagonal() * S).trace() / sigma_x : 1.0;
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.linear() = c * R;
  T.translation() = my - c * R * mx;
  return T;
}

std::vector<std::pair<std::size_t, std::size_t>> associate(const io::Trajectory& ref,
                                                           const io::Trajectory& est,
                                                           double max_diff_s) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  if (ref.stamps.empty() || est.stamps.empty()) {
    if (ref.size() != est.size()) {
      throw InvalidArgument(
          fmt::format("trajectories without stamps must have equal length "
                      "({} vs {})",
                      ref.size(), est.size()));
    }
    for (std::size_t i = 0; i < ref.size(); ++i) out.emplace_back(i, i);
    return out;
  }
  // As evo's associate_trajectories: each stamp of the shorter trajectory is matched with the
  // nearest stamp of the longer one, kept when within max_diff_s.
  const bool ref_shorter = ref.size() <= est.size();
  const std::vector<double>& a = ref_shorter ? ref.stamps : est.stamps;
  const std::vector<double>& b = ref_shorter ? est.stamps : ref.stamps;
  std::size_t j = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    while (j + 1 < b.size() && std::abs(b[j + 1] - a[i]) < std::abs(b[j] - a[i])) ++j;
    if (std::abs(b[j] - a[i]) <= max_diff_s) {
      out.emplace_back(ref_shorter ? i : j, ref_shorter ? j : i);
    }
  }
  return out;
}

PosePairs matched(const io::Trajectory& ref, const io::Trajectory& est, double max_diff_s) {
  PosePairs p;
  for (const auto& [i, j] : associate(ref, est, max_diff_s)) {
    p.ref.push_back(ref.poses[i]);
    p.est.push_back(est.poses[j]);
  }
  if (p.ref.empty()) throw InvalidArgument("no poses could be associated by timestamp");
  return p;
}

void align_se3(PosePairs& p) {
  if (p.ref.size() < 3) {
    throw InvalidArgument("SE(3) alignment needs at least 3 associated poses, got " +
                          std::to_string(p.ref.size()));
  }
  std::vector<Eigen::Vector3d> from, to;
  for (std::size_t i = 0; i < p.ref.size(); ++i) {
    from.push_back(p.est[i].translation());
    to.push_back(p.ref[i].translation());
  }
  const Eigen::Isometry3d T(umeyama(from, to, false).matrix());
  for (auto& e : p.est) e = T * e;
}

AlignmentCheck alignment_check(const PosePairs& p) {
  AlignmentCheck c;
  if (p.ref.size() < 2) return {0.0, 0.0, true};
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& T : p.ref) mean += T.translation();
  mean /= double(p.ref.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& T : p.ref)
    cov += (T.translation() - mean) * (T.translation() - mean).transpose();
  cov /= double(p.ref.size());
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();  // ascending
  c.spread_along_m = std::sqrt(std::max(ev(2), 0.0));
  c.spread_across_m = std::sqrt(std::max(ev(1), 0.0));
  c.degenerate = c.spread_across_m < std::max(0.1, 0.01 * c.spread_along_m);
  return c;
}

std::vector<double> ape_translation(const PosePairs& p) {
  std::vector<double> e;
  for (std::size_t i = 0; i < p.ref.size(); ++i) {
    e.push_back((p.ref[i].inverse() * p.est[i]).translation().norm());
  }
  return e;
}

std::vector<double> rpe_translation(const PosePairs& p, double delta_m) {
  // Consecutive pairs by path length, as evo's filter_pairs_by_path. Like evo's RPE, the pairs
  // are chosen on the *estimated* trajectory (this reproduces its published KITTI 00 figures;
  // choosing them on the reference gives 356 pairs instead of 353).
  std::vector<std::size_t> ids;
  double path = 0.0;
  for (std::size_t i = 0; i < p.est.size(); ++i) {
    if (i > 0) path += (p.est[i].translation() - p.est[i - 1].translation()).norm();
    if (path >= delta_m) {
      ids.push_back(i);
      path = 0.0;
    }
  }
  std::vector<double> e;
  for (std::size_t k = 0; k + 1 < ids.size(); ++k) {
    const std::size_t i = ids[k], j = ids[k + 1];
    const Eigen::Isometry3d d_ref = p.ref[i].inverse() * p.ref[j];
    const Eigen::Isometry3d d_est = p.est[i].inverse() * p.est[j];
    e.push_back((d_ref.inverse() * d_est).translation().norm());
  }
  return e;
}

PositioningReport evaluate_positioning(const PosePairs& p, const Eigen::Isometry3d& T_ref_map,
                                       double threshold) {
  PositioningReport r;
  r.scans = p.ref.size();
  double sp = 0, sr = 0, sps = 0, srs = 0;
  // Per-axis sums: of t_err and its squares (m), of the rotation vector and its squares (deg).
  Eigen::Vector3d st = Eigen::Vector3d::Zero(), st2 = st, sv = st, sv2 = st;
  for (std::size_t i = 0; i < p.ref.size(); ++i) {
    const Eigen::Isometry3d E = p.ref[i].inverse() * T_ref_map * p.est[i];  // Eq. 2
    const double pe = E.translation().norm();                               // Eq. 3
    const double re = lie::deg(lie::rotation_angle(E.linear()));            // Eq. 4
    r.pos_err_m.push_back(pe);
    r.rot_err_deg.push_back(re);
    r.err_t.push_back(E.translation());
    const Eigen::Vector3d rotvec_deg = lie::deg(1.0) * lie::so3_log(E.linear());
    st += E.translation();
    st2 += E.translation().cwiseAbs2();
    sv += rotvec_deg;
    sv2 += rotvec_deg.cwiseAbs2();
    sp += pe * pe;
    sr += re * re;
    if (pe < threshold) {
      ++r.successful;
      sps += pe * pe;
      srs += re * re;
    }
  }
  const double n = std::max<std::size_t>(1, r.scans), ns = std::max<std::size_t>(1, r.successful);
  r.success_pct = 100.0 * r.successful / n;
  r.ate_pos_m = std::sqrt(sp / n);    // Eq. 6
  r.ate_rot_deg = std::sqrt(sr / n);  // Eq. 7
  r.ate_pos_success_m = std::sqrt(sps / ns);
  r.ate_rot_success_deg = std::sqrt(srs / ns);
  r.rms_pos_axes_m = (st2 / n).cwiseSqrt();
  r.mean_pos_axes_m = st / n;
  r.rms_rot_axes_deg = (sv2 / n).cwiseSqrt();
  r.mean_rot_axes_deg = sv / n;
  return r;
}

}  // namespace ndtkit::eval
