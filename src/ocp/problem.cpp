#include "caravan/ocp/problem.hpp"

#include <algorithm>
#include <cmath>

#include "caravan/ocp/penalty.hpp"

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }

/// Sum of the stage's residuals as cost: sum w h^2 for least squares, S(h) for inequalities.
class CostSink final : public ResidualSink {
 public:
  explicit CostSink(const PenaltyFamilies& penalty) : penalty_(penalty) {}
  void LeastSquares(const Residual& r) override {
    cost += r.weight.dot(r.h.cwiseAbs2());
  }
  void Inequality(PenaltyFamily family, const Residual& r) override {
    for (int row = 0; row < r.rows; ++row) cost += Penalty(r.h(row), penalty_[family]).value;  // (15)
  }
  bool wants_jacobians() const override { return false; }
  double cost = 0.0;

 private:
  const PenaltyFamilies& penalty_;
};

/// The cost and its Gauss-Newton model into stage k of a QP: for least squares 2 J' W h and
/// 2 J' W J; for a penalized row S'(h) J' and S''(h) J' J. State-state blocks go to Q (both
/// triangles), input-input to R, input-state to S (nu x nx).
class GaussNewtonSink final : public ResidualSink {
 public:
  GaussNewtonSink(const PenaltyFamilies& penalty, OcpQp& qp, int k, bool terminal)
      : penalty_(penalty), qp_(qp), k_(Z(k)), terminal_(terminal) {}

  /// Active-set refinement (OcpProblem::RefineCostModel): rows inactive at the linearization point
  /// whose linear prediction h + J d under the step (dx, du) of stage k is active enter the model.
  void Predict(const Eigen::VectorXd* dx, const Eigen::VectorXd* du, const double* trigger) {
    dx_ = dx;
    du_ = du;
    trigger_ = trigger;
  }
  int predicted_violations = 0;  ///< rows inactive at the point, predicted above their trigger
  /// With a prediction: the Gauss-Newton model of the cost at the step, sum w (h + J d)^2 + sum S(h + J d)
  /// (the penalties piecewise, as they are, not as the model about the point sees them).
  double model_at_step = 0.0;

  void LeastSquares(const Residual& r) override {
    cost += r.weight.dot(r.h.cwiseAbs2());
    if (dx_) {
      for (int row = 0; row < r.rows; ++row) {
        const double hp = r.h(row) + Jd(r, row);
        model_at_step += r.weight(row) * hp * hp;
      }
    }
    const Residual::RowVector wh = 2.0 * r.weight.cwiseProduct(r.h);
    if (r.vars == 1 && r.var[0].identity) {  // h = var - c: gradient 2 W h, Hessian 2 W on the diagonal
      const VarBlock& v = r.var[0];
      if (v.input && terminal_) return;
      Eigen::VectorXd& g = v.input ? qp_.r[k_] : qp_.q[k_];
      Eigen::MatrixXd& H = v.input ? qp_.R[k_] : qp_.Q[k_];
      for (int i = 0; i < v.size; ++i) {
        g[v.offset + i] += wh[i];
        H(v.offset + i, v.offset + i) += 2.0 * r.weight[i];
      }
      return;
    }
    for (int a = 0; a < r.vars; ++a) {
      const Vec3 g = r.J[Z(a)].transpose() * wh;
      AddGradient(r.var[Z(a)], g);
      const Eigen::Matrix<double, 3, Residual::kMaxRows> JtW = r.J[Z(a)].transpose() * (2.0 * r.weight).asDiagonal();
      for (int b = 0; b < r.vars; ++b) AddHessian(r.var[Z(a)], r.var[Z(b)], JtW * r.J[Z(b)]);
    }
  }

  void Inequality(PenaltyFamily family, const Residual& r) override {
    for (int row = 0; row < r.rows; ++row) {
      PenaltyValue s = Penalty(r.h(row), penalty_[family]);  // (15)
      cost += s.value;
      const double jd = dx_ ? Jd(r, row) : 0.0;
      if (dx_) model_at_step += Penalty(r.h(row) + jd, penalty_[family]).value;
      if (s.d1 == 0.0 && s.d2 == 0.0) {
        if (!dx_) continue;
        // Inactive here. Predicted h_p = h + J d: if active there, the model is the penalty's
        // second-order expansion about h_p, written about d = 0: gradient (S'(h_p) - S''(h_p) J d) J',
        // Hessian S''(h_p) J' J (a semi-smooth Newton step on the piecewise model).
        const double hp = r.h(row) + jd;
        const PenaltyValue sp = Penalty(hp, penalty_[family]);
        if (sp.d2 == 0.0) continue;
        if (hp > trigger_[static_cast<int>(family)]) ++predicted_violations;
        s.d1 = sp.d1 - sp.d2 * jd;
        s.d2 = sp.d2;
      }
      for (int a = 0; a < r.vars; ++a) {
        const Vec3 ja = r.J[Z(a)].row(row).transpose();
        AddGradient(r.var[Z(a)], s.d1 * ja);
        if (s.d2 == 0.0) continue;
        for (int b = 0; b < r.vars; ++b) {
          AddHessian(r.var[Z(a)], r.var[Z(b)], (s.d2 * ja) * r.J[Z(b)].row(row));
        }
      }
    }
  }
  double cost = 0.0;

 private:
  /// Row `row` of J d for the predicted step.
  double Jd(const Residual& r, int row) const {
    double jd = 0.0;
    for (int a = 0; a < r.vars; ++a) {
      const VarBlock& v = r.var[Z(a)];
      if (v.input && (terminal_ || !du_)) continue;
      const Eigen::VectorXd& d = v.input ? *du_ : *dx_;
      for (int i = 0; i < v.size; ++i) jd += r.J[Z(a)](row, i) * d[v.offset + i];
    }
    return jd;
  }
  void AddGradient(const VarBlock& v, const Vec3& g) {
    if (v.input && terminal_) return;
    Eigen::VectorXd& out = v.input ? qp_.r[k_] : qp_.q[k_];
    if (v.size == 3) {
      out.segment<3>(v.offset) += g;
    } else {  // plain loops: GCC 12 sees AVX-512 loads past a Vec3 in g.head(size) (-Warray-bounds)
      for (int i = 0; i < v.size; ++i) out[v.offset + i] += g[i];
    }
  }
  void AddHessian(const VarBlock& a, const VarBlock& b, const Mat3& h) {
    Eigen::MatrixXd* out = nullptr;
    if (!a.input && !b.input) {
      out = &qp_.Q[k_];
    } else if (terminal_) {
      return;
    } else if (a.input && b.input) {
      out = &qp_.R[k_];
    } else if (a.input) {
      out = &qp_.S[k_];  // S is nu x nx: the (input, state) blocks; (state, input) is its transpose
    } else {
      return;
    }
    if (a.size == 3 && b.size == 3) {
      out->block<3, 3>(a.offset, b.offset) += h;
    } else {
      for (int j = 0; j < b.size; ++j) {
        for (int i = 0; i < a.size; ++i) (*out)(a.offset + i, b.offset + j) += h(i, j);
      }
    }
  }

  const PenaltyFamilies& penalty_;
  OcpQp& qp_;
  size_t k_;
  bool terminal_;
  const Eigen::VectorXd* dx_ = nullptr;
  const Eigen::VectorXd* du_ = nullptr;
  const double* trigger_ = nullptr;
};

/// Largest h of each inequality family (never below 0): the violation report of the same terms.
class ViolationSink final : public ResidualSink {
 public:
  void LeastSquares(const Residual&) override {}
  void Inequality(PenaltyFamily family, const Residual& r) override {
    double& slot = max_h[Z(static_cast<int>(family))];
    for (int row = 0; row < r.rows; ++row) slot = std::max(slot, r.h(row));
  }
  bool wants_jacobians() const override { return false; }
  bool wants_costs() const override { return false; }
  std::array<double, kNumPenaltyFamilies> max_h{};
};

}  // namespace

const char* ToString(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kDynamics: return "dynamics";
    case ConstraintKind::kTouchdown: return "touchdown";
    case ConstraintKind::kStance: return "stance";
    case ConstraintKind::kLegReach: return "leg_reach";
    case ConstraintKind::kArmReach: return "arm_reach";
    case ConstraintKind::kUnilateral: return "unilateral";
    case ConstraintKind::kFriction: return "friction";
    case ConstraintKind::kDitch: return "ditch";
    case ConstraintKind::kRegion: return "region";
    case ConstraintKind::kActuator: return "actuator";
    case ConstraintKind::kCount: break;
  }
  return "unknown";
}

PenaltyFamily FamilyOf(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kLegReach: return PenaltyFamily::kLegReach;
    case ConstraintKind::kArmReach: return PenaltyFamily::kArmReach;
    case ConstraintKind::kUnilateral: return PenaltyFamily::kUnilateral;
    case ConstraintKind::kFriction: return PenaltyFamily::kFriction;
    case ConstraintKind::kDitch: return PenaltyFamily::kDitch;
    case ConstraintKind::kRegion: return PenaltyFamily::kRegion;
    case ConstraintKind::kActuator: return PenaltyFamily::kActuator;
    default: return PenaltyFamily::kCount;
  }
}

ConstraintKind KindOf(PenaltyFamily family) {
  switch (family) {
    case PenaltyFamily::kLegReach: return ConstraintKind::kLegReach;
    case PenaltyFamily::kArmReach: return ConstraintKind::kArmReach;
    case PenaltyFamily::kUnilateral: return ConstraintKind::kUnilateral;
    case PenaltyFamily::kFriction: return ConstraintKind::kFriction;
    case PenaltyFamily::kDitch: return ConstraintKind::kDitch;
    case PenaltyFamily::kRegion: return ConstraintKind::kRegion;
    case PenaltyFamily::kActuator: return ConstraintKind::kActuator;
    case PenaltyFamily::kCount: break;
  }
  return ConstraintKind::kCount;
}

void OcpModel::Setup(const TeamDescription& t, const Terrain& g, const OcpSettings& s) {
  team = t;
  terrain = g;
  settings = s;
  const int N = s.horizon, R = t.num_robots();
  const int nx = kBodyTangentDim + kRobotStateDim * R, nu = kRobotOcpInputDim * R;
  dims.nx.assign(Z(N + 1), nx);
  dims.nu.assign(Z(N), nu);
  terms = StandardTerms();
}

void OcpSchedule::Resize(const OcpModel& model) {
  const int N = model.horizon(), R = model.num_robots();
  contacts.assign(Z(N + 1), TeamContacts(Z(R), ContactFlags{true, true, true, true}));
  contacts_before.assign(Z(R), ContactFlags{true, true, true, true});
  refs.assign(Z(N + 1), StageReference{TeamState(Z(R + 1)), std::vector<std::array<Vec3, kNumFeet>>(Z(R))});
}

void StageWorkspace::Resize(const OcpModel& model) {
  const int R = model.num_robots();
  x_next.assign(Z(R + 1), BodyState{});
  u_paper.assign(Z(R), RobotInput{});
  jac.Resize(R);
  rows_scratch.resize(3, std::max(model.dims.nx.front(), model.dims.nu.empty() ? 0 : model.dims.nu.front()));
  R_WB.assign(Z(R + 1), Mat3::Identity());
  foot_terrain.assign(Z(kNumFeet * R), TerrainPoint{});
  p_WF.assign(Z(kNumFeet * R), Vec3::Zero());
}

void OcpProblem::Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings) {
  model_.Setup(team, terrain, settings);
  schedule_.Resize(model_);
  ws_.Resize(model_);
  const int workers = std::max(0, settings.threads - 1);
  if (!pool_ || pool_->threads() != workers + 1) {
    pool_ = workers > 0 ? std::make_shared<StagePool>(workers) : nullptr;
  }
  worker_ws_.resize(Z(workers));
  for (StageWorkspace& ws : worker_ws_) ws.Resize(model_);
  stage_cost_.assign(Z(horizon() + 1), 0.0);
}

void OcpProblem::AllocateIterate(OcpIterate& it) const {
  const int N = horizon(), R = num_robots();
  it.x.assign(Z(N + 1), TeamState(Z(R + 1)));
  it.feet.assign(Z(N + 1), std::vector<FeetXY>(Z(R)));
  it.u.assign(Z(N), std::vector<RobotOcpInput>(Z(R)));
}

void OcpProblem::RollOutFeet(OcpIterate& it) const {
  const int N = horizon(), R = num_robots();
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < R; ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        const auto& s = schedule_.contacts;
        const bool touchdown = !s[Z(k)][Z(i)][Z(f)] && s[Z(k + 1)][Z(i)][Z(f)];
        it.feet[Z(k + 1)][Z(i)][Z(f)] = touchdown ? it.u[Z(k)][Z(i)].land_W[Z(f)] : it.feet[Z(k)][Z(i)][Z(f)];
      }
    }
  }
}

void PaperInputAt(const OcpModel& model, const OcpIterate& it, int k, TeamInput& u) {
  const int R = model.num_robots();
  const int ku = std::min(k, model.horizon() - 1);
  for (int i = 1; i <= R; ++i) {
    const RobotOcpInput& ui = it.u[Z(ku)][Z(i - 1)];
    RobotInput& out = u[Z(i - 1)];
    const Vec3& p = it.x[Z(k)][Z(i)].p;
    for (int f = 0; f < kNumFeet; ++f) {
      const Vec2& xy = it.feet[Z(k)][Z(i - 1)][Z(f)];
      out.f_W[Z(f)] = ui.f_W[Z(f)];
      out.r_W[Z(f)] = Vec3(xy.x(), xy.y(), model.terrain.height->Height(xy.x(), xy.y())) - p;  // r_f = p_f - p
    }
    out.f_h = ui.f_h;
    out.tau_h = ui.tau_h;
  }
}

void OcpProblem::PaperInput(const OcpIterate& it, int k, TeamInput& u) const { PaperInputAt(model_, it, k, u); }

void EvaluateTerms(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                   StageWorkspace& ws, ResidualSink& sink) {
  const int N = model.horizon(), R = model.num_robots();
  const TeamState& x = it.x[Z(k)];
  for (int b = 0; b <= R; ++b) ws.R_WB[Z(b)] = x[Z(b)].q.toRotationMatrix();
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      const Vec2& xy = it.feet[Z(k)][Z(i)][Z(f)];
      TerrainPoint& tp = ws.foot_terrain[Z(kNumFeet * i + f)];
      model.terrain.height->Evaluate(xy.x(), xy.y(), tp);
      ws.p_WF[Z(kNumFeet * i + f)] = Vec3(xy.x(), xy.y(), tp.z);
    }
  }
  const StageView view{model,
                       it,
                       k,
                       k == N,
                       schedule.contacts[Z(k)],
                       schedule.refs[Z(k)],
                       k < N ? &schedule.refs[Z(k + 1)] : nullptr,
                       ws.R_WB.data(),
                       ws.foot_terrain.data(),
                       ws.p_WF.data()};
  const bool costs = sink.wants_costs();
  for (const auto& term : model.terms) {
    if (costs || term->is_constraint()) term->Evaluate(view, sink);
  }
}

double StageCost(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                 StageWorkspace& ws, OcpQp* qp) {
  if (qp) {
    GaussNewtonSink sink(model.settings.penalty, *qp, k, k == model.horizon());
    EvaluateTerms(model, schedule, it, k, ws, sink);
    return sink.cost;
  }
  CostSink sink(model.settings.penalty);
  EvaluateTerms(model, schedule, it, k, ws, sink);
  return sink.cost;
}

void LinearizeDynamics(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                       StageWorkspace& ws, OcpQp& qp, bool zero_all) {
  const int R = model.num_robots();
  const TeamDescription& team_ = model.team;
  const Terrain& terrain_ = model.terrain;
  const auto& contacts_ = schedule.contacts;
  PaperInputAt(model, it, k, ws.u_paper);
  DiscreteStepWithJacobians(team_, model.settings.dt, it.x[Z(k)], ws.u_paper, contacts_[Z(k)], ws.x_next, ws.jac);
  auto& A = qp.A[Z(k)];
  auto& B = qp.B[Z(k)];
  auto& b = qp.b[Z(k)];
  // Every block that may be nonzero (OcpProblem::FillStructure) is written below, the ones that
  // depend on the contact schedule in both cases (the other case zeroed); the rest of A and B, once
  // zero (zero_all), is never written, so a QP linearized before need not be zeroed again (for eight
  // robots A and B are 40 % of a linearization's memory traffic).
  if (zero_all) {
    A.setZero();
    B.setZero();
  }
  // Payload rows.
  A.block<12, 12>(0, 0) = ws.jac.dx0_dx0;
  for (int i = 1; i <= R; ++i) {
    const int ou = RobotInputOffset(i);
    const Mat12x30& J = ws.jac.dx0_dui[Z(i - 1)];
    for (int f = 0; f < kNumFeet; ++f) B.block<12, 3>(0, ou + kOcpForce + 3 * f) = J.middleCols<3>(InputForceIndex(f));
    B.block<12, 3>(0, ou + kOcpHandForce) = J.middleCols<3>(kInputHandForceIndex);
    B.block<12, 3>(0, ou + kOcpHandTorque) = J.middleCols<3>(kInputHandTorqueIndex);
  }
  b.segment<12>(0) << ws.x_next[0].p - it.x[Z(k + 1)][0].p, BoxMinus(ws.x_next[0].q, it.x[Z(k + 1)][0].q),
      ws.x_next[0].v - it.x[Z(k + 1)][0].v, ws.x_next[0].w - it.x[Z(k + 1)][0].w;
  // Robot rows.
  for (int i = 1; i <= R; ++i) {
    const int ox = RobotStateOffset(i), ou = RobotInputOffset(i);
    const Mat12x30& J = ws.jac.dxi_dui[Z(i - 1)];
    A.block<12, 12>(ox, 0) = ws.jac.dxi_dx0[Z(i - 1)];
    A.block<12, 12>(ox, ox) = ws.jac.dxi_dxi[Z(i - 1)];
    for (int f = 0; f < kNumFeet; ++f) {
      const ContactFlags& s = contacts_[Z(k)][Z(i - 1)];
      const Vec2& xy = it.feet[Z(k)][Z(i - 1)][Z(f)];
      B.block<12, 3>(ox, ou + kOcpForce + 3 * f) = J.middleCols<3>(InputForceIndex(f));
      if (s[Z(f)]) {
        // r_f = p_f(x, y) - p: chain rule into the foot state and the body position.
        TerrainPoint tp;
        terrain_.height->Evaluate(xy.x(), xy.y(), tp);
        const auto Jr = J.middleCols<3>(InputFootIndex(f));
        A.block<12, 2>(ox, RobotFootStateOffset(i, f)) = Jr * FootTangent(tp);
        A.block<12, 3>(ox, ox + kTangentP) -= Jr;
      } else {
        A.block<12, 2>(ox, RobotFootStateOffset(i, f)).setZero();
      }
      // Foot state: identity unless the foot touches down at k+1, then the landing input.
      const bool touchdown = !s[Z(f)] && contacts_[Z(k + 1)][Z(i - 1)][Z(f)];
      const int of = RobotFootStateOffset(i, f);
      if (touchdown) {
        B.block<2, 2>(of, ou + kOcpLanding + 2 * f).setIdentity();
        A.block<2, 2>(of, of).setZero();
      } else {
        A.block<2, 2>(of, of).setIdentity();
        B.block<2, 2>(of, ou + kOcpLanding + 2 * f).setZero();
      }
    }
    B.block<12, 3>(ox, ou + kOcpHandForce) = J.middleCols<3>(kInputHandForceIndex);
    B.block<12, 3>(ox, ou + kOcpHandTorque) = J.middleCols<3>(kInputHandTorqueIndex);
    const BodyState& pred = ws.x_next[Z(i)];
    const BodyState& nxt = it.x[Z(k + 1)][Z(i)];
    b.segment<12>(ox) << pred.p - nxt.p, BoxMinus(pred.q, nxt.q), pred.v - nxt.v, pred.w - nxt.w;
    b.segment<8>(ox + 12).setZero();  // foot states are rolled out exactly
  }
  // The orientation defect is Log(q_{k+1}^-1 q_pred): its derivative with respect to a right
  // perturbation of q_pred is JrInv(defect), which the Jacobians (taken at q_pred) still lack.
  for (int body = 0; body <= R; ++body) {
    const int o = body == 0 ? 0 : RobotStateOffset(body);
    const Mat3 jr_inv = InverseRightJacobianSo3(b.segment<3>(o + kTangentTheta));
    ws.rows_scratch.leftCols(A.cols()).noalias() = jr_inv * A.middleRows<3>(o + kTangentTheta);
    A.middleRows<3>(o + kTangentTheta) = ws.rows_scratch.leftCols(A.cols());
    ws.rows_scratch.leftCols(B.cols()).noalias() = jr_inv * B.middleRows<3>(o + kTangentTheta);
    B.middleRows<3>(o + kTangentTheta) = ws.rows_scratch.leftCols(B.cols());
  }
}

namespace {
/// Stage k's cost blocks (Q, q; R, S, r before N), which the sinks accumulate into.
void ZeroCostBlocks(OcpQp& qp, int k, int N) {
  qp.Q[Z(k)].setZero();
  qp.q[Z(k)].setZero();
  if (k == N) return;
  qp.R[Z(k)].setZero();
  qp.S[Z(k)].setZero();
  qp.r[Z(k)].setZero();
}
}  // namespace

double OcpProblem::Linearize(const OcpIterate& it, OcpQp& qp) {
  const int N = horizon();
  qp.x0.setZero();
  double cost = 0.0;
  // A and B of the QP this problem linearized last are zero outside the blocks LinearizeDynamics
  // writes; any other QP is zeroed first.
  const bool zero_all = &qp != last_qp_;
  last_qp_ = &qp;
  if (!pool_) {
    for (int k = 0; k <= N; ++k) {
      ZeroCostBlocks(qp, k, N);
      cost += StageCost(model_, schedule_, it, k, ws_, &qp);
      if (k < N) LinearizeDynamics(model_, schedule_, it, k, ws_, qp, zero_all);
    }
    return cost;
  }
  // Each stage writes only its own blocks of qp and its own cost entry; the sum below runs in stage
  // order, as the loop above, so the result is the same for any number of threads.
  auto stage = [&](int k, int worker) {
    StageWorkspace& ws = worker == 0 ? ws_ : worker_ws_[Z(worker - 1)];
    ZeroCostBlocks(qp, k, N);
    stage_cost_[Z(k)] = StageCost(model_, schedule_, it, k, ws, &qp);
    if (k < N) LinearizeDynamics(model_, schedule_, it, k, ws, qp, zero_all);
  };
  pool_->Run(N + 1, stage);
  for (int k = 0; k <= N; ++k) cost += stage_cost_[Z(k)];
  return cost;
}

double OcpProblem::LinearizeCost(const OcpIterate& it, OcpQp& qp) {
  const int N = horizon();
  double cost = 0.0;
  for (int k = 0; k <= N; ++k) {
    ZeroCostBlocks(qp, k, N);
    cost += StageCost(model_, schedule_, it, k, ws_, &qp);
  }
  return cost;
}

int OcpProblem::RefineCostModel(const OcpIterate& it, const OcpQpSolution& step, const double* trigger,
                                OcpQp& qp, double* model_at_step) {
  const int N = horizon();
  int predicted = 0;
  double model = 0.0;
  for (int k = 0; k <= N; ++k) {
    ZeroCostBlocks(qp, k, N);
    GaussNewtonSink sink(model_.settings.penalty, qp, k, k == N);
    sink.Predict(&step.x[Z(k)], k < N ? &step.u[Z(k)] : nullptr, trigger);
    EvaluateTerms(model_, schedule_, it, k, ws_, sink);
    predicted += sink.predicted_violations;
    model += sink.model_at_step;
  }
  if (model_at_step) *model_at_step = model;
  return predicted;
}

void OcpProblem::FillStructure(OcpQp& qp) const {
  const int N = horizon(), R = num_robots();
  for (int k = 0; k < N; ++k) {
    auto& A = qp.A[Z(k)];
    auto& B = qp.B[Z(k)];
    A.setZero();
    B.setZero();
    A.block<12, 12>(0, 0).setOnes();
    for (int i = 1; i <= R; ++i) {
      const int ox = RobotStateOffset(i), ou = RobotInputOffset(i);
      A.block(ox, 0, 12, 12).setOnes();                  // robot on the payload
      A.block(ox, ox, 12, kRobotStateDim).setOnes();     // robot on itself and its feet
      A.block(ox + 12, ox + 12, 2 * kNumFeet, 2 * kNumFeet).diagonal().setOnes();  // feet hold
      B.block(0, ou, 12, 12).setOnes();                   // payload on the robot's wrench
      B.block(0, ou + kOcpHandForce, 12, 6).setOnes();
      B.block(ox, ou, 12, 12).setOnes();                  // robot on its forces
      B.block(ox, ou + kOcpHandForce, 12, 6).setOnes();
      B.block(ox + 12, ou + kOcpLanding, 2 * kNumFeet, 2 * kNumFeet).diagonal().setOnes();  // landing
    }
  }
}

double OcpProblem::Cost(const OcpIterate& it) {
  double cost = 0.0;
  for (int k = 0; k <= horizon(); ++k) cost += StageCost(model_, schedule_, it, k, ws_, nullptr);
  return cost;
}

void OcpProblem::Defects(const OcpIterate& it, double& l1, double& max_abs) {
  l1 = 0.0;
  max_abs = 0.0;
  const int R = num_robots();
  for (int k = 0; k < horizon(); ++k) {
    PaperInput(it, k, ws_.u_paper);
    DiscreteStep(model_.team, model_.settings.dt, it.x[Z(k)], ws_.u_paper, schedule_.contacts[Z(k)], ws_.x_next);
    for (int b = 0; b <= R; ++b) {
      const BodyState& pred = ws_.x_next[Z(b)];
      const BodyState& nxt = it.x[Z(k + 1)][Z(b)];
      Eigen::Matrix<double, 12, 1> d;
      d << pred.p - nxt.p, BoxMinus(pred.q, nxt.q), pred.v - nxt.v, pred.w - nxt.w;
      l1 += d.lpNorm<1>();
      max_abs = std::max(max_abs, d.lpNorm<Eigen::Infinity>());
    }
  }
}

void OcpProblem::Retract(const OcpIterate& it, const OcpQpSolution& step, double alpha, OcpIterate& out) const {
  const int N = horizon(), R = num_robots();
  for (int k = 0; k <= N; ++k) {
    const VectorXd& dx = step.x[Z(k)];
    for (int b = 0; b <= R; ++b) {
      const int o = b == 0 ? 0 : RobotStateOffset(b);
      const BodyState& src = it.x[Z(k)][Z(b)];
      BodyState& dst = out.x[Z(k)][Z(b)];
      dst.p = src.p + alpha * dx.segment<3>(o + kTangentP);
      dst.q = src.q * QuatExp(alpha * dx.segment<3>(o + kTangentTheta));
      dst.v = src.v + alpha * dx.segment<3>(o + kTangentV);
      dst.w = src.w + alpha * dx.segment<3>(o + kTangentOmega);
    }
    if (k == 0) out.feet[0] = it.feet[0];
    if (k == N) break;
    const VectorXd& du = step.u[Z(k)];
    for (int i = 1; i <= R; ++i) {
      const int ou = RobotInputOffset(i);
      const RobotOcpInput& src = it.u[Z(k)][Z(i - 1)];
      RobotOcpInput& dst = out.u[Z(k)][Z(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        dst.f_W[Z(f)] = src.f_W[Z(f)] + alpha * du.segment<3>(ou + kOcpForce + 3 * f);
        dst.land_W[Z(f)] = src.land_W[Z(f)] + alpha * du.segment<2>(ou + kOcpLanding + 2 * f);
      }
      dst.f_h = src.f_h + alpha * du.segment<3>(ou + kOcpHandForce);
      dst.tau_h = src.tau_h + alpha * du.segment<3>(ou + kOcpHandTorque);
    }
  }
  RollOutFeet(out);
}

void OcpProblem::Violations(const OcpIterate& it, double* v) {
  for (int c = 0; c < kNumConstraintKinds; ++c) v[c] = 0.0;
  auto upd = [&](ConstraintKind kind, double h) {
    double& slot = v[static_cast<int>(kind)];
    slot = std::max(slot, h);
  };
  double l1 = 0.0, mx = 0.0;
  Defects(it, l1, mx);
  upd(ConstraintKind::kDynamics, mx);
  // The inequalities: the same residuals as the cost.
  ViolationSink sink;
  const int N = horizon(), R = num_robots();
  for (int k = 0; k <= N; ++k) EvaluateTerms(model_, schedule_, it, k, ws_, sink);
  for (int f = 0; f < kNumPenaltyFamilies; ++f) upd(KindOf(static_cast<PenaltyFamily>(f)), sink.max_h[Z(f)]);
  // (6) and (7) from the paper's inputs: p_{k,f} = p_k + r_{k,f}.
  for (int k = 0; k <= N; ++k) {
    PaperInput(it, k, ws_.u_paper);
    for (int i = 1; i <= R; ++i) {
      const BodyState& xi = it.x[Z(k)][Z(i)];
      for (int f = 0; f < kNumFeet; ++f) {
        const bool s = schedule_.contacts[Z(k)][Z(i - 1)][Z(f)];
        const bool s_prev =
            k == 0 ? schedule_.contacts_before[Z(i - 1)][Z(f)] : schedule_.contacts[Z(k - 1)][Z(i - 1)][Z(f)];
        if (!s) continue;
        const Vec3 p_foot = xi.p + ws_.u_paper[Z(i - 1)].r_W[Z(f)];
        if (!s_prev) {
          upd(ConstraintKind::kTouchdown, std::abs(p_foot.z() - model_.terrain.height->Height(p_foot.x(), p_foot.y())));  // (6)
        } else if (k > 0) {
          upd(ConstraintKind::kStance, (FootWorld(it.feet[Z(k - 1)][Z(i - 1)][Z(f)]) - p_foot).lpNorm<Eigen::Infinity>());  // (7)
        }
      }
    }
  }
}

}  // namespace caravan
