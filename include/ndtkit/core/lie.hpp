// SPDX-License-Identifier: BSD-3-Clause
// SO(3) and SE(3) exponential and logarithm maps with their Jacobians (Sophus and manif are not
// packaged on Debian 12, so this small header is written by hand). Conventions:
//   - so(3) vector phi (rad), se(3) vector xi = (rho, phi): translation part first.
//   - Exp(xi) = [Exp(phi), Jl(phi) rho; 0 1];  right Jacobian Jr(phi) = Jl(-phi).
//   - Small-angle branches use Taylor series so every function is smooth through phi = 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace ndtkit::lie {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline constexpr double kSmallAngle = 1e-6;

/// Skew-symmetric matrix: hat(a) b = a x b.
inline Mat3 hat(const Vec3& a) {
  Mat3 m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

inline Vec3 vee(const Mat3& m) { return {m(2, 1), m(0, 2), m(1, 0)}; }

/// Rodrigues' formula.
inline Mat3 so3_exp(const Vec3& phi) {
  const double th2 = phi.squaredNorm();
  const Mat3 K = hat(phi);
  double a, b;  // sin(th)/th, (1-cos(th))/th^2
  if (th2 < kSmallAngle * kSmallAngle) {
    a = 1.0 - th2 / 6.0;
    b = 0.5 - th2 / 24.0;
  } else {
    const double th = std::sqrt(th2);
    a = std::sin(th) / th;
    b = (1.0 - std::cos(th)) / th2;
  }
  return Mat3::Identity() + a * K + b * K * K;
}

/// Inverse of so3_exp for rotation angles in [0, pi]; stable near 0 and near pi.
inline Vec3 so3_log(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);  // Eigen handles the angle-near-pi case via the quaternion
  const double th = aa.angle();
  if (th < kSmallAngle) {
    return 0.5 * vee(R - R.transpose());  // first order; exact to O(th^3)
  }
  return aa.axis() * th;
}

/// Left Jacobian of SO(3): Exp(phi + d) ~= Exp(Jl(phi) d) Exp(phi).
inline Mat3 so3_left_jacobian(const Vec3& phi) {
  const double th2 = phi.squaredNorm();
  const Mat3 K = hat(phi);
  double b, c;  // (1-cos)/th^2, (th - sin)/th^3
  if (th2 < kSmallAngle * kSmallAngle) {
    b = 0.5 - th2 / 24.0;
    c = 1.0 / 6.0 - th2 / 120.0;
  } else {
    const double th = std::sqrt(th2);
    b = (1.0 - std::cos(th)) / th2;
    c = (th - std::sin(th)) / (th2 * th);
  }
  return Mat3::Identity() + b * K + c * K * K;
}

/// Right Jacobian of SO(3): Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d).
inline Mat3 so3_right_jacobian(const Vec3& phi) { return so3_left_jacobian(-phi); }

inline Mat3 so3_left_jacobian_inverse(const Vec3& phi) {
  const double th2 = phi.squaredNorm();
  const Mat3 K = hat(phi);
  double c;  // 1/th^2 - (1+cos)/(2 th sin)
  if (th2 < kSmallAngle * kSmallAngle) {
    c = 1.0 / 12.0 + th2 / 720.0;
  } else {
    const double th = std::sqrt(th2);
    c = 1.0 / th2 - (1.0 + std::cos(th)) / (2.0 * th * std::sin(th));
  }
  return Mat3::Identity() - 0.5 * K + c * K * K;
}

inline Eigen::Isometry3d se3_exp(const Vec6& xi) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Vec3 phi = xi.tail<3>();
  T.linear() = so3_exp(phi);
  T.translation() = so3_left_jacobian(phi) * xi.head<3>();
  return T;
}

inline Vec6 se3_log(const Eigen::Isometry3d& T) {
  Vec6 xi;
  const Vec3 phi = so3_log(T.linear());
  xi.tail<3>() = phi;
  xi.head<3>() = so3_left_jacobian_inverse(phi) * T.translation();
  return xi;
}

/// Adjoint of T acting on (rho, phi): Exp(Ad_T xi) = T Exp(xi) T^-1.
inline Mat6 se3_adjoint(const Eigen::Isometry3d& T) {
  Mat6 A = Mat6::Zero();
  const Mat3 R = T.linear();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = hat(T.translation()) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

/// R = Rz(yaw) Ry(pitch) Rx(roll), angles in radians.
inline Mat3 rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

/// Pose from x y z (m) and roll pitch yaw (rad) with R = Rz(yaw) Ry(pitch) Rx(roll).
inline Eigen::Isometry3d pose_from_xyzrpy(double x, double y, double z, double roll, double pitch,
                                          double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_from_rpy(roll, pitch, yaw);
  T.translation() = Vec3(x, y, z);
  return T;
}

/// Rotation angle of R in radians, in [0, pi] (ROADVIEW D5.7 Eq. 4).
inline double rotation_angle(const Mat3& R) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  // acos loses precision near 0: use atan2 of |vee(R - R^T)|/2 and the cosine.
  const double s = 0.5 * vee(R - R.transpose()).norm();
  return std::atan2(s, c);
}

inline double deg(double rad) { return rad * 180.0 / std::numbers::pi; }
inline double rad(double deg) { return deg * std::numbers::pi / 180.0; }

}  // namespace ndtkit::lie
