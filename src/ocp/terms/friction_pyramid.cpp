#include <cmath>
#include <numbers>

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
        if (v.model.settings.friction_model == FrictionModel::kInnerOctagon) {
          InnerOctagon(tp, force, mu, jac, i, f, sink);
          continue;
        }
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

 private:
  /// FrictionModel::kInnerOctagon: in the orthonormal tangent basis t1 = t_xz, t2 = n x t1, the faces
  /// d_j = cos(a_j) t1 + sin(a_j) t2, a_j = j pi/4, at mu cos(pi/8): f . d_j - mu cos(pi/8) f . n <= 0
  /// (two blocks of four rows, in newtons).
  static void InnerOctagon(const TerrainPoint& tp, const Vec3& force, double mu, bool jac, int i, int f,
                           ResidualSink& sink) {
    const double mu_in = mu * std::cos(std::numbers::pi / 8.0);
    const Vec3& t1 = tp.t_xz;
    const Vec3 t2 = tp.normal.cross(t1);
    const Mat32 dt2 = -Skew(t1) * tp.dnormal + Skew(tp.normal) * tp.dt_xz;  // d(n x t1) = dn x t1 + n x dt1
    Residual r;
    for (int block = 0; block < 2; ++block) {
      r.Reset(4);
      for (int row = 0; row < 4; ++row) {
        const double a = (2 * row + block) * std::numbers::pi / 4.0;
        r.h(row) = force.dot(std::cos(a) * t1 + std::sin(a) * t2) - mu_in * force.dot(tp.normal);  // (10), octagon face
      }
      if (jac) {
        auto du = r.AddVar(true, RobotInputOffset(i) + kOcpForce + 3 * f, 3);
        auto dfoot = r.AddVar(false, RobotFootStateOffset(i, f), 2);
        for (int row = 0; row < 4; ++row) {
          const double a = (2 * row + block) * std::numbers::pi / 4.0;
          const double c = std::cos(a), s = std::sin(a);
          du.row(row) = (c * t1 + s * t2 - mu_in * tp.normal).transpose();
          dfoot.row(row) = ((c * tp.dt_xz + s * dt2 - mu_in * tp.dnormal).transpose() * force).transpose();
        }
      }
      sink.Inequality(PenaltyFamily::kFriction, r);
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeFrictionPyramid() { return std::make_unique<FrictionPyramid>(); }

}  // namespace caravan::terms
