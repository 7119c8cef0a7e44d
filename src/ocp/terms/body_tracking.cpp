#include "terms.hpp"

namespace caravan::terms {
namespace {

/// (12a)-(12d): every body tracks its reference; the payload weighted by w^0, the terminal stage by w_N.
class BodyTracking final : public NamedTerm {
 public:
  BodyTracking() : NamedTerm("body_tracking", "(12a)-(12d)", false) {}
  void Evaluate(const StageView& v, ResidualSink& sink) const override {
    const CostWeights& w = v.model.settings.weights;
    const int R = v.model.team.num_robots();
    const bool jac = sink.wants_jacobians();
    Residual r;
    for (int b = 0; b <= R; ++b) {
      const double scale = (v.terminal ? w.wN : 1.0) * (b == 0 ? w.w0 : 1.0);
      const BodyState& xb = v.it.x[static_cast<size_t>(v.k)][static_cast<size_t>(b)];
      const BodyState& rb = v.ref.x[static_cast<size_t>(b)];
      const int o = BodyStateOffset(b);
      // (12a) position.
      r.Reset(3);
      r.h.head<3>() = xb.p - rb.p;
      r.weight.head<3>() = scale * w.W_p;
      r.AddIdentityVar(false, o + kTangentP);
      sink.LeastSquares(r);
      // (12b) sign-invariant orientation distance: min(|q - q*|^2, |q + q*|^2).
      const Vec4 qc = QuatToWxyz(xb.q), qr = QuatToWxyz(rb.q);
      r.Reset(4);
      r.h = (qc - qr).squaredNorm() <= (qc + qr).squaredNorm() ? Vec4(qc - qr) : Vec4(qc + qr);
      r.weight.setConstant(scale * w.w_q);
      if (jac) r.AddVar(false, o + kTangentTheta, 3) = QuatRightPerturbationJacobian(xb.q);
      sink.LeastSquares(r);
      // (12c) linear velocity.
      r.Reset(3);
      r.h.head<3>() = xb.v - rb.v;
      r.weight.head<3>() = scale * w.W_pdot;
      r.AddIdentityVar(false, o + kTangentV);
      sink.LeastSquares(r);
      // (12d) angular velocity.
      r.Reset(3);
      r.h.head<3>() = xb.w - rb.w;
      r.weight.head<3>() = scale * w.W_omega;
      r.AddIdentityVar(false, o + kTangentOmega);
      sink.LeastSquares(r);
    }
  }
};

}  // namespace

std::unique_ptr<const StageTerm> MakeBodyTracking() { return std::make_unique<BodyTracking>(); }

}  // namespace caravan::terms
