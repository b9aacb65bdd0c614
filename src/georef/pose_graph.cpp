// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/georef/pose_graph.hpp"

#include <ceres/ceres.h>

#include <chrono>
#include <memory>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/threads.hpp"

namespace ndtkit::georef {
namespace {

/// Relative-pose residual (the formulation of Ceres' pose_graph_3d example):
/// e_t = R_a^T (p_b - p_a) - t_ab, e_r = 2 vec(q_ab^-1 q_a^-1 q_b), whitened by sqrt(information).
struct RelativeCost {
  Eigen::Vector3d t_ab;
  Eigen::Quaterniond q_ab;
  Matrix6d sqrt_info;

  template <typename T>
  bool operator()(const T* pa, const T* qa, const T* pb, const T* qb, T* res) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_a(pa), p_b(pb);
    const Eigen::Map<const Eigen::Quaternion<T>> q_a(qa), q_b(qb);
    const Eigen::Quaternion<T> q_a_inv = q_a.conjugate();
    const Eigen::Quaternion<T> q_rel = q_a_inv * q_b;
    const Eigen::Matrix<T, 3, 1> t_rel = q_a_inv * (p_b - p_a);
    const Eigen::Quaternion<T> dq = q_ab.template cast<T>().conjugate() * q_rel;
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = t_rel - t_ab.template cast<T>();
    e.template tail<3>() = T(2.0) * dq.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(res);
    r = sqrt_info.template cast<T>() * e;
    return true;
  }
};

/// Whitened rotation residual 2 vec(q_ref^-1 q) / sigma, the small angle from q_ref to q (the
/// rotation half of RelativeCost).
template <typename T>
void rotation_residual(const Eigen::Quaterniond& q_ref, const Eigen::Quaternion<T>& q,
                       double inv_sigma, T* res) {
  const Eigen::Quaternion<T> dq = q_ref.template cast<T>().conjugate() * q;
  for (int i = 0; i < 3; ++i) res[i] = T(2.0) * dq.vec()[i] * T(inv_sigma);
}

/// A relative rotation alone: q = q_a^-1 q_b against q_ab.
struct RotationCost {
  Eigen::Quaterniond q_ab;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* qa, const T* qb, T* res) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_a(qa), q_b(qb);
    rotation_residual(q_ab, Eigen::Quaternion<T>(q_a.conjugate() * q_b), inv_sigma, res);
    return true;
  }
};

/// A node's attitude against q_prior.
struct AttitudeCost {
  Eigen::Quaterniond q_prior;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* q, T* res) const {
    rotation_residual(q_prior, Eigen::Quaternion<T>(Eigen::Map<const Eigen::Quaternion<T>>(q)),
                      inv_sigma, res);
    return true;
  }
};

struct PositionCost {
  Eigen::Vector3d z;
  double inv_sigma, inv_sigma_up;
  template <typename T>
  bool operator()(const T* p, T* res) const {
    for (int i = 0; i < 3; ++i) res[i] = (p[i] - T(z[i])) * T(i == 2 ? inv_sigma_up : inv_sigma);
    return true;
  }
};

Matrix6d sqrt_information(const Matrix6d& info) {
  const Eigen::LLT<Matrix6d> llt(0.5 * (info + info.transpose()));
  if (llt.info() != Eigen::Success)
    throw InvalidArgument("pose graph: an edge's information is not positive definite");
  return llt.matrixU();  // U^T U = info, so |U e|^2 = e^T info e
}

}  // namespace

void PoseGraphConfig::validate() const {
  if (!(gnss_huber_sigmas > 0.0)) throw ConfigError("georef.gnss_huber_sigmas must be > 0");
  if (!(loop_cauchy > 0.0)) throw ConfigError("georef.loop_cauchy must be > 0");
  if (max_iterations < 1) throw ConfigError("georef.graph_max_iterations must be >= 1");
  if (!valid_thread_count(num_threads)) {
    throw ConfigError("georef.num_threads must be in [1, " + std::to_string(kMaxThreads) + "]");
  }
}

PoseGraphResult optimize_pose_graph(const std::vector<Eigen::Isometry3d>& initial,
                                    const std::vector<RelativeEdge>& edges,
                                    const std::vector<PositionPrior>& priors,
                                    const PoseGraphConfig& config,
                                    const std::vector<RotationEdge>& rotations,
                                    const std::vector<AttitudePrior>& attitudes) {
  config.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = initial.size();
  std::vector<Eigen::Vector3d> p(n);
  std::vector<Eigen::Quaterniond> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = initial[i].translation();
    q[i] = Eigen::Quaterniond(initial[i].linear()).normalized();
  }
  ceres::Problem::Options popt;
  popt.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(popt);
  ceres::EigenQuaternionManifold quat_manifold;
  for (std::size_t i = 0; i < n; ++i) {
    problem.AddParameterBlock(p[i].data(), 3);
    problem.AddParameterBlock(q[i].coeffs().data(), 4, &quat_manifold);
  }
  for (const RelativeEdge& e : edges) {
    if (e.from >= n || e.to >= n)
      throw InvalidArgument("pose graph: an edge names a node that does not exist");
    auto* cost = new ceres::AutoDiffCostFunction<RelativeCost, 6, 3, 4, 3, 4>(new RelativeCost{
        e.T_from_to.translation(), Eigen::Quaterniond(e.T_from_to.linear()).normalized(),
        sqrt_information(e.information)});
    ceres::LossFunction* loss = e.robust ? new ceres::CauchyLoss(config.loop_cauchy) : nullptr;
    problem.AddResidualBlock(cost, loss, p[e.from].data(), q[e.from].coeffs().data(),
                             p[e.to].data(), q[e.to].coeffs().data());
  }
  for (const RotationEdge& e : rotations) {
    if (e.from >= n || e.to >= n)
      throw InvalidArgument("pose graph: a rotation edge names a node that does not exist");
    if (!(e.sigma_rad > 0.0))
      throw InvalidArgument("pose graph: a rotation edge's sigma must be > 0");
    auto* cost = new ceres::AutoDiffCostFunction<RotationCost, 3, 4, 4>(
        new RotationCost{Eigen::Quaterniond(e.R_from_to).normalized(), 1.0 / e.sigma_rad});
    problem.AddResidualBlock(cost, nullptr, q[e.from].coeffs().data(), q[e.to].coeffs().data());
  }
  for (const AttitudePrior& a : attitudes) {
    if (a.node >= n)
      throw InvalidArgument("pose graph: an attitude prior names a node that does not exist");
    if (!(a.sigma_rad > 0.0))
      throw InvalidArgument("pose graph: an attitude prior's sigma must be > 0");
    auto* cost = new ceres::AutoDiffCostFunction<AttitudeCost, 3, 4>(
        new AttitudeCost{Eigen::Quaterniond(a.R_world_node).normalized(), 1.0 / a.sigma_rad});
    problem.AddResidualBlock(cost, nullptr, q[a.node].coeffs().data());
  }
  for (const PositionPrior& pr : priors) {
    if (pr.node >= n) throw InvalidArgument("pose graph: a prior names a node that does not exist");
    if (!(pr.sigma_m > 0.0) || !(pr.sigma_up_m >= 0.0)) {
      throw InvalidArgument("pose graph: a prior's sigma must be > 0");
    }
    const double up = pr.sigma_up_m > 0.0 ? pr.sigma_up_m : pr.sigma_m;
    auto* cost = new ceres::AutoDiffCostFunction<PositionCost, 3, 3>(
        new PositionCost{pr.position, 1.0 / pr.sigma_m, 1.0 / up});
    problem.AddResidualBlock(cost, new ceres::HuberLoss(config.gnss_huber_sigmas),
                             p[pr.node].data());
  }
  if (priors.empty() && n > 0) {
    problem.SetParameterBlockConstant(p[0].data());
    problem.SetParameterBlockConstant(q[0].coeffs().data());
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  opt.max_num_iterations = config.max_iterations;
  opt.num_threads = config.num_threads;
  opt.logging_type = ceres::SILENT;
  opt.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);

  PoseGraphResult r;
  r.poses.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.poses[i] = Eigen::Isometry3d::Identity();
    r.poses[i].linear() = q[i].normalized().toRotationMatrix();
    r.poses[i].translation() = p[i];
  }
  r.initial_cost = summary.initial_cost;
  r.final_cost = summary.final_cost;
  r.iterations = static_cast<int>(summary.iterations.size());
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace ndtkit::georef
