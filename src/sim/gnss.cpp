// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/gnss.hpp"

#include <cmath>
#include <random>

namespace ndtkit::sim {

std::vector<GnssFix> simulate_gnss(GnssKind kind, const GnssSpec& g, double duration_s,
                                   const std::function<Eigen::Vector3d(double)>& truth,
                                   const std::function<bool(double)>& denied, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const bool online = kind == GnssKind::online;
  const double rate = online ? g.online_rate_hz : g.ppk_rate_hz;
  const double sigma = online ? g.online_sigma_m : g.ppk_sigma_m;
  const double walk = online ? g.online_bias_walk_m_per_sqrt_s : g.ppk_bias_walk_m_per_sqrt_s;
  const double dt = 1.0 / rate;
  Eigen::Vector3d bias = Eigen::Vector3d::Zero(), jump = Eigen::Vector3d::Zero();
  double jump_until = -1.0, outage_until = -1.0;
  std::vector<GnssFix> out;
  for (int k = 0; k * dt < duration_s; ++k) {
    const double t = k * dt;
    for (int a = 0; a < 3; ++a) bias[a] += walk * std::sqrt(dt) * n01(rng) * (a == 2 ? 1.5 : 1.0);
    Eigen::Vector3d white(n01(rng), n01(rng), 1.5 * n01(rng));
    if (online) {
      if (t >= jump_until && u01(rng) < g.online_jump_rate_per_s * dt) {
        const double ang = 2.0 * M_PI * u01(rng);
        jump = g.online_jump_m * Eigen::Vector3d(std::cos(ang), std::sin(ang), 0.3 * n01(rng));
        jump_until = t + g.online_jump_duration_s;
      }
      if (t >= outage_until && u01(rng) < g.online_outage_rate_per_s * dt) {
        outage_until = t + g.online_outage_duration_s;
      }
    }
    if (denied(t) || t < outage_until) continue;
    const Eigen::Vector3d j = t < jump_until ? jump : Eigen::Vector3d::Zero();
    out.push_back({t, truth(t) + bias + sigma * white + j, sigma});
  }
  return out;
}

std::vector<ImuSample> simulate_imu(const ImuSpec& spec, double duration_s,
                                    const std::function<Eigen::Isometry3d(double)>& T_world_imu,
                                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double dt = 1.0 / spec.rate_hz, h = 1e-3;
  const Eigen::Vector3d g_world(0.0, 0.0, -9.80665);
  Eigen::Vector3d ba = Eigen::Vector3d::Zero(), bg = Eigen::Vector3d::Zero();
  std::vector<ImuSample> out;
  for (int k = 0; k * dt < duration_s; ++k) {
    const double t = k * dt;
    // The trajectory starts at t = 0: the first sample's differences are centred at h instead.
    const double tc = std::max(t, h);
    const Eigen::Isometry3d Tm = T_world_imu(tc - h), T0 = T_world_imu(tc),
                            Tp = T_world_imu(tc + h);
    // Central differences of the analytic trajectory: a = (p+ - 2 p0 + p-) / h^2 and
    // omega = vee(R0^T (R+ - R-) / 2h), both expressed in the sensor frame.
    const Eigen::Vector3d a_world =
        (Tp.translation() - 2.0 * T0.translation() + Tm.translation()) / (h * h);
    const Eigen::Matrix3d dR = T0.linear().transpose() * (Tp.linear() - Tm.linear()) / (2.0 * h);
    const Eigen::Vector3d omega(0.5 * (dR(2, 1) - dR(1, 2)), 0.5 * (dR(0, 2) - dR(2, 0)),
                                0.5 * (dR(1, 0) - dR(0, 1)));
    for (int a = 0; a < 3; ++a) {
      ba[a] += spec.accel_bias_walk * std::sqrt(dt) * n01(rng);
      bg[a] += spec.gyro_bias_walk * std::sqrt(dt) * n01(rng);
    }
    ImuSample s;
    s.t = t;
    s.accel = T0.linear().transpose() * (a_world - g_world) + ba +
              spec.accel_sigma * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    s.gyro = omega + bg + spec.gyro_sigma * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    out.push_back(s);
  }
  return out;
}

}  // namespace ndtkit::sim
