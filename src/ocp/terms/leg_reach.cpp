#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (8a) leg reach of every stance foot: |p_f - p - R hip| - l_f <= 0.
class LegReach final : public NamedTerm {
 public:
  LegReach() : NamedTerm("leg_reach", "(8a)", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (!v.model.settings.constraints.leg_reach) return;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotDescription& robot = v.model.team.robots[static_cast<size_t>(i - 1)];
      const BodyState& xi = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(i)];
      const Mat3& Ri = v.Rotation(i);
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const Vec3& hip = robot.hip_B[static_cast<size_t>(f)];
        const Vec3 d = v.FootWorld(i, f) - xi.p - Ri * hip;
        const double n = d.norm();
        if (n < 1e-9) continue;  // the foot under the hip: far inside the reach
        const Vec3 e = d / n;
        r.Reset(1);
        r.h(0) = n - robot.leg_reach;  // (8a)
        if (jac) r.AddVar(false, RobotStateOffset(i) + kTangentP, 3) = -e.transpose();
        if (jac) r.AddVar(false, RobotStateOffset(i) + kTangentTheta, 3) = ((Ri * Skew(hip)).transpose() * e).transpose();
        if (jac) r.AddVar(false, RobotFootStateOffset(i, f), 2) = (FootTangent(v.FootTerrain(i, f)).transpose() * e).transpose();
        sink.Inequality(PenaltyFamily::kLegReach, r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeLegReach() { return std::make_unique<LegReach>(); }

}  // namespace caravan::terms
