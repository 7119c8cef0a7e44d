#pragma once
/// Kinematics of a Unitree-style 3-joint leg (not in the paper, which never sees joints; issue 10):
/// hip abduction q1 about the body x axis at the hip joint, then a lateral offset s*d along y
/// (s = +1 on the left legs, -1 on the right ones), hip flexion q2 and knee q3 about y, thigh and
/// calf along -z at zero angles (the URDF convention of Laikago, A1 and Aliengo). Positions are of the
/// foot relative to the hip joint, body axes. Closed form, no allocation.
#include <array>

#include "caravan/model/lie.hpp"
#include "caravan/model/team.hpp"

namespace caravan {

/// The joint kinds of a leg, in the order of q and of RobotDescription::leg_torque_limit.
inline constexpr std::array<const char*, 3> kLegJointKindNames = {"hip", "thigh", "calf"};

/// The leg's geometry: lengths [m] and its side.
struct LegGeometry {
  double hip_offset = 0.0;    ///< d: hip joint to thigh joint, along the body y axis [m]
  double thigh_length = 0.25; ///< l1: thigh joint to knee [m]
  double calf_length = 0.25;  ///< l2: knee to foot [m]
  double side = 1.0;          ///< s: +1 left (LF, LH), -1 right (RF, RH)
};

/// Robot `robot`'s leg `foot` (LF RF LH RH).
LegGeometry LegOf(const RobotDescription& robot, int foot);

/// Foot relative to the hip joint, body axes, at joint angles q = (q1, q2, q3) [rad]:
/// p = Rx(q1) [x, s d, z] with x = -l1 sin q2 - l2 sin(q2 + q3), z = -l1 cos q2 - l2 cos(q2 + q3).
Vec3 LegForward(const LegGeometry& leg, const Vec3& q);

/// dp/dq of LegForward (3 x 3; column j is the foot's velocity per unit rate of joint j).
Mat3 LegJacobian(const LegGeometry& leg, const Vec3& q);

/// Outcome of LegInverse (and StanceLegTorques): a status, never an exception.
enum class LegIkStatus {
  kOk,
  kTooFar,       ///< the foot is beyond l1 + l2 from the thigh joint's circle
  kTooClose,     ///< the foot is within |l1 - l2| of the thigh joint, or within d of the x axis
  kNonFinite,    ///< the target has a NaN or an infinity
};
/// "ok", "too far", "too close", "non-finite".
const char* ToString(LegIkStatus status);

/// The joint angles that put the foot at p_H (relative to the hip joint, body axes), on the branch
/// of the Unitree stance: foot below the thigh (z < 0 in the abducted plane) and the knee bent
/// backwards (q3 < 0). On a status other than kOk, q is left unchanged (never NaN).
LegIkStatus LegInverse(const LegGeometry& leg, const Vec3& p_H, Vec3* q);

/// The joint torques that hold a ground reaction force f_B (acting on the foot, body axes) in
/// statics: tau = -J(q)' f_B. Sign: tau is what the motors apply; virtual work tau . dq = -f_B . dp
/// (the motors do the work the foot does against the ground).
Vec3 LegTorques(const LegGeometry& leg, const Vec3& q, const Vec3& f_B);

/// The joint torques of robot `robot`'s leg `foot` when the foot, at r_W relative to the CoM (world),
/// takes the ground force f_W (world) with the trunk at rotation R_WB: q = IK(R' r_W - r_hip),
/// tau = -J(q)' R' f_W. On a status other than kOk, tau is left unchanged.
LegIkStatus StanceLegTorques(const RobotDescription& robot, int foot, const Mat3& R_WB, const Vec3& r_W,
                             const Vec3& f_W, Vec3* tau);

/// d tau / d q of LegTorques at a fixed f_B (3 x 3, symmetric: minus the Hessian of f_B . p(q)).
Mat3 LegTorquesJacobian(const LegGeometry& leg, const Vec3& q, const Vec3& f_B);

}  // namespace caravan
