#include <cmath>

#include "terms.hpp"

namespace caravan::terms {
namespace {

/// Actuator limits (not in the paper; issue 10): each stance foot's ground force needs a hip-abduction
/// torque equal to its moment about the hip's x axis, tau = (R e_x) . ((p_f - p - R hip) x f), and it
/// must stay within hip_torque_limit: +-tau - limit <= 0. Each axis of each hand torque stays within
/// hand_torque_limit: +-tau_h - limit <= 0 (a conservative box from the arm's weakest joint).
class ActuatorLimits final : public NamedTerm {
 public:
  ActuatorLimits() : NamedTerm("actuator_limits", "-", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal || !v.model.settings.constraints.actuator) return;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotDescription& robot = v.model.team.robots[static_cast<size_t>(i - 1)];
      const BodyState& xi = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(i)];
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      const Mat3& Ri = v.Rotation(i);
      if (std::isfinite(robot.hip_torque_limit)) {
        const Vec3 a = Ri.col(0);  // the hip-abduction axis, world
        for (int f = 0; f < kNumFeet; ++f) {
          if (!v.InStance(i, f)) continue;
          const Vec3& hip = robot.hip_B[static_cast<size_t>(f)];
          const Vec3& force = u.f_W[static_cast<size_t>(f)];
          const Vec3 d = v.FootWorld(i, f) - xi.p - Ri * hip;
          const double tau = a.dot(d.cross(force));
          const Vec3 f_x_a = force.cross(a);  // d tau / d d
          for (const double sign : {1.0, -1.0}) {
            r.Reset(1);
            r.h(0) = sign * tau - robot.hip_torque_limit;
            if (jac) {
              r.AddVar(true, RobotInputOffset(i) + kOcpForce + 3 * f, 3) = sign * a.cross(d).transpose();
              r.AddVar(false, RobotStateOffset(i) + kTangentP, 3) = -sign * f_x_a.transpose();
              // Right perturbation R Exp(dtheta): da = -R [e_x]x dtheta, dd = R [hip]x dtheta.
              r.AddVar(false, RobotStateOffset(i) + kTangentTheta, 3) =
                  sign * (-(d.cross(force)).transpose() * Ri * Skew(Vec3::UnitX()) +
                          f_x_a.transpose() * Ri * Skew(hip));
              r.AddVar(false, RobotFootStateOffset(i, f), 2) =
                  sign * (FootTangent(v.FootTerrain(i, f)).transpose() * f_x_a).transpose();
            }
            sink.Inequality(PenaltyFamily::kActuator, r);
          }
        }
      }
      if (std::isfinite(robot.hand_torque_limit)) {
        for (const double sign : {1.0, -1.0}) {
          r.Reset(3);
          for (int k = 0; k < 3; ++k) r.h(k) = sign * u.tau_h[k] - robot.hand_torque_limit;
          if (jac) r.AddVar(true, RobotInputOffset(i) + kOcpHandTorque, 3) = sign * Mat3::Identity();
          sink.Inequality(PenaltyFamily::kActuator, r);
        }
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeActuatorLimits() { return std::make_unique<ActuatorLimits>(); }

}  // namespace caravan::terms
