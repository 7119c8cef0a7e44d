#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (13a) force regularization |f|^2_{W_f} of every stance foot. A swing foot's force enters no
/// dynamics and no constraint, so its optimum is 0 for any weight; a unit weight (instead of
/// W_f ~ 1e-8) keeps the QP well conditioned.
class FootForceRegularization final : public NamedTerm {
 public:
  FootForceRegularization() : NamedTerm("foot_force_regularization", "(13a)", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal) return;
    const CostWeights& w = v.model.settings.weights;
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        r.Reset(3);
        r.h.head<3>() = u.f_W[static_cast<size_t>(f)];
        r.weight.head<3>() = v.InStance(i, f) ? w.W_f : Vec3::Ones();
        r.AddIdentityVar(true, RobotInputOffset(i) + kOcpForce + 3 * f);
        sink.LeastSquares(r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeFootForceRegularization() {
  return std::make_unique<FootForceRegularization>();
}

}  // namespace caravan::terms
