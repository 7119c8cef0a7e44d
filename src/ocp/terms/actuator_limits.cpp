#include <algorithm>
#include <cmath>

#include "caravan/model/leg_kinematics.hpp"
#include "terms.hpp"

namespace caravan::terms {
namespace {

/// Actuator limits (not in the paper; issue 10).
/// Legs: each stance foot's ground force f needs the joint torques tau = -J(q)' R' f (leg_kinematics.hpp)
/// at the joints q = IK(R' (p_f - p) - r_hip) of the closed-form 3-joint leg, and each must stay within
/// the robot's leg_torque_limit: +-tau_j - limit_j <= 0. A foot the leg cannot reach (or a singular
/// leg) writes no rows here: the leg reach (8a) is what keeps it in range.
/// Hand (mpc.constraints.actuator): each axis of each hand torque stays within hand_torque_limit: +-tau_h - limit <= 0 (a box
/// from the arm's weakest joint, for robots without arm kinematics). Arm (mpc.constraints.arm_joints),
/// with the arm's joints known (RobotDescription::arm_joints): each joint's load from the hand wrench and
/// the arm's own weight at the nominal arm pose, tau_j = a_j . (tau_h + (r^_h - o_j) x f_h + s_j x g_B)
/// in the body frame (s_j the links' first mass moment beyond the joint, g_B = R' g), stays within its
/// effort: +-tau_j - effort_j <= 0, a polytope of hand wrenches the arm can hold (the arm's motion away
/// from the nominal pose is not modelled).
class ActuatorLimits final : public NamedTerm {
 public:
  ActuatorLimits() : NamedTerm("actuator_limits", "-", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    const ConstraintSwitches& on = v.model.settings.constraints;
    if (v.terminal || !(on.actuator || on.arm_joints)) return;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotDescription& robot = v.model.team.robots[static_cast<size_t>(i - 1)];
      const BodyState& xi = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(i)];
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      const Mat3& R_WB = v.Rotation(i);
      // The joints with a finite limit, in row order.
      std::array<int, 3> joint{};
      int rows = 0;
      for (int j = 0; j < 3; ++j) {
        if (std::isfinite(robot.leg_torque_limit(j))) joint[static_cast<size_t>(rows++)] = j;
      }
      for (int f = 0; on.actuator && rows > 0 && f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const LegGeometry leg = LegOf(robot, f);
        const Vec3 d_B = R_WB.transpose() * (v.FootWorld(i, f) - xi.p);  // foot rel. CoM, body axes
        const Vec3 p_H = d_B - robot.hip_B[static_cast<size_t>(f)];
        Vec3 q;
        if (LegInverse(leg, p_H, &q) != LegIkStatus::kOk) continue;
        const Mat3 J = LegJacobian(leg, q);
        if (!(std::abs(J.determinant()) > 1e-9)) continue;  // straight knee or foot on the abduction axis
        const Vec3& f_W = u.f_W[static_cast<size_t>(f)];
        const Vec3 f_B = R_WB.transpose() * f_W;
        const Vec3 tau = -J.transpose() * f_B;  // tau = -J' f
        Mat3 dtau_df, dtau_dp, dtau_dtheta, dtau_dpH;
        Mat32 dtau_dfoot;
        if (jac) {
          // q = IK(p_H): dq/dp_H = J^-1. Right perturbation R Exp(dtheta): d(R' a) = [R' a]x dtheta.
          dtau_dpH.noalias() = LegTorquesJacobian(leg, q, f_B) * J.inverse();
          dtau_df.noalias() = -J.transpose() * R_WB.transpose();
          dtau_dp.noalias() = -dtau_dpH * R_WB.transpose();
          dtau_dtheta.noalias() = -J.transpose() * Skew(f_B) + dtau_dpH * Skew(d_B);
          dtau_dfoot.noalias() = dtau_dpH * R_WB.transpose() * FootTangent(v.FootTerrain(i, f));
        }
        for (const double sign : {1.0, -1.0}) {
          r.Reset(rows);
          for (int n = 0; n < rows; ++n) {
            const int j = joint[static_cast<size_t>(n)];
            r.h(n) = sign * tau(j) - robot.leg_torque_limit(j);
          }
          if (jac) {
            auto df = r.AddVar(true, RobotInputOffset(i) + kOcpForce + 3 * f, 3);
            auto dp = r.AddVar(false, RobotStateOffset(i) + kTangentP, 3);
            auto dth = r.AddVar(false, RobotStateOffset(i) + kTangentTheta, 3);
            auto dfoot = r.AddVar(false, RobotFootStateOffset(i, f), 2);
            for (int n = 0; n < rows; ++n) {
              const int j = joint[static_cast<size_t>(n)];
              df.row(n) = sign * dtau_df.row(j);
              dp.row(n) = sign * dtau_dp.row(j);
              dth.row(n) = sign * dtau_dtheta.row(j);
              dfoot.row(n) = sign * dtau_dfoot.row(j);
            }
          }
          sink.Inequality(PenaltyFamily::kActuator, r);
        }
      }
      if (on.actuator && std::isfinite(robot.hand_torque_limit)) {
        for (const double sign : {1.0, -1.0}) {
          r.Reset(3);
          for (int k = 0; k < 3; ++k) r.h(k) = sign * u.tau_h[k] - robot.hand_torque_limit;
          if (jac) r.AddVar(true, RobotInputOffset(i) + kOcpHandTorque, 3) = sign * Mat3::Identity();
          sink.Inequality(PenaltyFamily::kActuator, r);
        }
      }
      // Arm joints at the nominal pose: tau_j = c_j . f_B + a_j . tau_B with c_j = a_j x (r^_h - o_j),
      // body frame, in blocks of up to 3 joints.
      const int num_arm = static_cast<int>(robot.arm_joints.size());
      if (on.arm_joints && num_arm > 0) {
        const Vec3 f_B = R_WB.transpose() * u.f_h;
        const Vec3 t_B = R_WB.transpose() * u.tau_h;
        const Vec3 g_B = R_WB.transpose() * v.model.team.gravity;
        for (int first = 0; first < num_arm; first += 3) {
          const int n = std::min(3, num_arm - first);
          for (const double sign : {1.0, -1.0}) {
            r.Reset(n);
            for (int m = 0; m < n; ++m) {
              const ArmJointLimit& joint_m = robot.arm_joints[static_cast<size_t>(first + m)];
              const Vec3 c = joint_m.axis_B.cross(robot.hand_offset_B - joint_m.origin_B);
              const Vec3 w = joint_m.axis_B.cross(joint_m.mass_moment_B);  // a . (s x g) = (a x s) . g
              r.h(m) = sign * (c.dot(f_B) + joint_m.axis_B.dot(t_B) + w.dot(g_B)) - joint_m.effort;
            }
            if (jac) {
              auto df = r.AddVar(true, RobotInputOffset(i) + kOcpHandForce, 3);
              auto dt = r.AddVar(true, RobotInputOffset(i) + kOcpHandTorque, 3);
              auto dth = r.AddVar(false, RobotStateOffset(i) + kTangentTheta, 3);
              for (int m = 0; m < n; ++m) {
                const ArmJointLimit& joint_m = robot.arm_joints[static_cast<size_t>(first + m)];
                const Vec3 c = joint_m.axis_B.cross(robot.hand_offset_B - joint_m.origin_B);
                df.row(m) = sign * c.transpose() * R_WB.transpose();
                dt.row(m) = sign * joint_m.axis_B.transpose() * R_WB.transpose();
                // d(R' v) = [R' v]x dtheta for a right perturbation.
                const Vec3 w = joint_m.axis_B.cross(joint_m.mass_moment_B);
                dth.row(m) = sign * (c.transpose() * Skew(f_B) + joint_m.axis_B.transpose() * Skew(t_B) +
                                     w.transpose() * Skew(g_B));
              }
            }
            sink.Inequality(PenaltyFamily::kActuator, r);
          }
        }
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeActuatorLimits() { return std::make_unique<ActuatorLimits>(); }

}  // namespace caravan::terms
