// Closed-form kinematics of the 3-joint Unitree leg (leg_kinematics.hpp).
#include "caravan/model/leg_kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace caravan {

LegGeometry LegOf(const RobotDescription& robot, int foot) {
  LegGeometry leg;
  leg.hip_offset = robot.hip_offset;
  leg.thigh_length = robot.thigh_length;
  leg.calf_length = robot.calf_length;
  leg.side = (foot == static_cast<int>(Foot::kLF) || foot == static_cast<int>(Foot::kLH)) ? 1.0 : -1.0;
  return leg;
}

Vec3 LegForward(const LegGeometry& leg, const Vec3& q) {
  const double l1 = leg.thigh_length, l2 = leg.calf_length;
  const double x = -l1 * std::sin(q(1)) - l2 * std::sin(q(1) + q(2));
  const double y = leg.side * leg.hip_offset;
  const double z = -l1 * std::cos(q(1)) - l2 * std::cos(q(1) + q(2));
  const double c = std::cos(q(0)), s = std::sin(q(0));
  return Vec3(x, c * y - s * z, s * y + c * z);  // Rx(q1) [x, s d, z]
}

Mat3 LegJacobian(const LegGeometry& leg, const Vec3& q) {
  const double l1 = leg.thigh_length, l2 = leg.calf_length;
  const double s2 = std::sin(q(1)), c2 = std::cos(q(1));
  const double s23 = std::sin(q(1) + q(2)), c23 = std::cos(q(1) + q(2));
  const double y = leg.side * leg.hip_offset;
  const double z = -l1 * c2 - l2 * c23;
  const double c = std::cos(q(0)), s = std::sin(q(0));
  // d[x, z]/d(q2, q3) in the abducted plane, then rotated by Rx(q1).
  const double dx2 = -l1 * c2 - l2 * c23, dx3 = -l2 * c23;
  const double dz2 = l1 * s2 + l2 * s23, dz3 = l2 * s23;
  Mat3 J;
  J << 0.0, dx2, dx3,                     //
      -s * y - c * z, -s * dz2, -s * dz3,  //
      c * y - s * z, c * dz2, c * dz3;
  return J;
}

const char* ToString(LegIkStatus status) {
  switch (status) {
    case LegIkStatus::kOk: return "ok";
    case LegIkStatus::kTooFar: return "too far";
    case LegIkStatus::kTooClose: return "too close";
    case LegIkStatus::kNonFinite: return "non-finite";
  }
  return "?";
}

LegIkStatus LegInverse(const LegGeometry& leg, const Vec3& p_H, Vec3* q) {
  if (!p_H.allFinite()) return LegIkStatus::kNonFinite;
  const double l1 = leg.thigh_length, l2 = leg.calf_length;
  const double d = leg.hip_offset;
  // Lateral plane: (py, pz) = Rx(q1) (s d, z) with z < 0, so |(py, pz)|^2 = d^2 + z^2.
  const double r2 = p_H.y() * p_H.y() + p_H.z() * p_H.z() - d * d;
  if (r2 <= 0.0) return LegIkStatus::kTooClose;
  const double z = -std::sqrt(r2);
  const double q1 = std::atan2(p_H.z(), p_H.y()) - std::atan2(z, leg.side * d);
  // Sagittal plane: law of cosines for the knee, bent backwards.
  const double x = p_H.x();
  const double L2 = x * x + z * z;
  const double cos3 = (L2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  if (cos3 > 1.0) return LegIkStatus::kTooFar;
  if (cos3 < -1.0 || L2 <= 0.0) return LegIkStatus::kTooClose;
  const double q3 = -std::acos(cos3);
  const double q2 = std::atan2(-x, -z) - std::atan2(l2 * std::sin(q3), l1 + l2 * std::cos(q3));
  // Wrap q1 into (-pi, pi].
  *q = Vec3(std::remainder(q1, 2.0 * M_PI), q2, q3);
  return LegIkStatus::kOk;
}

Vec3 LegTorques(const LegGeometry& leg, const Vec3& q, const Vec3& f_B) {
  return -LegJacobian(leg, q).transpose() * f_B;  // tau = -J' f
}

LegIkStatus StanceLegTorques(const RobotDescription& robot, int foot, const Mat3& R_WB, const Vec3& r_W,
                             const Vec3& f_W, Vec3* tau) {
  const LegGeometry leg = LegOf(robot, foot);
  Vec3 q;
  const LegIkStatus status =
      LegInverse(leg, R_WB.transpose() * r_W - robot.hip_B[static_cast<size_t>(foot)], &q);
  if (status == LegIkStatus::kOk) *tau = LegTorques(leg, q, R_WB.transpose() * f_W);
  return status;
}

Mat3 LegTorquesJacobian(const LegGeometry& leg, const Vec3& q, const Vec3& f_B) {
  // phi(q) = f . p(q) = f_x x + B z + A y0 with A = f_y c1 + f_z s1, B = -f_y s1 + f_z c1 (dA = B, dB = -A).
  const double l1 = leg.thigh_length, l2 = leg.calf_length;
  const double s2 = std::sin(q(1)), c2 = std::cos(q(1));
  const double s23 = std::sin(q(1) + q(2)), c23 = std::cos(q(1) + q(2));
  const double c1 = std::cos(q(0)), s1 = std::sin(q(0));
  const double y0 = leg.side * leg.hip_offset;
  const double z = -l1 * c2 - l2 * c23;
  const double A = f_B.y() * c1 + f_B.z() * s1, B = -f_B.y() * s1 + f_B.z() * c1;
  const double z2 = l1 * s2 + l2 * s23, z3 = l2 * s23;
  const double x22 = l1 * s2 + l2 * s23, x23 = l2 * s23;  // x33 = x23
  const double z22 = l1 * c2 + l2 * c23, z23 = l2 * c23;  // z33 = z23
  Mat3 H;
  H(0, 0) = -B * z - A * y0;
  H(0, 1) = H(1, 0) = -A * z2;
  H(0, 2) = H(2, 0) = -A * z3;
  H(1, 1) = f_B.x() * x22 + B * z22;
  H(1, 2) = H(2, 1) = f_B.x() * x23 + B * z23;
  H(2, 2) = f_B.x() * x23 + B * z23;
  return -H;
}

}  // namespace caravan
