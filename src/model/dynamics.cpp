#include "caravan/model/dynamics.hpp"

namespace caravan {
namespace {

// Tangent-layout offsets within one body's 12-vector.
constexpr int kP = 0, kTh = 3, kV = 6, kW = 9;

inline const HandAttachment& Handle(const TeamDescription& team, int robot) {
  return team.payload.handles[static_cast<size_t>(robot - 1)];
}
inline const RobotDescription& Robot(const TeamDescription& team, int robot) {
  return team.robots[static_cast<size_t>(robot - 1)];
}

// World-frame wrench about robot i's CoM from its feet and hand: the bracket of (2b).
Vec3 RobotTorqueW(const RobotInput& u, const ContactFlags& s, const Vec3& r_h) {
  Vec3 tau = u.tau_h + r_h.cross(u.f_h);
  for (int f = 0; f < kNumFeet; ++f) {
    if (s[static_cast<size_t>(f)]) tau += u.r_W[static_cast<size_t>(f)].cross(u.f_W[static_cast<size_t>(f)]);
  }
  return tau;
}
Vec3 RobotForceW(const RobotInput& u, const ContactFlags& s) {
  Vec3 f = u.f_h;
  for (int k = 0; k < kNumFeet; ++k) {
    if (s[static_cast<size_t>(k)]) f += u.f_W[static_cast<size_t>(k)];
  }
  return f;
}

// Orientation step (4b) and its output tangent: q' = q Exp(h w').
inline Quat LieStep(const Quat& q, const Vec3& w_next, double dt) { return q * QuatExp(w_next * dt); }

}  // namespace

void StepJacobians::Resize(int num_robots) {
  const auto n = static_cast<size_t>(num_robots);
  dx0_dui.assign(n, Mat12x30::Zero());
  dxi_dxi.assign(n, Mat12::Zero());
  dxi_dx0.assign(n, Mat12::Zero());
  dxi_dui.assign(n, Mat12x30::Zero());
  dx0_dx0.setZero();
}

Vec3 HandPosition(const TeamDescription& team, int robot, const BodyState& x0, const BodyState& xi) {
  // The hand sits at the handle: p^i + r_h^i = p^0 + R^0 p_B0.
  return x0.p + x0.q * Handle(team, robot).p_B0 - xi.p;
}

namespace {

// (2a), (2b): robot i's accelerations, with an optional extra wrench about its CoM (world frame).
BodyAcceleration RobotAcceleration(const TeamDescription& team, int i, const BodyState& x0,
                                   const BodyState& xi, const RobotInput& ui, const ContactFlags& s,
                                   const Vec3& extra_force_W, const Vec3& extra_torque_W) {
  const auto& robot = Robot(team, i);
  const Vec3 r_h = HandPosition(team, i, x0, xi);
  BodyAcceleration acc;
  acc.a = (RobotForceW(ui, s) + extra_force_W) / robot.mass + team.gravity;  // (2a)
  acc.wdot = robot.inertia.ldlt().solve(                                     // (2b)
      -xi.w.cross(robot.inertia * xi.w) + xi.q.conjugate() * (RobotTorqueW(ui, s, r_h) + extra_torque_W));
  return acc;
}

// (3a), (3b): the payload's accelerations under the hands' reactions and an optional extra wrench.
BodyAcceleration PayloadAcceleration(const TeamDescription& team, const TeamState& x, const TeamInput& u,
                                     const Vec3& extra_force_W, const Vec3& extra_torque_W) {
  const auto& pl = team.payload;
  const BodyState& x0 = x[0];
  Vec3 f_W = Vec3::Zero();  // sum of the hand wrenches, as they act on the robots
  Vec3 tau_W = Vec3::Zero();
  for (int i = 1; i <= team.num_robots(); ++i) {
    const RobotInput& ui = u[static_cast<size_t>(i - 1)];
    f_W += ui.f_h;
    tau_W += ui.tau_h + (x0.q * Handle(team, i).p_B0).cross(ui.f_h);
  }
  BodyAcceleration acc;
  acc.a = (extra_force_W - f_W) / pl.mass + team.gravity;  // (3a)
  acc.wdot = pl.inertia.ldlt().solve(                      // (3b)
      -x0.w.cross(pl.inertia * x0.w) + x0.q.conjugate() * (extra_torque_W - tau_W));
  return acc;
}

// (4a)-(4d): velocities first, then positions with the new velocities.
void LieEulerStep(const BodyState& x, const BodyAcceleration& acc, double dt, BodyState& x_next) {
  x_next.v = x.v + dt * acc.a;            // (4c)
  x_next.w = x.w + dt * acc.wdot;         // (4d)
  x_next.p = x.p + dt * x_next.v;         // (4a)
  x_next.q = LieStep(x.q, x_next.w, dt);  // (4b)
}

}  // namespace

void ContinuousDynamics(const TeamDescription& team, const TeamState& x, const TeamInput& u,
                        const TeamContacts& contacts, std::vector<BodyAcceleration>& acc,
                        const std::vector<Vec3>* extra_force_W, const std::vector<Vec3>* extra_torque_W) {
  auto extra = [](const std::vector<Vec3>* v, int body) {
    return v ? (*v)[static_cast<size_t>(body)] : Vec3::Zero().eval();
  };
  for (int i = 1; i <= team.num_robots(); ++i) {
    acc[static_cast<size_t>(i)] = RobotAcceleration(
        team, i, x[0], x[static_cast<size_t>(i)], u[static_cast<size_t>(i - 1)],
        contacts[static_cast<size_t>(i - 1)], extra(extra_force_W, i), extra(extra_torque_W, i));
  }
  acc[0] = PayloadAcceleration(team, x, u, extra(extra_force_W, 0), extra(extra_torque_W, 0));
}

void DiscreteStep(const TeamDescription& team, double dt, const TeamState& x, const TeamInput& u,
                  const TeamContacts& contacts, TeamState& x_next) {
  const Vec3 zero = Vec3::Zero();
  // The estimated external forces (constant: no state or input derivative), when the team has them.
  const bool external = !team.external_force_W.empty();
  for (int i = 1; i <= team.num_robots(); ++i) {
    const auto k = static_cast<size_t>(i);
    const Vec3& f_ext = external ? team.external_force_W[k] : zero;
    LieEulerStep(x[k], RobotAcceleration(team, i, x[0], x[k], u[k - 1], contacts[k - 1], f_ext, zero), dt,
                 x_next[k]);
  }
  LieEulerStep(x[0], PayloadAcceleration(team, x, u, external ? team.external_force_W[0] : zero, zero), dt,
               x_next[0]);
}

void DiscreteStepWithJacobians(const TeamDescription& team, double dt, const TeamState& x, const TeamInput& u,
                               const TeamContacts& contacts, TeamState& x_next, StepJacobians& jac) {
  DiscreteStep(team, dt, x, u, contacts, x_next);
  const int num_robots = team.num_robots();
  const auto& pl = team.payload;
  const BodyState& x0 = x[0];
  const Mat3 R0 = x0.q.toRotationMatrix();
  const Mat3 I = Mat3::Identity();

  // Chain rule shared by every body: given d(w')/d(.) and d(v')/d(.) for one input column block,
  // p' = p + h v' and q' = q Exp(h w') give d(p')/d(.) = [p] + h dv', d(theta')/d(.) = [theta]
  // Exp(h w')^T + h Jr(h w') dw'.
  auto finish_block = [dt](auto&& block, const Mat3& exp_t, const Mat3& jr, bool own_body) {
    // block rows: [p', theta', v', w'], with rows v' and w' already filled; own_body adds the
    // identity of p and theta's transport.
    block.template middleRows<3>(kP) = dt * block.template middleRows<3>(kV);
    block.template middleRows<3>(kTh) = dt * jr * block.template middleRows<3>(kW);
    if (own_body) {
      block.template block<3, 3>(kP, kP) += Mat3::Identity();
      block.template block<3, 3>(kTh, kTh) += exp_t;
    }
  };

  // ---- Payload: (3a), (3b), then (4a)-(4d).
  {
    const Mat3 I0inv = pl.inertia.inverse();
    Vec3 sum_tau_B0 = Vec3::Zero();
    Mat3 sum_skew_terms = Mat3::Zero();  // sum_i Skew(a_i) Skew(R0' f_h^i)
    for (int i = 1; i <= num_robots; ++i) {
      const RobotInput& ui = u[static_cast<size_t>(i - 1)];
      const Vec3& a_i = Handle(team, i).p_B0;
      sum_tau_B0 += R0.transpose() * ui.tau_h;
      sum_skew_terms += Skew(a_i) * Skew(R0.transpose() * ui.f_h);
    }
    const Vec3& w0 = x0.w;
    const Vec3 phi = dt * x_next[0].w;
    const Mat3 exp_t = QuatExp(phi).toRotationMatrix().transpose();
    const Mat3 jr = RightJacobianSo3(phi);
    Mat12& J = jac.dx0_dx0;
    J.setZero();
    J.block<3, 3>(kV, kV) = I;
    J.block<3, 3>(kW, kW) = I + dt * I0inv * (Skew(pl.inertia * w0) - Skew(w0) * pl.inertia);
    // d(R0' tau)/dtheta = Skew(R0' tau); d(a x R0' f)/dtheta = Skew(a) Skew(R0' f).
    J.block<3, 3>(kW, kTh) = dt * I0inv * (-Skew(sum_tau_B0) - sum_skew_terms);
    finish_block(J, exp_t, jr, true);
    for (int i = 1; i <= num_robots; ++i) {
      Mat12x30& Ju = jac.dx0_dui[static_cast<size_t>(i - 1)];
      const Vec3& a_i = Handle(team, i).p_B0;
      Ju.setZero();
      Ju.block<3, 3>(kV, kInputHandForceIndex) = -(dt / pl.mass) * I;
      Ju.block<3, 3>(kW, kInputHandForceIndex) = -dt * I0inv * Skew(a_i) * R0.transpose();
      Ju.block<3, 3>(kW, kInputHandTorqueIndex) = -dt * I0inv * R0.transpose();
      finish_block(Ju, exp_t, jr, false);
    }
  }

  // ---- Robots: (2a), (2b), then (4a)-(4d).
  for (int i = 1; i <= num_robots; ++i) {
    const auto& robot = Robot(team, i);
    const BodyState& xi = x[static_cast<size_t>(i)];
    const RobotInput& ui = u[static_cast<size_t>(i - 1)];
    const ContactFlags& s = contacts[static_cast<size_t>(i - 1)];
    const Mat3 Ri = xi.q.toRotationMatrix();
    const Mat3 Iinv = robot.inertia.inverse();
    const Vec3 r_h = HandPosition(team, i, x0, xi);
    const Vec3 tau_B = Ri.transpose() * RobotTorqueW(ui, s, r_h);
    const Mat3 hIinvRt = dt * Iinv * Ri.transpose();
    const Vec3 phi = dt * x_next[static_cast<size_t>(i)].w;
    const Mat3 exp_t = QuatExp(phi).toRotationMatrix().transpose();
    const Mat3 jr = RightJacobianSo3(phi);
    const Vec3& a_i = Handle(team, i).p_B0;

    Mat12& Jx = jac.dxi_dxi[static_cast<size_t>(i - 1)];
    Jx.setZero();
    Jx.block<3, 3>(kV, kV) = I;
    Jx.block<3, 3>(kW, kW) = I + dt * Iinv * (Skew(robot.inertia * xi.w) - Skew(xi.w) * robot.inertia);
    Jx.block<3, 3>(kW, kTh) = dt * Iinv * Skew(tau_B);
    // r_h = p0 + R0 a - p: d(r_h x f_h)/dp = Skew(f_h).
    Jx.block<3, 3>(kW, kP) = hIinvRt * Skew(ui.f_h);
    finish_block(Jx, exp_t, jr, true);

    Mat12& J0 = jac.dxi_dx0[static_cast<size_t>(i - 1)];
    J0.setZero();
    J0.block<3, 3>(kW, kP) = -hIinvRt * Skew(ui.f_h);
    // d(R0 a)/dtheta0 = -R0 Skew(a); d(r_h x f)/d r_h = -Skew(f).
    J0.block<3, 3>(kW, kTh) = hIinvRt * Skew(ui.f_h) * R0 * Skew(a_i);
    finish_block(J0, exp_t, jr, false);

    Mat12x30& Ju = jac.dxi_dui[static_cast<size_t>(i - 1)];
    Ju.setZero();
    for (int f = 0; f < kNumFeet; ++f) {
      if (!s[static_cast<size_t>(f)]) continue;
      const int cf = InputForceIndex(f), cr = InputFootIndex(f);
      Ju.block<3, 3>(kV, cf) = (dt / robot.mass) * I;
      Ju.block<3, 3>(kW, cf) = hIinvRt * Skew(ui.r_W[static_cast<size_t>(f)]);
      Ju.block<3, 3>(kW, cr) = -hIinvRt * Skew(ui.f_W[static_cast<size_t>(f)]);
    }
    Ju.block<3, 3>(kV, kInputHandForceIndex) = (dt / robot.mass) * I;
    Ju.block<3, 3>(kW, kInputHandForceIndex) = hIinvRt * Skew(r_h);
    Ju.block<3, 3>(kW, kInputHandTorqueIndex) = hIinvRt;
    finish_block(Ju, exp_t, jr, false);
  }
}

}  // namespace caravan
