#include "caravan/ocp/problem.hpp"

#include <algorithm>
#include <cmath>

#include "caravan/ocp/penalty.hpp"

namespace caravan {
namespace {

constexpr int kP = 0, kTh = 3, kV = 6, kW = 9;

inline size_t Z(int i) { return static_cast<size_t>(i); }

/// Gradient of a scalar term over a few variable groups of one stage.
struct ScalarGrad {
  static constexpr int kMax = 8;
  int n = 0;
  std::array<int, kMax> off{};
  std::array<int, kMax> len{};
  std::array<bool, kMax> is_u{};
  std::array<Vec3, kMax> v = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                              Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  void Clear() { n = 0; }
  void Add(bool u, int offset, const Vec3& g) { Push(u, offset, 3, g); }
  void Add2(bool u, int offset, const Vec2& g) { Push(u, offset, 2, Vec3(g.x(), g.y(), 0.0)); }
  void Push(bool u, int offset, int length, const Vec3& g) {
    off[Z(n)] = offset;
    len[Z(n)] = length;
    is_u[Z(n)] = u;
    v[Z(n)] = g;
    ++n;
  }
};

/// Adds d1 * grad and d2 * grad grad' into the stage blocks (Gauss-Newton model of S(h)).
void AccumulateScalar(const ScalarGrad& g, double d1, double d2, OcpQp& qp, int k, bool terminal) {
  for (int a = 0; a < g.n; ++a) {
    const int la = g.len[Z(a)];
    if (g.is_u[Z(a)]) {
      if (terminal) continue;
      qp.r[Z(k)].segment(g.off[Z(a)], la) += d1 * g.v[Z(a)].head(la);
    } else {
      qp.q[Z(k)].segment(g.off[Z(a)], la) += d1 * g.v[Z(a)].head(la);
    }
    if (d2 == 0.0) continue;
    for (int b = 0; b < g.n; ++b) {
      const int lb = g.len[Z(b)];
      const auto outer = (d2 * g.v[Z(a)].head(la) * g.v[Z(b)].head(lb).transpose()).eval();
      if (!g.is_u[Z(a)] && !g.is_u[Z(b)]) {
        qp.Q[Z(k)].block(g.off[Z(a)], g.off[Z(b)], la, lb) += outer;
      } else if (terminal) {
        continue;
      } else if (g.is_u[Z(a)] && g.is_u[Z(b)]) {
        qp.R[Z(k)].block(g.off[Z(a)], g.off[Z(b)], la, lb) += outer;
      } else if (g.is_u[Z(a)]) {
        qp.S[Z(k)].block(g.off[Z(a)], g.off[Z(b)], la, lb) += outer;
      }
    }
  }
}

/// d(x, y, z_g(x, y)) / d(x, y).
inline Mat32 FootTangent(const TerrainPoint& tp) {
  Mat32 t;
  t << 1.0, 0.0, 0.0, 1.0, tp.dz.x(), tp.dz.y();
  return t;
}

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
    case ConstraintKind::kCount: break;
  }
  return "unknown";
}

void OcpProblem::Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings) {
  team_ = team;
  terrain_ = terrain;
  settings_ = settings;
  const int N = settings.horizon, R = team.num_robots();
  const int nx = kBodyTangentDim + kRobotStateDim * R, nu = kRobotOcpInputDim * R;
  dims_.nx.assign(Z(N + 1), nx);
  dims_.nu.assign(Z(N), nu);
  contacts_.assign(Z(N + 1), TeamContacts(Z(R), ContactFlags{true, true, true, true}));
  contacts_before_.assign(Z(R), ContactFlags{true, true, true, true});
  refs_.assign(Z(N + 1), StageReference{TeamState(Z(R + 1)), std::vector<std::array<Vec3, kNumFeet>>(Z(R))});
  x_next_.assign(Z(R + 1), BodyState{});
  u_paper_.assign(Z(R), RobotInput{});
  jac_.Resize(R);
  rows_scratch_.resize(3, std::max(nx, nu));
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
        const bool touchdown = !contacts_[Z(k)][Z(i)][Z(f)] && contacts_[Z(k + 1)][Z(i)][Z(f)];
        it.feet[Z(k + 1)][Z(i)][Z(f)] = touchdown ? it.u[Z(k)][Z(i)].land_W[Z(f)] : it.feet[Z(k)][Z(i)][Z(f)];
      }
    }
  }
}

void OcpProblem::PaperInput(const OcpIterate& it, int k, TeamInput& u) const {
  const int R = num_robots();
  const int ku = std::min(k, horizon() - 1);
  for (int i = 1; i <= R; ++i) {
    const RobotOcpInput& ui = it.u[Z(ku)][Z(i - 1)];
    RobotInput& out = u[Z(i - 1)];
    const Vec3& p = it.x[Z(k)][Z(i)].p;
    for (int f = 0; f < kNumFeet; ++f) {
      out.f_W[Z(f)] = ui.f_W[Z(f)];
      out.r_W[Z(f)] = FootWorld(it.feet[Z(k)][Z(i - 1)][Z(f)]) - p;
    }
    out.f_h = ui.f_h;
    out.tau_h = ui.tau_h;
  }
}

double OcpProblem::StageCost(const OcpIterate& it, int k, OcpQp* qp) {
  const int N = horizon(), R = num_robots();
  const bool terminal = k == N;
  const auto& w = settings_.weights;
  const auto& cs = settings_.constraints;
  const auto& pen = settings_.penalty;
  const TeamState& x = it.x[Z(k)];
  const StageReference& ref = refs_[Z(k)];
  const double stage_scale = terminal ? w.wN : 1.0;
  double cost = 0.0;

  // (12a)-(12d) tracking of every body, payload weighted by w^0; the terminal cost by w_N.
  for (int b = 0; b <= R; ++b) {
    const double scale = stage_scale * (b == 0 ? w.w0 : 1.0);
    const BodyState& xb = x[Z(b)];
    const BodyState& rb = ref.x[Z(b)];
    const int o = b == 0 ? 0 : RobotStateOffset(b);
    const Vec3 ep = xb.p - rb.p, ev = xb.v - rb.v, ew = xb.w - rb.w;
    // (12b) sign-invariant orientation distance: min(|q - q*|^2, |q + q*|^2).
    const Vec4 qc = QuatToWxyz(xb.q), qr = QuatToWxyz(rb.q);
    const Vec4 eq = (qc - qr).squaredNorm() <= (qc + qr).squaredNorm() ? Vec4(qc - qr) : Vec4(qc + qr);
    cost += scale * (ep.dot(w.W_p.cwiseProduct(ep)) + w.w_q * eq.squaredNorm() +
                     ev.dot(w.W_pdot.cwiseProduct(ev)) + ew.dot(w.W_omega.cwiseProduct(ew)));
    if (qp) {
      auto& Q = qp->Q[Z(k)];
      auto& q = qp->q[Z(k)];
      Q.diagonal().segment<3>(o + kP) += 2.0 * scale * w.W_p;
      q.segment<3>(o + kP) += 2.0 * scale * w.W_p.cwiseProduct(ep);
      const Eigen::Matrix<double, 4, 3> J = QuatRightPerturbationJacobian(xb.q);
      Q.block<3, 3>(o + kTh, o + kTh) += 2.0 * scale * w.w_q * J.transpose() * J;
      q.segment<3>(o + kTh) += 2.0 * scale * w.w_q * J.transpose() * eq;
      Q.diagonal().segment<3>(o + kV) += 2.0 * scale * w.W_pdot;
      q.segment<3>(o + kV) += 2.0 * scale * w.W_pdot.cwiseProduct(ev);
      Q.diagonal().segment<3>(o + kW) += 2.0 * scale * w.W_omega;
      q.segment<3>(o + kW) += 2.0 * scale * w.W_omega.cwiseProduct(ew);
    }
  }

  ScalarGrad g;
  auto add_penalty = [&](double h, PenaltyFamily family) {
    const PenaltyValue s = Penalty(h, pen[family]);
    cost += s.value;
    if (qp && s.d1 != 0.0) AccumulateScalar(g, s.d1, s.d2, *qp, k, terminal);
  };

  const BodyState& x0 = x[0];
  const Mat3 R0 = x0.q.toRotationMatrix();
  for (int i = 1; i <= R; ++i) {
    const RobotDescription& robot = team_.robots[Z(i - 1)];
    const BodyState& xi = x[Z(i)];
    const Mat3 Ri = xi.q.toRotationMatrix();
    const int ox = RobotStateOffset(i);
    const int ou = RobotInputOffset(i);
    const ContactFlags& s = contacts_[Z(k)][Z(i - 1)];

    // (8b) arm reach: |r_h - R shoulder| - l_h <= 0, r_h = p0 + R0 a - p.
    if (cs.arm_reach) {
      const Vec3& a = team_.payload.handles[Z(i - 1)].p_B0;
      const Vec3 v = x0.p + R0 * a - xi.p - Ri * robot.shoulder_B;
      const double n = v.norm();
      if (n > 1e-9) {
        const Vec3 e = v / n;
        g.Clear();
        g.Add(false, kP, e);
        g.Add(false, kTh, (-R0 * Skew(a)).transpose() * e);
        g.Add(false, ox + kP, -e);
        g.Add(false, ox + kTh, (Ri * Skew(robot.shoulder_B)).transpose() * e);
        add_penalty(n - robot.arm_reach, PenaltyFamily::kArmReach);  // (8b)
      }
    }

    for (int f = 0; f < kNumFeet; ++f) {
      const Vec2& foot_xy = it.feet[Z(k)][Z(i - 1)][Z(f)];
      TerrainPoint tp;
      terrain_.height->Evaluate(foot_xy.x(), foot_xy.y(), tp);
      const Vec3 foot = Vec3(foot_xy.x(), foot_xy.y(), tp.z);
      const Mat32 T = FootTangent(tp);
      const int of = RobotFootStateOffset(i, f);

      if (!terminal) {
        // (13a) force regularization of every foot; landing inputs toward the next reference foothold.
        // A swing foot's force enters no dynamics and no constraint, so its optimum is 0 for any
        // weight; a unit weight (instead of W_f ~ 1e-8) keeps the QP well conditioned.
        const Vec3& force = it.u[Z(k)][Z(i - 1)].f_W[Z(f)];
        const Vec3 w_force = s[Z(f)] ? w.W_f : Vec3::Ones();
        cost += force.dot(w_force.cwiseProduct(force));
        const Vec2 land_err = it.u[Z(k)][Z(i - 1)].land_W[Z(f)] - refs_[Z(k + 1)].foothold[Z(i - 1)][Z(f)].head<2>();
        const Vec2 w_land = w.W_r.head<2>();
        cost += land_err.dot(w_land.cwiseProduct(land_err));
        if (qp) {
          qp->R[Z(k)].diagonal().segment<3>(ou + kOcpForce + 3 * f) += 2.0 * w_force;
          qp->r[Z(k)].segment<3>(ou + kOcpForce + 3 * f) += 2.0 * w_force.cwiseProduct(force);
          qp->R[Z(k)].diagonal().segment<2>(ou + kOcpLanding + 2 * f) += 2.0 * w_land;
          qp->r[Z(k)].segment<2>(ou + kOcpLanding + 2 * f) += 2.0 * w_land.cwiseProduct(land_err);
        }
      }
      if (!s[Z(f)]) continue;  // the remaining terms concern stance feet

      // (13a) foothold: |(p_f - p) - r*|^2_{W_r}, with r* from the reference hip projection.
      if (!terminal) {
        const Vec3 r_star = ref.foothold[Z(i - 1)][Z(f)] - ref.x[Z(i)].p;
        const Vec3 e = foot - xi.p - r_star;
        cost += e.dot(w.W_r.cwiseProduct(e));
        if (qp) {
          const Mat3 W = w.W_r.asDiagonal();
          auto& Q = qp->Q[Z(k)];
          Q.block<3, 3>(ox + kP, ox + kP) += 2.0 * W;
          Q.block<3, 2>(ox + kP, of) -= 2.0 * W * T;
          Q.block<2, 3>(of, ox + kP) -= 2.0 * T.transpose() * W;
          Q.block<2, 2>(of, of) += 2.0 * T.transpose() * W * T;
          qp->q[Z(k)].segment<3>(ox + kP) -= 2.0 * W * e;
          qp->q[Z(k)].segment<2>(of) += 2.0 * T.transpose() * W * e;
        }
      }

      // (8a) leg reach: |p_f - p - R hip| - l_f <= 0.
      if (cs.leg_reach) {
        const Vec3& hip = robot.hip_B[Z(f)];
        const Vec3 v = foot - xi.p - Ri * hip;
        const double n = v.norm();
        if (n > 1e-9) {
          const Vec3 e = v / n;
          g.Clear();
          g.Add(false, ox + kP, -e);
          g.Add(false, ox + kTh, (Ri * Skew(hip)).transpose() * e);
          g.Add2(false, of, T.transpose() * e);
          add_penalty(n - robot.leg_reach, PenaltyFamily::kLegReach);  // (8a)
        }
      }

      // (11) ditches and convex allowed regions on the stance foot.
      if (cs.ditches) {
        for (const Ditch& d : terrain_.ditches) {
          const double h = d.Constraint(foot.x(), foot.y());
          if (h <= -pen[PenaltyFamily::kDitch].eps) continue;
          g.Clear();
          g.Add2(false, of, d.ConstraintGradient(foot.x(), foot.y()));
          add_penalty(h, PenaltyFamily::kDitch);  // (11)
        }
      }
      if (cs.regions && !terrain_.allowed_regions.empty()) {
        const int r = terrain_.NearestRegion(foot);
        for (const HalfSpace& face : terrain_.allowed_regions[Z(r)].faces) {
          const double na = face.a.norm();
          const double h = (face.a.dot(foot) + face.b) / na;
          if (h <= -pen[PenaltyFamily::kRegion].eps) continue;
          g.Clear();
          g.Add2(false, of, T.transpose() * face.a / na);
          add_penalty(h, PenaltyFamily::kRegion);  // half-space a'p + b <= 0
        }
      }

      if (terminal) continue;
      const Vec3& force = it.u[Z(k)][Z(i - 1)].f_W[Z(f)];
      const int oforce = ou + kOcpForce + 3 * f;
      // (9) unilateral: -f . n <= 0.
      if (cs.unilateral) {
        g.Clear();
        g.Add(true, oforce, -tp.normal);
        g.Add2(false, of, -(tp.dnormal.transpose() * force));
        add_penalty(-force.dot(tp.normal), PenaltyFamily::kUnilateral);  // (9)
      }
      // (10) friction pyramid: +-f . t - mu f . n <= 0 for t in {t_xz, t_yz}.
      if (cs.friction) {
        const double mu = settings_.mu;
        for (int dir = 0; dir < 2; ++dir) {
          const Vec3& t = dir == 0 ? tp.t_xz : tp.t_yz;
          const Mat32& dt = dir == 0 ? tp.dt_xz : tp.dt_yz;
          for (double sign : {1.0, -1.0}) {
            g.Clear();
            g.Add(true, oforce, sign * t - mu * tp.normal);
            g.Add2(false, of, (sign * dt - mu * tp.dnormal).transpose() * force);
            add_penalty(sign * force.dot(t) - mu * force.dot(tp.normal), PenaltyFamily::kFriction);  // (10a), (10b)
          }
        }
      }
    }

    if (!terminal) {
      // (13b) hand wrench regularization.
      const RobotOcpInput& ui = it.u[Z(k)][Z(i - 1)];
      cost += ui.f_h.dot(w.W_f.cwiseProduct(ui.f_h)) + ui.tau_h.dot(w.W_tau.cwiseProduct(ui.tau_h));
      if (qp) {
        qp->R[Z(k)].diagonal().segment<3>(ou + kOcpHandForce) += 2.0 * w.W_f;
        qp->r[Z(k)].segment<3>(ou + kOcpHandForce) += 2.0 * w.W_f.cwiseProduct(ui.f_h);
        qp->R[Z(k)].diagonal().segment<3>(ou + kOcpHandTorque) += 2.0 * w.W_tau;
        qp->r[Z(k)].segment<3>(ou + kOcpHandTorque) += 2.0 * w.W_tau.cwiseProduct(ui.tau_h);
      }
    }
  }
  return cost;
}

double OcpProblem::Linearize(const OcpIterate& it, OcpQp& qp) {
  const int N = horizon(), R = num_robots();
  qp.x0.setZero();
  double cost = 0.0;
  for (int k = 0; k <= N; ++k) {
    qp.Q[Z(k)].setZero();
    qp.q[Z(k)].setZero();
    if (k < N) {
      qp.R[Z(k)].setZero();
      qp.S[Z(k)].setZero();
      qp.r[Z(k)].setZero();
    }
    cost += StageCost(it, k, &qp);
  }
  for (int k = 0; k < N; ++k) {
    PaperInput(it, k, u_paper_);
    DiscreteStepWithJacobians(team_, settings_.dt, it.x[Z(k)], u_paper_, contacts_[Z(k)], x_next_, jac_);
    auto& A = qp.A[Z(k)];
    auto& B = qp.B[Z(k)];
    auto& b = qp.b[Z(k)];
    A.setZero();
    B.setZero();
    // Payload rows.
    A.block<12, 12>(0, 0) = jac_.dx0_dx0;
    for (int i = 1; i <= R; ++i) {
      const int ou = RobotInputOffset(i);
      const Mat12x30& J = jac_.dx0_dui[Z(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) B.block<12, 3>(0, ou + kOcpForce + 3 * f) = J.middleCols<3>(InputForceIndex(f));
      B.block<12, 3>(0, ou + kOcpHandForce) = J.middleCols<3>(kInputHandForceIndex);
      B.block<12, 3>(0, ou + kOcpHandTorque) = J.middleCols<3>(kInputHandTorqueIndex);
    }
    b.segment<12>(0) << x_next_[0].p - it.x[Z(k + 1)][0].p, BoxMinus(x_next_[0].q, it.x[Z(k + 1)][0].q),
        x_next_[0].v - it.x[Z(k + 1)][0].v, x_next_[0].w - it.x[Z(k + 1)][0].w;
    // Robot rows.
    for (int i = 1; i <= R; ++i) {
      const int ox = RobotStateOffset(i), ou = RobotInputOffset(i);
      const Mat12x30& J = jac_.dxi_dui[Z(i - 1)];
      A.block<12, 12>(ox, 0) = jac_.dxi_dx0[Z(i - 1)];
      A.block<12, 12>(ox, ox) = jac_.dxi_dxi[Z(i - 1)];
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
          A.block<12, 3>(ox, ox + kP) -= Jr;
        }
        // Foot state: identity unless the foot touches down at k+1, then the landing input.
        const bool touchdown = !s[Z(f)] && contacts_[Z(k + 1)][Z(i - 1)][Z(f)];
        const int of = RobotFootStateOffset(i, f);
        if (touchdown) {
          B.block<2, 2>(of, ou + kOcpLanding + 2 * f).setIdentity();
        } else {
          A.block<2, 2>(of, of).setIdentity();
        }
      }
      B.block<12, 3>(ox, ou + kOcpHandForce) = J.middleCols<3>(kInputHandForceIndex);
      B.block<12, 3>(ox, ou + kOcpHandTorque) = J.middleCols<3>(kInputHandTorqueIndex);
      const BodyState& pred = x_next_[Z(i)];
      const BodyState& nxt = it.x[Z(k + 1)][Z(i)];
      b.segment<12>(ox) << pred.p - nxt.p, BoxMinus(pred.q, nxt.q), pred.v - nxt.v, pred.w - nxt.w;
      b.segment<8>(ox + 12).setZero();  // foot states are rolled out exactly
    }
    // The orientation defect is Log(q_{k+1}^-1 q_pred): its derivative with respect to a right
    // perturbation of q_pred is JrInv(defect), which the Jacobians (taken at q_pred) still lack.
    for (int body = 0; body <= R; ++body) {
      const int o = body == 0 ? 0 : RobotStateOffset(body);
      const Mat3 jr_inv = InverseRightJacobianSo3(b.segment<3>(o + kTh));
      rows_scratch_.leftCols(A.cols()).noalias() = jr_inv * A.middleRows<3>(o + kTh);
      A.middleRows<3>(o + kTh) = rows_scratch_.leftCols(A.cols());
      rows_scratch_.leftCols(B.cols()).noalias() = jr_inv * B.middleRows<3>(o + kTh);
      B.middleRows<3>(o + kTh) = rows_scratch_.leftCols(B.cols());
    }
  }
  return cost;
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
  for (int k = 0; k <= horizon(); ++k) cost += StageCost(it, k, nullptr);
  return cost;
}

void OcpProblem::Defects(const OcpIterate& it, double& l1, double& max_abs) {
  l1 = 0.0;
  max_abs = 0.0;
  const int R = num_robots();
  for (int k = 0; k < horizon(); ++k) {
    PaperInput(it, k, u_paper_);
    DiscreteStep(team_, settings_.dt, it.x[Z(k)], u_paper_, contacts_[Z(k)], x_next_);
    for (int b = 0; b <= R; ++b) {
      const BodyState& pred = x_next_[Z(b)];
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
      dst.p = src.p + alpha * dx.segment<3>(o + kP);
      dst.q = src.q * QuatExp(alpha * dx.segment<3>(o + kTh));
      dst.v = src.v + alpha * dx.segment<3>(o + kV);
      dst.w = src.w + alpha * dx.segment<3>(o + kW);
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
  const int N = horizon(), R = num_robots();
  for (int k = 0; k <= N; ++k) {
    PaperInput(it, k, u_paper_);
    const TeamState& x = it.x[Z(k)];
    const Mat3 R0 = x[0].q.toRotationMatrix();
    for (int i = 1; i <= R; ++i) {
      const RobotDescription& robot = team_.robots[Z(i - 1)];
      const BodyState& xi = x[Z(i)];
      const Mat3 Ri = xi.q.toRotationMatrix();
      const Vec3 v_arm = x[0].p + R0 * team_.payload.handles[Z(i - 1)].p_B0 - xi.p - Ri * robot.shoulder_B;
      upd(ConstraintKind::kArmReach, v_arm.norm() - robot.arm_reach);  // (8b)
      for (int f = 0; f < kNumFeet; ++f) {
        const bool s = contacts_[Z(k)][Z(i - 1)][Z(f)];
        const bool s_prev = k == 0 ? contacts_before_[Z(i - 1)][Z(f)] : contacts_[Z(k - 1)][Z(i - 1)][Z(f)];
        if (!s) continue;
        // p_{k,f} = p_k + r_{k,f}: the paper's foot position, from the paper's inputs.
        const Vec3 p_foot = xi.p + u_paper_[Z(i - 1)].r_W[Z(f)];
        TerrainPoint tp;
        terrain_.height->Evaluate(p_foot.x(), p_foot.y(), tp);
        if (!s_prev) upd(ConstraintKind::kTouchdown, std::abs(p_foot.z() - tp.z));  // (6)
        if (s_prev && k > 0) {
          const Vec3 prev = it.x[Z(k - 1)][Z(i)].p + (FootWorld(it.feet[Z(k - 1)][Z(i - 1)][Z(f)]) - it.x[Z(k - 1)][Z(i)].p);
          upd(ConstraintKind::kStance, (prev - p_foot).lpNorm<Eigen::Infinity>());  // (7)
        }
        upd(ConstraintKind::kLegReach, (p_foot - xi.p - Ri * robot.hip_B[Z(f)]).norm() - robot.leg_reach);
        for (const Ditch& d : terrain_.ditches) upd(ConstraintKind::kDitch, d.Constraint(p_foot.x(), p_foot.y()));
        if (!terrain_.allowed_regions.empty()) {
          const int r = terrain_.NearestRegion(p_foot);
          upd(ConstraintKind::kRegion, terrain_.allowed_regions[Z(r)].SignedDistance(p_foot));
        }
        if (k < N) {
          const Vec3& force = it.u[Z(k)][Z(i - 1)].f_W[Z(f)];
          const double fn = force.dot(tp.normal);
          upd(ConstraintKind::kUnilateral, -fn);
          upd(ConstraintKind::kFriction, std::abs(force.dot(tp.t_xz)) - settings_.mu * fn);
          upd(ConstraintKind::kFriction, std::abs(force.dot(tp.t_yz)) - settings_.mu * fn);
        }
      }
    }
  }
}

}  // namespace caravan
