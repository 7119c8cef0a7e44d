#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (10) linearized friction pyramid of every stance foot: +-f . t - mu f . n_g <= 0 for the terrain
/// tangents t in {t_xz, t_yz} (four rows, in newtons).
class FrictionPyramid final : public NamedTerm {
 public:
  FrictionPyramid() : NamedTerm("friction_pyramid", "(10)", true) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    if (v.terminal || !v.model.settings.constraints.friction) return;
    const double mu = v.model.settings.mu;
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int i = 1; i <= v.model.team.num_robots(); ++i) {
      const RobotOcpInput& u = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        if (!v.InStance(i, f)) continue;
        const TerrainPoint& tp = v.FootTerrain(i, f);
        const Vec3& force = u.f_W[static_cast<size_t>(f)];
        r.Reset(4);
        int row = 0;
        if (!jac) {  // values only
          for (const Vec3* t : {&tp.t_xz, &tp.t_yz}) {
            for (double sign : {1.0, -1.0}) r.h(row++) = sign * force.dot(*t) - mu * force.dot(tp.normal);  // (10)
          }
          sink.Inequality(PenaltyFamily::kFriction, r);
          continue;
        }
        auto du = r.AddVar(true, RobotInputOffset(i) + kOcpForce + 3 * f, 3);
        auto dfoot = r.AddVar(false, RobotFootStateOffset(i, f), 2);
        for (int dir = 0; dir < 2; ++dir) {
          const Vec3& t = dir == 0 ? tp.t_xz : tp.t_yz;
          const Mat32& dt = dir == 0 ? tp.dt_xz : tp.dt_yz;
          for (double sign : {1.0, -1.0}) {
            r.h(row) = sign * force.dot(t) - mu * force.dot(tp.normal);  // (10a), (10b)
            du.row(row) = (sign * t - mu * tp.normal).transpose();
            dfoot.row(row) = ((sign * dt - mu * tp.dnormal).transpose() * force).transpose();
            ++row;
          }
        }
        sink.Inequality(PenaltyFamily::kFriction, r);
      }
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeFrictionPyramid() { return std::make_unique<FrictionPyramid>(); }

}  // namespace caravan::terms
