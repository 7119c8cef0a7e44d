#pragma once
/// Unit-quaternion and SO(3) helpers shared by the model, the OCP and the simulator.
///
/// Conventions: a rotation perturbation is applied on the right, `q (+) delta = q * Exp(delta)`,
/// with `delta` in the body frame; `Exp` is the paper's closed-form quaternion exponential (after
/// (4b)), i.e. the rotation by the angle |delta| about delta/|delta|.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace caravan {

/// A 3-vector: a position [m], velocity [m/s], force [N], ...; the frame is in the name (_W world, _B body).
using Vec3 = Eigen::Vector3d;
/// A 4-vector: quaternion coefficients in the order (w, x, y, z) (QuatToWxyz).
using Vec4 = Eigen::Vector4d;
/// A 3 x 3 matrix: a rotation R_WB (body to world) or an inertia [kg m^2].
using Mat3 = Eigen::Matrix3d;
/// A quaternion; unit for orientations, q_WB rotating body-frame vectors into the world frame.
using Quat = Eigen::Quaterniond;

/// Cross-product matrix: Skew(a) * b == a.cross(b).
inline Mat3 Skew(const Vec3& a) {
  Mat3 s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

/// The paper's exponential (after (4b)): cos(|v|/2) + v/|v| sin(|v|/2); 1 for v = 0.
inline Quat QuatExp(const Vec3& v) {
  const double theta = v.norm();
  if (theta < 1e-8) {
    // Second-order Taylor expansion: exact to machine precision below this angle.
    const Vec3 half = 0.5 * v;
    return Quat(1.0 - 0.125 * theta * theta, half.x(), half.y(), half.z()).normalized();
  }
  const double s = std::sin(0.5 * theta) / theta;
  return Quat(std::cos(0.5 * theta), s * v.x(), s * v.y(), s * v.z());
}

/// Inverse of QuatExp on the hemisphere w >= 0 (q and -q give the same rotation vector).
inline Vec3 QuatLog(const Quat& q_in) {
  Quat q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Vec3 u = q.vec();
  const double s = u.norm();
  if (s < 1e-12) return 2.0 * u;
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * u;
}

/// Right Jacobian of SO(3): Exp(phi + d) ~= Exp(phi) * Exp(Jr(phi) d).
inline Mat3 RightJacobianSo3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 k = Skew(phi);
  if (theta2 < 1e-10) return Mat3::Identity() - 0.5 * k + (1.0 / 6.0) * k * k;
  const double theta = std::sqrt(theta2);
  return Mat3::Identity() - (1.0 - std::cos(theta)) / theta2 * k +
         (theta - std::sin(theta)) / (theta2 * theta) * k * k;
}

/// Inverse of the right Jacobian: Log(Exp(phi) * Exp(d)) ~= phi + JrInv(phi) d.
inline Mat3 InverseRightJacobianSo3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 k = Skew(phi);
  if (theta2 < 1e-10) return Mat3::Identity() + 0.5 * k + (1.0 / 12.0) * k * k;
  const double theta = std::sqrt(theta2);
  const double c = 1.0 / theta2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  return Mat3::Identity() + 0.5 * k + c * k * k;
}

/// Rotation-vector difference of two orientations: Log(a^-1 * b), so that b = a * Exp(result).
inline Vec3 BoxMinus(const Quat& b, const Quat& a) { return QuatLog(a.conjugate() * b); }

/// Coefficients in the order the state vector and the logs use: (w, x, y, z).
inline Vec4 QuatToWxyz(const Quat& q) { return Vec4(q.w(), q.x(), q.y(), q.z()); }
/// The quaternion with coefficients c = (w, x, y, z); not normalized.
inline Quat WxyzToQuat(const Eigen::Ref<const Vec4>& c) { return Quat(c[0], c[1], c[2], c[3]); }

/// d(q * Exp(delta))/d delta at delta = 0, as a 4x3 matrix over the (w, x, y, z) coefficients.
inline Eigen::Matrix<double, 4, 3> QuatRightPerturbationJacobian(const Quat& q) {
  // q * [0, d/2] = 0.5 * [-v.d ; w d + v x d]
  Eigen::Matrix<double, 4, 3> j;
  j.row(0) = -0.5 * q.vec().transpose();
  j.bottomRows<3>() = 0.5 * (q.w() * Mat3::Identity() + Skew(q.vec()));
  return j;
}

/// Yaw angle (rotation about world z) of an orientation, in (-pi, pi].
inline double Yaw(const Quat& q) {
  const Mat3 r = q.toRotationMatrix();
  return std::atan2(r(1, 0), r(0, 0));
}

}  // namespace caravan
