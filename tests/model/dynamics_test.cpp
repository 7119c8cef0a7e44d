#include "caravan/model/dynamics.hpp"

#include <gtest/gtest.h>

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

// Total linear and angular momentum (about the world origin) and their rates.
struct Momentum {
  Vec3 linear, angular;
};
Momentum TeamMomentumRate(const TeamDescription& team, const TeamState& x,
                          const std::vector<BodyAcceleration>& acc) {
  Momentum rate{Vec3::Zero(), Vec3::Zero()};
  for (size_t b = 0; b < x.size(); ++b) {
    const double m = b == 0 ? team.payload.mass : team.robots[b - 1].mass;
    const Mat3& inertia = b == 0 ? team.payload.inertia : team.robots[b - 1].inertia;
    rate.linear += m * acc[b].a;
    // d/dt (p x m v + R I w) = p x m a + R (w x I w + I wdot)
    rate.angular +=
        x[b].p.cross(m * acc[b].a) + x[b].q * (x[b].w.cross(inertia * x[b].w) + inertia * acc[b].wdot);
  }
  return rate;
}

TEST(DynamicsInvariants, HandWrenchesAreInternalForces) {
  std::mt19937 rng(5);
  for (int num_robots = 1; num_robots <= 4; ++num_robots) {
    Problem pb = RandomProblem(num_robots, rng);
    pb.team.gravity.setZero();
    for (auto& s : pb.s) s = {false, false, false, false};  // feet removed
    std::vector<BodyAcceleration> acc(pb.x.size());
    ContinuousDynamics(pb.team, pb.x, pb.u, pb.s, acc);
    const Momentum rate = TeamMomentumRate(pb.team, pb.x, acc);
    EXPECT_LT(rate.linear.norm(), 1e-10);
    EXPECT_LT(rate.angular.norm(), 1e-9);
    // Sanity: the hand wrenches do accelerate the bodies.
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
