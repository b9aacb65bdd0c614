// SPDX-License-Identifier: BSD-3-Clause
// Hand-written: PCL's SACSegmentationFromNormals works on PCL clouds with unweighted points and
// has no notion of the voxel weights or of the seed's repeated extraction; the fits here are a
// few lines of Eigen each.
#include "ndtkit/eandt/primitives.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_set>

namespace ndtkit::eandt {
namespace {

struct Moments {
  double w = 0.0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
  void add(const Eigen::Vector3d& p, double wi) {
    w += wi;
    sum += wi * p;
    sq += wi * p * p.transpose();
  }
  Eigen::Vector3d mean() const { return sum / w; }
  Eigen::Matrix3d cov() const {
    const Eigen::Vector3d m = mean();
    return sq / w - m * m.transpose();
  }
};

Eigen::Vector3d canonical(Eigen::Vector3d n) {
  for (int i = 2; i >= 0; --i) {
    if (std::abs(n[i]) > 1e-9) return n[i] < 0.0 ? Eigen::Vector3d(-n) : n;
  }
  return n;
}

std::uint64_t raster_count(const std::vector<Eigen::Vector2d>& uv, double raster_m) {
  std::unordered_set<std::uint64_t> cells;
  cells.reserve(uv.size());
  const double inv = 1.0 / raster_m;
  for (const auto& p : uv) {
    const auto i = static_cast<std::int64_t>(std::floor(p.x() * inv));
    const auto j = static_cast<std::int64_t>(std::floor(p.y() * inv));
    cells.insert((static_cast<std::uint64_t>(i) << 32) ^ static_cast<std::uint32_t>(j));
  }
  return cells.size();
}

}  // namespace

std::vector<Eigen::Vector3d> voxel_normals(
    std::span<const std::uint64_t> keys, std::span<const Eigen::Vector3d> pos,
    std::span<const std::uint32_t> weight,
    const tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash>& index) {
  std::vector<Eigen::Vector3d> normals(keys.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const VoxelCoord c = unpack_voxel(keys[i]);
    Moments m;
    int occupied = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = index.find(pack_voxel(c + VoxelCoord(dx, dy, dz)));
          if (it == index.end()) continue;
          m.add(pos[it->second], weight[it->second]);
          ++occupied;
        }
    if (occupied < 3) continue;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m.cov());
    normals[i] = es.eigenvectors().col(0);
  }
  return normals;
}

void PlaneParams::update_derived() {
  cos_alpha = std::cos(alpha);
  // |w a + (1 - w) d| < t with d in [0, t): a < (t - (1 - w) d) / w, which lies in (t, t / w].
  cos_outer = std::cos(std::min(std::numbers::pi / 2, distance_m / std::max(alpha, 1e-9)));
  cos_inner = std::cos(std::min(std::numbers::pi / 2, distance_m));
}

bool is_plane_inlier(const Plane& plane, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                     const PlaneParams& params) {
  const double de = plane.distance(p);
  if (de >= params.distance_m) return false;
  if (n.isZero()) return true;  // no normal: the Euclidean test alone
  const double c = std::abs(n.dot(plane.normal));
  if (params.reading == AlphaReading::max_angle) return c > params.cos_alpha;
  // PCL SACMODEL_NORMAL_PLANE: |w * angle + (1 - w) * euclidean| < threshold.
  if (c <= params.cos_outer) return false;
  if (c >= params.cos_inner && params.alpha <= 1.0) return true;
  const double da = std::acos(std::min(1.0, c));
  return std::abs(params.alpha * da + (1.0 - params.alpha) * de) < params.distance_m;
}

Plane fit_plane(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> weight,
                std::span<const std::uint32_t> subset) {
  Moments m;
  for (const std::uint32_t i : subset) m.add(pos[i], weight.empty() ? 1.0 : weight[i]);
  Plane pl;
  if (m.w <= 0.0) return pl;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m.cov());
  pl.normal = canonical(es.eigenvectors().col(0));
  pl.d = -pl.normal.dot(m.mean());
  return pl;
}

std::vector<PlaneFit> extract_planes(const InstancePoints& inst,
                                     std::span<const std::uint32_t> subset,
                                     const PlaneParams& params, std::mt19937_64& rng,
                                     std::vector<std::uint32_t>* rest) {
  std::vector<PlaneFit> planes;
  std::vector<std::uint32_t> remaining(subset.begin(), subset.end());
  const auto weight_of = [&](const std::vector<std::uint32_t>& s) {
    std::uint64_t w = 0;
    for (const auto i : s) w += inst.weight[i];
    return w;
  };
  std::uint64_t remaining_w = weight_of(remaining);
  while (remaining.size() >= std::max<std::size_t>(3, params.min_elements) &&
         remaining_w >= params.min_points) {
    std::uniform_int_distribution<std::size_t> pick(0, remaining.size() - 1);
    // Hypotheses are scored on a fixed random sample of what remains (all of it when small);
    // only the winner is scored on everything.
    std::vector<std::uint32_t> sample;
    if (remaining.size() <= params.score_sample) {
      sample = remaining;
    } else {
      sample.reserve(params.score_sample);
      for (std::size_t k = 0; k < params.score_sample; ++k) sample.push_back(remaining[pick(rng)]);
    }
    const std::uint64_t sample_w = weight_of(sample);
    Plane best;
    std::uint64_t best_w = 0;
    int needed = params.iterations;
    for (int it = 0; it < needed && it < params.iterations; ++it) {
      const Eigen::Vector3d& a = inst.pos[remaining[pick(rng)]];
      const Eigen::Vector3d& b = inst.pos[remaining[pick(rng)]];
      const Eigen::Vector3d& c = inst.pos[remaining[pick(rng)]];
      const Eigen::Vector3d n = (b - a).cross(c - a);
      if (n.norm() < 1e-9) continue;
      Plane h;
      h.normal = n.normalized();
      h.d = -h.normal.dot(a);
      std::uint64_t w = 0;
      for (const auto i : sample) {
        if (is_plane_inlier(h, inst.pos[i], inst.normal[i], params)) w += inst.weight[i];
      }
      if (w > best_w) {
        best_w = w;
        best = h;
        // Adaptive stop: iterations for 99 % confidence at this inlier share (3-point samples).
        const double share = static_cast<double>(w) / static_cast<double>(sample_w);
        const double p_good = share * share * share;
        needed = p_good >= 1.0 ? 1
                               : static_cast<int>(std::ceil(
                                     std::log(0.01) / std::log(std::max(1e-12, 1.0 - p_good))));
      }
    }
    if (best_w == 0) break;
    best_w = 0;
    for (const auto i : remaining) {
      if (is_plane_inlier(best, inst.pos[i], inst.normal[i], params)) best_w += inst.weight[i];
    }
    if (best_w < params.min_points) break;
    // Least-squares refinement on the inliers, then the final inlier set.
    std::vector<std::uint32_t> in;
    for (const auto i : remaining) {
      if (is_plane_inlier(best, inst.pos[i], inst.normal[i], params)) in.push_back(i);
    }
    Plane refined = fit_plane(inst.pos, inst.weight, in);
    std::vector<std::uint32_t> in2, out2;
    for (const auto i : remaining) {
      (is_plane_inlier(refined, inst.pos[i], inst.normal[i], params) ? in2 : out2).push_back(i);
    }
    if (weight_of(in2) < params.min_points || in2.size() < params.min_elements) {
      // The refinement lost the support: keep the hypothesis.
      refined = best;
      refined.normal = canonical(best.normal);
      if (refined.normal.dot(best.normal) < 0.0) refined.d = -best.d;
      in2.clear();
      out2.clear();
      for (const auto i : remaining) {
        (is_plane_inlier(refined, inst.pos[i], inst.normal[i], params) ? in2 : out2).push_back(i);
      }
    }
    if (in2.size() < params.min_elements) break;
    PlaneFit f;
    f.plane = refined;
    f.weight = weight_of(in2);
    f.members = std::move(in2);
    remaining = std::move(out2);
    remaining_w -= std::min(remaining_w, f.weight);
    planes.push_back(std::move(f));
  }
  if (rest) *rest = std::move(remaining);
  return planes;
}

bool fit_cylinder(std::span<const map::CellStats> voxels, CylinderModel& out) {
  if (voxels.size() < 3) return false;
  // Total second moments of the points (within-voxel scatter included).
  double n = 0.0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
  for (const auto& v : voxels) {
    n += v.count;
    sum += v.count * v.mean;
    sq += v.scatter + v.count * v.mean * v.mean.transpose();
  }
  const Eigen::Vector3d centre = sum / n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(sq / n - centre * centre.transpose());
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(2) > 2.0 * ev(1))) return false;  // not elongated
  Eigen::Vector3d axis = es.eigenvectors().col(2);
  if (axis.z() < 0.0) axis = -axis;
  const Eigen::Vector3d u = es.eigenvectors().col(1);
  const Eigen::Vector3d v = axis.cross(u);
  Eigen::Matrix<double, 3, 2> P;  // projection onto the plane orthogonal to the axis
  P.col(0) = u;
  P.col(1) = v;
  // Kasa fit on voxel moments: a point on the circle satisfies |q|^2 + D qx + E qy + F = 0, and so
  // does the mean over a voxel's points with |q|^2 replaced by its mean |mu|^2 + tr(C_2d). Exact
  // for noise-free points however coarse the voxels (no inward bias of averaged arcs).
  std::vector<Eigen::Vector2d> mu(voxels.size());
  std::vector<double> tr(voxels.size()), w(voxels.size());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    mu[i] = P.transpose() * (voxels[i].mean - centre);
    const Eigen::Matrix3d C = voxels[i].scatter / std::max(1u, voxels[i].count);
    tr[i] = (P.transpose() * C * P).trace();
    w[i] = voxels[i].count;
    const Eigen::Vector3d row(mu[i].x(), mu[i].y(), 1.0);
    A += w[i] * row * row.transpose();
    rhs -= w[i] * row * (mu[i].squaredNorm() + tr[i]);
  }
  const Eigen::Vector3d s = A.ldlt().solve(rhs);
  if (!s.allFinite()) return false;
  Eigen::Vector2d c(-0.5 * s(0), -0.5 * s(1));
  const double r2 = c.squaredNorm() - s(2);
  if (!(r2 > 0.0)) return false;
  double r = std::sqrt(r2);
  // Gauss-Newton on sum w (sqrt(|mu - c|^2 + tr) - r)^2 over (cx, cy, r): the geometric error of
  // the voxel's RMS radius.
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < mu.size(); ++i) {
      const Eigen::Vector2d d = mu[i] - c;
      const double rho = std::sqrt(d.squaredNorm() + tr[i]);
      if (rho < 1e-9) continue;
      const Eigen::Vector3d J(-d.x() / rho, -d.y() / rho, -1.0);
      JtJ += w[i] * J * J.transpose();
      Jtr += w[i] * J * (rho - r);
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) return false;
    c += step.head<2>();
    r += step(2);
    if (step.norm() < 1e-7) break;
  }
  if (!(r > 0.0) || !std::isfinite(r)) return false;
  double ss = 0.0;
  for (std::size_t i = 0; i < mu.size(); ++i) {
    const double e = std::sqrt((mu[i] - c).squaredNorm() + tr[i]) - r;
    ss += w[i] * e * e;
  }
  out.axis = axis;
  out.point = centre + P * c;
  out.radius = r;
  out.rms_m = std::sqrt(ss / n);
  return true;
}

double plane_area(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> subset,
                  const Plane& plane, double raster_m) {
  const Eigen::Vector3d n = plane.normal;
  const Eigen::Vector3d a =
      (std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX())
          .cross(n)
          .normalized();
  const Eigen::Vector3d b = n.cross(a);
  std::vector<Eigen::Vector2d> uv;
  uv.reserve(subset.size());
  for (const auto i : subset) uv.emplace_back(pos[i].dot(a), pos[i].dot(b));
  return static_cast<double>(raster_count(uv, raster_m)) * raster_m * raster_m;
}

double cylinder_area(std::span<const Eigen::Vector3d> pos, std::span<const std::uint32_t> subset,
                     const CylinderModel& cyl, double raster_m) {
  const Eigen::Vector3d& ax = cyl.axis;
  const Eigen::Vector3d u =
      (std::abs(ax.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX())
          .cross(ax)
          .normalized();
  const Eigen::Vector3d v = ax.cross(u);
  std::vector<Eigen::Vector2d> uv;
  uv.reserve(subset.size());
  for (const auto i : subset) {
    const Eigen::Vector3d q = pos[i] - cyl.point;
    const double phi = std::atan2(q.dot(v), q.dot(u)) + std::numbers::pi;
    uv.emplace_back(phi * cyl.radius, q.dot(ax));
  }
  return static_cast<double>(raster_count(uv, raster_m)) * raster_m * raster_m;
}

}  // namespace ndtkit::eandt
