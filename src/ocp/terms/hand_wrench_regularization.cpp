#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (13b) hand wrench regularization |f_h|^2_{W_f} + |tau_h|^2_{W_tau}.
class HandWrenchRegularization final : public NamedTerm {
 public:
  HandWrenchRegularization() : NamedTerm("hand_wrench_regularization", "(13b)", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal) return;
    const CostWeights& w = v.model.settings.weights;
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      r.Reset(3);
      r.h.head<3>() = u.f_h;
      r.weight.head<3>() = w.W_f;
      r.AddIdentityVar(true, RobotInputOffset(i) + kOcpHandForce);
      sink.LeastSquares(r);
      r.Reset(3);
      r.h.head<3>() = u.tau_h;
      r.weight.head<3>() = w.W_tau;
      r.AddIdentityVar(true, RobotInputOffset(i) + kOcpHandTorque);
      sink.LeastSquares(r);
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeHandWrenchRegularization() {
  return std::make_unique<HandWrenchRegularization>();
}

}  // namespace caravan::terms
