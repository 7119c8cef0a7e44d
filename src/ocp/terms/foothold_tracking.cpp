#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (13a) foothold: |(p_f - p) - r*|^2_{W_r} for every stance foot, r* from the reference hip projected
/// on the terrain (relative to the reference CoM). Not at the terminal stage (it has no inputs).
class FootholdTracking final : public NamedTerm {
 public:
  FootholdTracking() : NamedTerm("foothold_tracking", "(13a)", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal) return;
    const CostWeights& w = v.model.settings.weights;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const BodyState& xi = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(i)];
      const Vec3& p_ref = v.ref.x[static_cast<size_t>(i)].p;
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const Vec3 r_star = v.ref.foothold[static_cast<size_t>(i - 1)][static_cast<size_t>(f)] - p_ref;
        r.Reset(3);
        r.h.head<3>() = v.FootWorld(i, f) - xi.p - r_star;  // (13a)
        r.weight.head<3>() = w.W_r;
        if (jac) r.AddVar(false, RobotStateOffset(i) + kTangentP, 3) = -Mat3::Identity();
        if (jac) r.AddVar(false, RobotFootStateOffset(i, f), 2) = FootTangent(v.FootTerrain(i, f));
        sink.LeastSquares(r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeFootholdTracking() { return std::make_unique<FootholdTracking>(); }

}  // namespace caravan::terms
