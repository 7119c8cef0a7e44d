#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (9) unilateral contact of every stance foot: -f . n_g <= 0, n_g the terrain normal under the foot
/// (which moves with the foot state).
class Unilateral final : public NamedTerm {
 public:
  Unilateral() : NamedTerm("unilateral", "(9)", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal || !v.model.settings.constraints.unilateral) return;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const TerrainPoint& tp = v.FootTerrain(i, f);
        const Vec3& force = u.f_W[static_cast<size_t>(f)];
        r.Reset(1);
        r.h(0) = -force.dot(tp.normal);  // (9)
        if (jac) r.AddVar(true, RobotInputOffset(i) + kOcpForce + 3 * f, 3) = -tp.normal.transpose();
        if (jac) r.AddVar(false, RobotFootStateOffset(i, f), 2) = -(tp.dnormal.transpose() * force).transpose();
        sink.Inequality(PenaltyFamily::kUnilateral, r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeUnilateral() { return std::make_unique<Unilateral>(); }

}  // namespace caravan::terms
