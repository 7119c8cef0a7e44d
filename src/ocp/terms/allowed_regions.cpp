#include "terms.hpp"

namespace caravan::terms {
namespace {

/// Convex allowed regions (stepping stones, generalizing (11)): a stance foot stays inside the
/// region nearest to it, each face a . p + b <= 0 scaled to a distance, (a . p + b) / |a| <= 0.
class AllowedRegions final : public NamedTerm {
 public:
  AllowedRegions() : NamedTerm("allowed_regions", "not in the paper (generalizes (11))", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    const Terrain& terrain = v.model.terrain;
    if (!v.model.settings.constraints.regions || terrain.allowed_regions.empty()) return;
    const double eps = v.model.settings.penalty[PenaltyFamily::kRegion].eps;
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const Vec3& p = v.FootWorld(i, f);
        const Mat32 T = FootTangent(v.FootTerrain(i, f));
        const ConvexRegion& region = terrain.allowed_regions[static_cast<size_t>(terrain.NearestRegion(p))];
        for (const HalfSpace& face : region.faces) {
          const double na = face.a.norm();
          const double h = (face.a.dot(p) + face.b) / na;  // half-space a . p + b <= 0
          if (h <= -eps) continue;
          r.Reset(1);
          r.h(0) = h;
          r.AddVar(false, RobotFootStateOffset(i, f), 2) = (T.transpose() * face.a / na).transpose();
          sink.Inequality(PenaltyFamily::kRegion, r);
        }
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeAllowedRegions() { return std::make_unique<AllowedRegions>(); }

}  // namespace caravan::terms
