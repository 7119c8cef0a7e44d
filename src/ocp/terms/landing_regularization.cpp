#include "terms.hpp"

namespace caravan::terms {
namespace {

/// Not in the paper: the foot-state reformulation (DESIGN §4) adds a landing input (x, y) per foot
/// and stage, which sets the foot state when the foot touches down at k + 1. The paper's (13a)
/// regularizes the foothold only while in stance; this term pulls every landing input towards the
/// reference foothold of stage k + 1 with the horizontal part of W_r, so that the landing of a
/// touchdown at k + 1 is planned near the reference from the first stage on (it is what lets the
/// feet step out under the push), and the unused landing inputs have a defined optimum.
class LandingRegularization final : public NamedTerm {
 public:
  LandingRegularization() : NamedTerm("landing_regularization", "not in the paper", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal) return;
    const Vec2 w_land = v.model.settings.weights.W_r.head<2>();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        r.Reset(2);
        r.h.head<2>() = u.land_W[static_cast<size_t>(f)] -
                        v.next_ref->foothold[static_cast<size_t>(i - 1)][static_cast<size_t>(f)].head<2>();
        r.weight.head<2>() = w_land;
        r.AddIdentityVar(true, RobotInputOffset(i) + kOcpLanding + 2 * f);
        sink.LeastSquares(r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeLandingRegularization() { return std::make_unique<LandingRegularization>(); }

}  // namespace caravan::terms
