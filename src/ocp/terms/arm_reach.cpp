#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (8b) arm reach: |r_h - R_i shoulder| - l_h <= 0, with r_h = p_0 + R_0 a - p_i the handle a seen from
/// robot i's CoM (the hand is fixed to the payload). At every stage, the terminal one included.
class ArmReach final : public NamedTerm {
 public:
  ArmReach() : NamedTerm("arm_reach", "(8b)", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (!v.model.settings.constraints.arm_reach) return;
    const TeamDescription& team = v.model.team;
    const BodyState& x0 = v.it.x[static_cast<size_t>(v.k)][0];
    const Mat3& R0 = v.Rotation(0);
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= team.num_robots(); ++i) {
      const RobotDescription& robot = team.robots[static_cast<size_t>(i - 1)];
      const BodyState& xi = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(i)];
      const Mat3& Ri = v.Rotation(i);
      const Vec3& a = team.payload.handles[static_cast<size_t>(i - 1)].p_B0;
      const Vec3 d = x0.p + R0 * a - xi.p - Ri * robot.shoulder_B;
      const double n = d.norm();
      if (n < 1e-9) continue;  // the shoulder on the handle: far inside the reach
      const Vec3 e = d / n;
      const int ox = RobotStateOffset(i);
      r.Reset(1);
      r.h(0) = n - robot.arm_reach;  // (8b)
      if (jac) r.AddVar(false, kTangentP, 3) = e.transpose();
      if (jac) r.AddVar(false, kTangentTheta, 3) = ((-R0 * Skew(a)).transpose() * e).transpose();
      if (jac) r.AddVar(false, ox + kTangentP, 3) = -e.transpose();
      if (jac) r.AddVar(false, ox + kTangentTheta, 3) = ((Ri * Skew(robot.shoulder_B)).transpose() * e).transpose();
      sink.Inequality(PenaltyFamily::kArmReach, r);
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeArmReach() { return std::make_unique<ArmReach>(); }

}  // namespace caravan::terms
