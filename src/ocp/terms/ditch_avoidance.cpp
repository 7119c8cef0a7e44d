#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (11) no stance foot inside a ditch: d_j / 2 - |a x + b y + c| / |(a, b)| <= 0 for every ditch j,
/// widened on both sides by OcpSettings::ditch_margin (not in the paper; 0 by default).
/// Ditches farther than the family's blend width give S = 0 and no violation, so they are skipped.
class DitchAvoidance final : public NamedTerm {
 public:
  DitchAvoidance() : NamedTerm("ditch_avoidance", "(11)", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    const Terrain& terrain = v.model.terrain;
    if (!v.model.settings.constraints.ditches || terrain.ditches.empty()) return;
    const double eps = v.model.settings.penalty[PenaltyFamily::kDitch].eps;
    const double margin = v.model.settings.ditch_margin;
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const Vec3& p = v.FootWorld(i, f);
        for (const Ditch& d : terrain.ditches) {
          const double h = d.Constraint(p.x(), p.y()) + margin;  // (11)
          if (h <= -eps) continue;
          r.Reset(1);
          r.h(0) = h;
          // The ditch is a strip in (x, y): its constraint depends on the foot state only.
          r.AddVar(false, RobotFootStateOffset(i, f), 2) = d.ConstraintGradient(p.x(), p.y()).transpose();
          sink.Inequality(PenaltyFamily::kDitch, r);
        }
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeDitchAvoidance() { return std::make_unique<DitchAvoidance>(); }

}  // namespace caravan::terms
