#include "caravan/model/dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "testing/finite_difference.hpp"
#include "testing/random_team.hpp"

namespace caravan {
namespace {

using testing::CentralDifference;
using testing::RelativeError;

// Perturbs one body in the tangent layout [dp, dtheta, dpdot, dOmega].
BodyState Perturb(const BodyState& b, const Eigen::VectorXd& d) {
  BodyState out = b;
  out.p += d.segment<3>(0);
  out.q = b.q * QuatExp(d.segment<3>(3));
  out.v += d.segment<3>(6);
  out.w += d.segment<3>(9);
  return out;
}

// Tangent difference b - a.
Eigen::VectorXd Difference(const BodyState& b, const BodyState& a) {
  Eigen::VectorXd d(12);
  d << b.p - a.p, BoxMinus(b.q, a.q), b.v - a.v, b.w - a.w;
  return d;
}

RobotInput PerturbInput(const RobotInput& u, const Eigen::VectorXd& d) {
  RobotInput out = u;
  for (int f = 0; f < kNumFeet; ++f) {
    out.f_W[static_cast<size_t>(f)] += d.segment<3>(InputForceIndex(f));
    out.r_W[static_cast<size_t>(f)] += d.segment<3>(InputFootIndex(f));
  }
  out.f_h += d.segment<3>(kInputHandForceIndex);
  out.tau_h += d.segment<3>(kInputHandTorqueIndex);
  return out;
}

struct Problem {
  TeamDescription team;
  TeamState x;
  TeamInput u;
  TeamContacts s;
};

Problem RandomProblem(int num_robots, std::mt19937& rng) {
  Problem pb;
  pb.team = testing::MakeTeam(num_robots, rng);
  pb.x.push_back(testing::RandomBody(rng));
  std::bernoulli_distribution coin(0.5);
  for (int i = 0; i < num_robots; ++i) {
    pb.x.push_back(testing::RandomBody(rng));
    pb.u.push_back(testing::RandomInput(rng));
    pb.s.push_back({coin(rng), coin(rng), coin(rng), coin(rng)});
  }
  return pb;
}

constexpr double kDt = 1.0 / 30.0;
constexpr double kTol = 1e-6;

// Finite-difference Jacobian of body `out_body`'s next state with respect to body `in_body`'s
// state (in_input = false) or robot `in_body`'s input (in_input = true).
Eigen::MatrixXd NumericJacobian(const Problem& pb, int out_body, int in_body, bool in_input) {
  TeamState x_next(pb.x.size());
  DiscreteStep(pb.team, kDt, pb.x, pb.u, pb.s, x_next);
  const BodyState nominal = x_next[static_cast<size_t>(out_body)];
  const int n = in_input ? kRobotInputDim : kBodyTangentDim;
  return CentralDifference(n, kBodyTangentDim, [&](const Eigen::VectorXd& d) {
    Problem p = pb;
    if (in_input) {
      p.u[static_cast<size_t>(in_body - 1)] = PerturbInput(pb.u[static_cast<size_t>(in_body - 1)], d);
    } else {
      p.x[static_cast<size_t>(in_body)] = Perturb(pb.x[static_cast<size_t>(in_body)], d);
    }
    TeamState xn(p.x.size());
    DiscreteStep(p.team, kDt, p.x, p.u, p.s, xn);
    return Difference(xn[static_cast<size_t>(out_body)], nominal);
  });
}

class StepJacobianTest : public ::testing::TestWithParam<int> {};

TEST_P(StepJacobianTest, AnalyticJacobiansMatchCentralDifferences) {
  const int num_robots = GetParam();
  std::mt19937 rng(1234 + num_robots);
  for (int trial = 0; trial < 6; ++trial) {
    const Problem pb = RandomProblem(num_robots, rng);
    TeamState x_next(pb.x.size());
    StepJacobians jac;
    jac.Resize(num_robots);
    DiscreteStepWithJacobians(pb.team, kDt, pb.x, pb.u, pb.s, x_next, jac);

    const Eigen::MatrixXd fd00 = NumericJacobian(pb, 0, 0, false);
    // The two computations must be distinct: identical bits would mean the test compares a
    // computation with itself.
    ASSERT_GT((fd00 - jac.dx0_dx0).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_LT(RelativeError(jac.dx0_dx0, fd00), kTol) << "d x0' / d x0";
    for (int i = 1; i <= num_robots; ++i) {
      const auto k = static_cast<size_t>(i - 1);
      EXPECT_LT(RelativeError(jac.dx0_dui[k], NumericJacobian(pb, 0, i, true)), kTol) << "d x0'/d u" << i;
      EXPECT_LT(RelativeError(jac.dxi_dxi[k], NumericJacobian(pb, i, i, false)), kTol) << "d x" << i;
      EXPECT_LT(RelativeError(jac.dxi_dx0[k], NumericJacobian(pb, i, 0, false)), kTol)
          << "d x" << i << "/d x0";
      EXPECT_LT(RelativeError(jac.dxi_dui[k], NumericJacobian(pb, i, i, true)), kTol) << "d x" << i << "/du";
      // Block structure: robot i does not depend on robot j != i.
      for (int j = 1; j <= num_robots; ++j) {
        if (j == i) continue;
        EXPECT_LT(NumericJacobian(pb, i, j, false).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_LT(NumericJacobian(pb, i, j, true).cwiseAbs().maxCoeff(), 1e-9);
      }
      // And the payload not on any robot's state (the hands sit on the handles).
      EXPECT_LT(NumericJacobian(pb, 0, i, false).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST_P(StepJacobianTest, JacobiansFollowContactSwitches) {
  // Same state and input, one foot switched from stance to swing: the force column of that foot
  // must vanish in the analytic Jacobian exactly as in the numeric one.
  const int num_robots = GetParam();
  std::mt19937 rng(99 + num_robots);
  Problem pb = RandomProblem(num_robots, rng);
  for (auto& s : pb.s) s = {true, true, true, true};
  for (int flip = 0; flip < kNumFeet; ++flip) {
    Problem p = pb;
    p.s[0][static_cast<size_t>(flip)] = false;
    TeamState x_next(p.x.size());
    StepJacobians jac;
    jac.Resize(num_robots);
    DiscreteStepWithJacobians(p.team, kDt, p.x, p.u, p.s, x_next, jac);
    const Eigen::MatrixXd fd = NumericJacobian(p, 1, 1, true);
    EXPECT_LT(RelativeError(jac.dxi_dui[0], fd), kTol);
    EXPECT_EQ(jac.dxi_dui[0].middleCols<6>(6 * flip).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_GT(jac.dxi_dui[0].middleCols<6>(6 * ((flip + 1) % kNumFeet)).cwiseAbs().maxCoeff(), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, StepJacobianTest, ::testing::Values(1, 2, 3));

TEST(DynamicsInvariants, BodiesFallFreelyWithoutForces) {
  std::mt19937 rng(7);
  Problem pb = RandomProblem(2, rng);
  for (auto& u : pb.u) u = RobotInput{};
  for (auto& b : pb.x) b.w.setZero();
  TeamState x = pb.x, xn(x.size());
  const int steps = 60;
  for (int k = 0; k < steps; ++k) {
    DiscreteStep(pb.team, kDt, x, pb.u, pb.s, xn);
    std::swap(x, xn);
  }
  const double t = steps * kDt;
  for (size_t b = 0; b < x.size(); ++b) {
    EXPECT_LT((x[b].v - (pb.x[b].v + pb.team.gravity * t)).norm(), 1e-10);
    // Semi-implicit Euler: p_N = p_0 + N h v_0 + h^2 g N(N+1)/2.
    const Vec3 p_expected =
        pb.x[b].p + t * pb.x[b].v + kDt * kDt * pb.team.gravity * (steps * (steps + 1) / 2.0);
    EXPECT_LT((x[b].p - p_expected).norm(), 1e-10);
    EXPECT_LT(BoxMinus(x[b].q, pb.x[b].q).norm(), 1e-12);
  }
}

TEST(DynamicsInvariants, LieStepKeepsUnitNormAtHighAngularVelocity) {
  std::mt19937 rng(11);
  Problem pb = RandomProblem(1, rng);
  pb.team.payload.inertia = Vec3(1.0, 2.0, 3.0).asDiagonal();  // tumbling, not a pure spin
  for (auto& u : pb.u) u = RobotInput{};
  pb.x[0].w = Vec3(25.0, -40.0, 31.0);
  pb.x[1].w = Vec3(-60.0, 12.0, 45.0);
  TeamState x = pb.x, xn(x.size());
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    DiscreteStep(pb.team, kDt, x, pb.u, pb.s, xn);
    std::swap(x, xn);
    for (const auto& b : x) worst = std::max(worst, std::abs(b.q.norm() - 1.0));
  }
  EXPECT_LT(worst, 1e-12);
}

// A wrench as a force and a moment about a fixed world point.
struct Wrench {
  Vec3 force = Vec3::Zero();
  Vec3 moment = Vec3::Zero();
};
// Sums of the magnitudes of the terms of a force and a moment balance: the scale of their rounding.
struct Magnitudes {
  double force = 0.0, moment = 0.0;
};

// Rates of the team's total linear momentum sum m v and angular momentum about the fixed world point
// c, sum (p - c) x m v + R I Omega, from the continuous accelerations: d/dt ((p - c) x m v) =
// (p - c) x m a (v x m v = 0) and d/dt (R I Omega) = R (I Omega-dot + Omega x I Omega).
// `scale` receives the sum of the magnitudes of the terms, the size of their rounding errors.
Wrench TeamMomentumRate(const TeamDescription& team, const TeamState& x, const std::vector<BodyAcceleration>& acc,
                        const Vec3& c, Magnitudes& scale) {
  Wrench rate;
  for (size_t b = 0; b < x.size(); ++b) {
    const double m = b == 0 ? team.payload.mass : team.robots[b - 1].mass;
    const Mat3& inertia = b == 0 ? team.payload.inertia : team.robots[b - 1].inertia;
    const Vec3 linear = m * acc[b].a;
    const Vec3 orbital = (x[b].p - c).cross(linear);
    const Vec3 spin = x[b].q * (inertia * acc[b].wdot + x[b].w.cross(inertia * x[b].w));
    rate.force += linear;
    rate.moment += orbital + spin;
    scale.force += linear.norm();
    scale.moment += orbital.norm() + spin.norm();
  }
  return rate;
}

// The external wrench on the team about c: the ground forces of the stance feet, acting at the feet
// p + r_f, and the weights, acting at the centres of mass. The hand wrenches are internal: robot i
// receives (f_h, tau_h) at its hand p^i + r_h^i = p^0 + R^0 p_B0 (HandPosition), the payload
// (-f_h, -tau_h) at that same point, so they cancel in both sums. Written from the paper's model,
// not from dynamics.cpp.
Wrench ExternalWrench(const TeamDescription& team, const TeamState& x, const TeamInput& u, const TeamContacts& s,
                      const Vec3& c, Magnitudes& scale) {
  Wrench ext;
  for (size_t b = 0; b < x.size(); ++b) {
    const double m = b == 0 ? team.payload.mass : team.robots[b - 1].mass;
    const Vec3 weight = m * team.gravity;
    ext.force += weight;
    ext.moment += (x[b].p - c).cross(weight);
    scale.force += weight.norm();
    scale.moment += (x[b].p - c).cross(weight).norm();
  }
  for (size_t i = 0; i < u.size(); ++i) {
    for (size_t f = 0; f < kNumFeet; ++f) {
      if (!s[i][f]) continue;
      const Vec3 foot = x[i + 1].p + u[i].r_W[f];
      const Vec3 moment = (foot - c).cross(u[i].f_W[f]);
      ext.force += u[i].f_W[f];
      ext.moment += moment;
      scale.force += u[i].f_W[f].norm();
      scale.moment += moment.norm();
    }
  }
  return ext;
}

TEST(DynamicsInvariants, MomentumChangesByTheStanceForcesAndTheWeightsOnly) {
  // Newton-Euler for the whole team, with feet in contact and gravity: the momentum rates equal the
  // external wrench (stance forces at the feet, weights at the CoMs) and the hand wrenches cancel.
  // Random states, contact flags, foot positions, foot forces and hand wrenches; 1-4 robots.
  std::mt19937 rng(5);
  int stance_feet = 0;
  for (int num_robots = 1; num_robots <= 4; ++num_robots) {
    for (int trial = 0; trial < 10; ++trial) {
      const Problem pb = RandomProblem(num_robots, rng);
      const Vec3 c = testing::RandomVec3(rng, 3.0);  // any fixed world point
      std::vector<BodyAcceleration> acc(pb.x.size());
      ContinuousDynamics(pb.team, pb.x, pb.u, pb.s, acc);
      Magnitudes scale;
      const Wrench rate = TeamMomentumRate(pb.team, pb.x, acc, c, scale);
      const Wrench ext = ExternalWrench(pb.team, pb.x, pb.u, pb.s, c, scale);
      // Rounding only: a few ulps of the largest terms summed.
      EXPECT_LT((rate.force - ext.force).norm(), 1e-12 * scale.force) << num_robots << " robots, trial " << trial;
      EXPECT_LT((rate.moment - ext.moment).norm(), 1e-12 * scale.moment)
          << num_robots << " robots, trial " << trial;
      for (const auto& s : pb.s) {
        for (bool b : s) stance_feet += b ? 1 : 0;
      }
    }
  }
  // The property was tested with many stance feet, not only with all feet in swing.
  EXPECT_GT(stance_feet, 40);
}

TEST(DynamicsInvariants, HandWrenchesAreInternalForces) {
  // The same balance with the feet removed and no gravity: the hand wrenches alone do accelerate the
  // bodies, yet leave both momenta constant.
  std::mt19937 rng(5);
  for (int num_robots = 1; num_robots <= 4; ++num_robots) {
    Problem pb = RandomProblem(num_robots, rng);
    pb.team.gravity.setZero();
    for (auto& s : pb.s) s = {false, false, false, false};  // feet removed
    std::vector<BodyAcceleration> acc(pb.x.size());
    ContinuousDynamics(pb.team, pb.x, pb.u, pb.s, acc);
    Magnitudes scale;
    const Wrench rate = TeamMomentumRate(pb.team, pb.x, acc, Vec3::Zero(), scale);
    EXPECT_LT(rate.force.norm(), 1e-12 * scale.force);
    EXPECT_LT(rate.moment.norm(), 1e-12 * scale.moment);
    EXPECT_GT(acc[0].a.norm(), 0.1);
  }
}

TEST(DynamicsInvariants, DiscreteStepMatchesContinuousAccelerations) {
  std::mt19937 rng(3);
  const Problem pb = RandomProblem(2, rng);
  std::vector<BodyAcceleration> acc(pb.x.size());
  ContinuousDynamics(pb.team, pb.x, pb.u, pb.s, acc);
  TeamState xn(pb.x.size());
  DiscreteStep(pb.team, kDt, pb.x, pb.u, pb.s, xn);
  for (size_t b = 0; b < pb.x.size(); ++b) {
    EXPECT_LT(((xn[b].v - pb.x[b].v) / kDt - acc[b].a).norm(), 1e-10);     // (4c)
    EXPECT_LT(((xn[b].w - pb.x[b].w) / kDt - acc[b].wdot).norm(), 1e-10);  // (4d)
  }
}

TEST(DynamicsInvariants, ExternalForcesAddFOverMToEachBodysStepAndLeaveTheJacobians) {
  // TeamDescription::external_force_W (the disturbance estimate): a constant force through each CoM
  // adds h f / m to the velocity and h^2 f / m to the position of that body only; orientations and
  // every Jacobian (the force is a constant) are unchanged.
  std::mt19937 rng(13);
  const Problem pb = RandomProblem(3, rng);
  TeamDescription pushed = pb.team;
  pushed.external_force_W.resize(pb.x.size());
  for (Vec3& f : pushed.external_force_W) f = testing::RandomVec3(rng, 300.0);
  ASSERT_EQ(ValidateTeam(pushed), "");
  TeamState a(pb.x.size()), b(pb.x.size());
  StepJacobians ja, jb;
  ja.Resize(3);
  jb.Resize(3);
  DiscreteStepWithJacobians(pb.team, kDt, pb.x, pb.u, pb.s, a, ja);
  DiscreteStepWithJacobians(pushed, kDt, pb.x, pb.u, pb.s, b, jb);
  for (size_t k = 0; k < pb.x.size(); ++k) {
    const double m = k == 0 ? pb.team.payload.mass : pb.team.robots[k - 1].mass;
    const Vec3 dv = kDt * pushed.external_force_W[k] / m;
    EXPECT_LT((b[k].v - a[k].v - dv).norm(), 1e-12 * (1.0 + a[k].v.norm())) << "body " << k;
    EXPECT_LT((b[k].p - a[k].p - kDt * dv).norm(), 1e-12 * (1.0 + a[k].p.norm())) << "body " << k;
    EXPECT_EQ(b[k].w, a[k].w);
    EXPECT_EQ(b[k].q.coeffs(), a[k].q.coeffs());
  }
  EXPECT_EQ(jb.dx0_dx0, ja.dx0_dx0);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(jb.dxi_dxi[i], ja.dxi_dxi[i]);
    EXPECT_EQ(jb.dxi_dx0[i], ja.dxi_dx0[i]);
    EXPECT_EQ(jb.dxi_dui[i], ja.dxi_dui[i]);
    EXPECT_EQ(jb.dx0_dui[i], ja.dx0_dui[i]);
  }
  // Zeros are the paper's model, bit for bit.
  TeamDescription zeros = pb.team;
  zeros.external_force_W.assign(pb.x.size(), Vec3::Zero());
  DiscreteStep(zeros, kDt, pb.x, pb.u, pb.s, b);
  for (size_t k = 0; k < pb.x.size(); ++k) {
    EXPECT_EQ(b[k].p, a[k].p);
    EXPECT_EQ(b[k].v, a[k].v);
  }
}

TEST(TeamDescription, ExternalForcesNeedOneFinitePerBody) {
  std::mt19937 rng(1);
  TeamDescription team = testing::MakeTeam(2, rng);
  team.external_force_W.assign(2, Vec3::Zero());  // 3 bodies
  EXPECT_NE(ValidateTeam(team).find("external_force_W has 2 entries for 3 bodies"), std::string::npos);
  team.external_force_W.assign(3, Vec3::Zero());
  EXPECT_EQ(ValidateTeam(team), "");
  team.external_force_W[2].y() = std::nan("");
  EXPECT_NE(ValidateTeam(team).find("non-finite"), std::string::npos);
}

TEST(TeamDescription, ValidationNamesTheOffendingValue) {
  std::mt19937 rng(1);
  TeamDescription team = testing::MakeTeam(2, rng);
  EXPECT_EQ(ValidateTeam(team), "");
  TeamDescription bad = team;
  bad.robots[1].mass = -1.0;
  EXPECT_NE(ValidateTeam(bad).find("robots[1]"), std::string::npos);
  EXPECT_NE(ValidateTeam(bad).find("mass"), std::string::npos);
  bad = team;
  bad.payload.inertia(2, 2) = -3.0;
  EXPECT_NE(ValidateTeam(bad).find("payload.inertia"), std::string::npos);
  bad = team;
  bad.payload.handles.pop_back();
  EXPECT_NE(ValidateTeam(bad).find("handles"), std::string::npos);
}

}  // namespace
}  // namespace caravan
