#include <Eigen/Eigenvalues>
#include <algorithm>

#include "terms.hpp"

namespace caravan::terms {
namespace {

/// Internal squeeze (not in the paper; issue 10): w_squeeze |P F|^2, F = [f_h^1; ...; f_h^R] the hand
/// forces (world) and P = I - G^+ G the projection onto the forces with zero net wrench on the payload,
/// G = [I ... I; [d_1]x ... [d_R]x] (6 x 3R), d_i = R_0* r_B0^i the handle relative to the payload's
/// CoM, rotated by the payload's reference orientation at the stage (so that P is constant within the
/// stage and the term stays a linear least-squares in the hand forces). For two robots P F is the equal
/// and opposite pair along the line between the handles. Teams of 2 to Residual::kMaxVars robots.
class InternalSqueeze final : public NamedTerm {
 public:
  InternalSqueeze() : NamedTerm("internal_squeeze", "-", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    const double w = v.model.settings.weights.w_squeeze;
    const int R = v.model.team.num_robots();
    if (v.terminal || !(w > 0.0) || R < 2 || R > Residual::kMaxVars) return;
    constexpr int kMax = 3 * Residual::kMaxVars;
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    const int n = 3 * R;
    Eigen::Matrix<double, 6, kMax> G = Eigen::Matrix<double, 6, kMax>::Zero();
    const Mat3 R0 = v.ref.x[0].q.toRotationMatrix();
    for (int i = 0; i < R; ++i) {
      const Vec3 d = R0 * v.model.team.payload.handles[static_cast<size_t>(i)].p_B0;
      G.block<3, 3>(0, 3 * i).setIdentity();
      G.block<3, 3>(3, 3 * i) = Skew(d);
    }
    // G^+ G = G' (G G')^+ G; G G' loses rank when the handles are collinear (always for two robots).
    const Mat6 GGt = G * G.transpose();
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(GGt);
    const double floor = 1e-9 * std::max(1.0, eig.eigenvalues().maxCoeff());
    Mat6 GGt_pinv = Mat6::Zero();
    for (int e = 0; e < 6; ++e) {
      if (eig.eigenvalues()(e) > floor) {
        GGt_pinv.noalias() += eig.eigenvectors().col(e) * eig.eigenvectors().col(e).transpose() / eig.eigenvalues()(e);
      }
    }
    Eigen::Matrix<double, kMax, kMax> P = Eigen::Matrix<double, kMax, kMax>::Identity();
    P.noalias() -= G.transpose() * GGt_pinv * G;
    Eigen::Matrix<double, kMax, 1> F = Eigen::Matrix<double, kMax, 1>::Zero();
    for (int i = 0; i < R; ++i) F.segment<3>(3 * i) = v.it.u[static_cast<size_t>(v.k)][static_cast<size_t>(i)].f_h;
    const Eigen::Matrix<double, kMax, 1> squeeze = P * F;  // the part of F with zero net wrench
    Residual r;
    for (int first = 0; first < n; first += Residual::kMaxRows) {
      const int rows = std::min(Residual::kMaxRows, n - first);
      r.Reset(rows);
      r.h.head(rows) = squeeze.segment(first, rows);
      r.weight.head(rows).setConstant(w);
      if (sink.wants_jacobians()) {
        for (int i = 0; i < R; ++i) {
          r.AddVar(true, RobotInputOffset(i + 1) + kOcpHandForce, 3) = P.block(first, 3 * i, rows, 3);
        }
      }
      sink.LeastSquares(r);
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeInternalSqueeze() { return std::make_unique<InternalSqueeze>(); }

}  // namespace caravan::terms
