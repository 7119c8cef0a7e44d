#include "caravan/mpc/mpc.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "caravan/model/dynamics.hpp"
#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"
#include "testing/counting_allocator.hpp"
#include "testing/fixtures.hpp"

namespace caravan {
namespace {

using Feet = std::vector<std::array<Vec3, kNumFeet>>;
volatile double benchmark_sink = 0.0;

struct Loop {
  TeamDescription team;
  std::vector<GaitSchedule> gaits;
  TeamState x;
  Feet feet;
};

Loop StandingTeam(int robots, const Gait& gait) {
  Loop l;
  l.team = testing::BeamTeam(robots);
  for (int i = 0; i < robots; ++i) l.gaits.emplace_back(gait, 0.0);
  testing::StandingMeasurement(l.team, 0.0, 0.0, l.x, l.feet);
  return l;
}

// Advances the measured state along the plan's first input for one MPC interval (a perfect plant).
void Advance(const Loop& l, const MpcPlan& plan, TeamState& x, Feet& feet) {
  TeamState xn(x.size());
  DiscreteStep(l.team, plan.dt, x, plan.u[0], plan.contacts[0], xn);
  x = xn;
  for (size_t i = 0; i < feet.size(); ++i) {
    for (int f = 0; f < kNumFeet; ++f) feet[i][static_cast<size_t>(f)] = plan.feet_W[1][i][static_cast<size_t>(f)];
  }
}

TEST(Mpc, TwoRobotsStandingStillConvergeAndCarryTheWeight) {
  Loop l = StandingTeam(2, Gait::Stand());
  MpcSettings settings;
  settings.sqp.max_iterations_first = 50;
  Mpc mpc(l.team, Terrain{}, l.gaits, {}, settings);
  const MpcPlan& plan = mpc.Step(0.0, l.x, l.feet);
  const MpcStats& s = mpc.stats();
  ASSERT_EQ(s.status, SqpStatus::kConverged) << s.iterations;
  double total_mass = l.team.payload.mass;
  for (const auto& r : l.team.robots) total_mass += r.mass;
  const double weight = total_mass * -l.team.gravity.z();
  for (size_t k = 0; k < plan.u.size(); ++k) {
    Vec3 sum = Vec3::Zero();
    for (const auto& ui : plan.u[k]) {
      for (const auto& f : ui.f_W) sum += f;
    }
    EXPECT_NEAR(sum.z(), weight, 0.01 * weight) << "stage " << k;
    EXPECT_LT(sum.head<2>().norm(), 0.01 * weight);
  }
  EXPECT_LT(s.max_violation[static_cast<int>(ConstraintKind::kTouchdown)], 1e-9);
  EXPECT_LT(s.max_violation[static_cast<int>(ConstraintKind::kStance)], 1e-9);
  EXPECT_LT(s.max_violation[static_cast<int>(ConstraintKind::kDynamics)], 1e-8);
  // Bound: a standing team has a strictly feasible optimum (reach margins of several cm, forces well
  // inside the cone), where the gradient of every other cost term is zero; a penalty term at h > 0
  // would contribute S'(h) >= K eps / 2 > 0 that nothing balances. So no inequality is violated.
  for (ConstraintKind k : {ConstraintKind::kLegReach, ConstraintKind::kArmReach, ConstraintKind::kUnilateral,
                           ConstraintKind::kFriction}) {
    EXPECT_LE(s.max_violation[static_cast<int>(k)], 0.0) << ToString(k);
  }
}

TEST(Mpc, NegatingTheMeasuredQuaternionGivesTheSamePlan) {
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc a(l.team, Terrain{}, l.gaits, {{0.0, {0.2, 0.0, 0.1}}});
  Mpc b(l.team, Terrain{}, l.gaits, {{0.0, {0.2, 0.0, 0.1}}});
  TeamState x = l.x;
  Feet feet = l.feet;
  for (int step = 0; step < 10; ++step) {
    const double t = step / 30.0;
    TeamState negated = x;
    for (auto& body : negated) body.q.coeffs() = -body.q.coeffs();
    const MpcPlan& pa = a.Step(t, x, feet);
    const MpcPlan& pb = b.Step(t, step % 2 == 0 ? negated : x, feet);
    for (size_t k = 0; k < pa.x.size(); ++k) {
      for (size_t i = 0; i < pa.x[k].size(); ++i) {
        EXPECT_LT((pa.x[k][i].p - pb.x[k][i].p).norm(), 1e-12);
        EXPECT_LT((pa.x[k][i].v - pb.x[k][i].v).norm(), 1e-12);
        EXPECT_LT(BoxMinus(pa.x[k][i].q, pb.x[k][i].q).norm(), 1e-12);
      }
    }
    Advance(l, pa, x, feet);
  }
}

TEST(Mpc, NextProblemStartsFromTheShiftedPlan) {
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}});
  const MpcPlan first = mpc.Step(0.0, l.x, l.feet);
  TeamState x = l.x;
  Feet feet = l.feet;
  Advance(l, first, x, feet);
  mpc.Step(first.dt, x, feet);
  const OcpIterate& warm = mpc.warm_start();
  const int N = static_cast<int>(first.u.size());
  for (int k = 1; k < N; ++k) {
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(warm.x[static_cast<size_t>(k)][i].p, first.x[static_cast<size_t>(k + 1)][i].p) << k;
    }
  }
  for (int k = 0; k + 1 < N; ++k) {
    for (size_t i = 0; i + 1 < x.size(); ++i) {
      EXPECT_EQ(warm.u[static_cast<size_t>(k)][i].f_h, first.u[static_cast<size_t>(k + 1)][i].f_h) << k;
    }
  }
  // Stage 0 is the measurement.
  EXPECT_EQ(warm.x[0][1].p, x[1].p);
}

TEST(Mpc, TouchdownAndStanceConstraintsHoldOnEveryPlan) {
  // (6) and (7) are carried by the foot-state reformulation; they must hold exactly on every plan,
  // not only at convergence, including across liftoffs and touchdowns.
  for (const Gait& gait : {Gait::Trot(), Gait::Crawl()}) {
    Loop l = StandingTeam(2, gait);
    Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}});
    TeamState x = l.x;
    Feet feet = l.feet;
    int touchdowns = 0;
    for (int step = 0; step < 45; ++step) {
      const MpcPlan& plan = mpc.Step(step / 30.0, x, feet);
      EXPECT_LT(mpc.stats().max_violation[static_cast<int>(ConstraintKind::kTouchdown)], 1e-9) << step;
      EXPECT_LT(mpc.stats().max_violation[static_cast<int>(ConstraintKind::kStance)], 1e-9) << step;
      // The structural block pattern given to the Riccati solver covers every QP.
      EXPECT_EQ(mpc.stats().qp_dense_fallbacks, 0) << step;
      for (const auto& feet_i : plan.next_touchdown) {
        for (const auto& td : feet_i) touchdowns += td.valid ? 1 : 0;
      }
      Advance(l, plan, x, feet);
    }
    EXPECT_GT(touchdowns, 0) << gait.name;
    EXPECT_GT(x[0].p.x(), 0.2) << gait.name;  // the team did walk
  }
}

TEST(Mpc, RiccatiAndSparseKktAgreeOnQpsFromSqpIterations) {
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.2}}});
  TeamState x = l.x;
  Feet feet = l.feet;
  RiccatiSolver riccati;
  SparseKktSolver kkt;
  for (int step = 0; step < 12; ++step) {
    const MpcPlan& plan = mpc.Step(step / 30.0, x, feet);
    const OcpQp& qp = mpc.last_qp();
    riccati.Setup(qp.dims);
    kkt.Setup(qp.dims);
    OcpQpSolution a, b;
    a.Resize(qp.dims);
    b.Resize(qp.dims);
    ASSERT_TRUE(Succeeded(riccati.Solve(qp, a)));
    ASSERT_TRUE(Succeeded(kkt.Solve(qp, b)));
    // States, and what the inputs do to the dynamics (B u), agree to 1e-8 relative. The individual
    // foot forces of a robot have a null space (internal forces that cancel in the net wrench) whose
    // only curvature is Table I's W_f = 1e-8, a condition number near 1e12: there the two exact
    // factorizations may differ by ~1e-16 * 1e12 relative, so those are compared at 1e-5.
    double x_scale = 1.0, x_diff = 0.0, bu_scale = 1.0, bu_diff = 0.0, u_scale = 1.0, u_diff = 0.0;
    for (size_t k = 0; k < a.x.size(); ++k) {
      x_scale = std::max(x_scale, b.x[k].lpNorm<Eigen::Infinity>());
      x_diff = std::max(x_diff, (a.x[k] - b.x[k]).lpNorm<Eigen::Infinity>());
    }
    for (size_t k = 0; k < a.u.size(); ++k) {
      const Eigen::VectorXd bu_a = qp.B[k] * a.u[k], bu_b = qp.B[k] * b.u[k];
      bu_scale = std::max(bu_scale, bu_b.lpNorm<Eigen::Infinity>());
      bu_diff = std::max(bu_diff, (bu_a - bu_b).lpNorm<Eigen::Infinity>());
      u_scale = std::max(u_scale, b.u[k].lpNorm<Eigen::Infinity>());
      u_diff = std::max(u_diff, (a.u[k] - b.u[k]).lpNorm<Eigen::Infinity>());
    }
    const KktResidual ra = ComputeKktResidual(qp, a), rb = ComputeKktResidual(qp, b);
    EXPECT_LT(x_diff / x_scale, 1e-8) << "step " << step;
    EXPECT_LT(bu_diff / bu_scale, 1e-8) << "step " << step;
    EXPECT_LT(u_diff / u_scale, 1e-5) << "step " << step;
    const double fa = QpObjective(qp, a), fb = QpObjective(qp, b);
    EXPECT_LT(std::abs(fa - fb), 1e-10 * std::max(1.0, std::abs(fb))) << "step " << step;
    EXPECT_LT(std::max(ra.stationarity, rb.stationarity), 1e-9) << "step " << step;
    EXPECT_LT(std::max(ra.equality, rb.equality), 1e-12) << "step " << step;
    Advance(l, plan, x, feet);
  }
}

TEST(Mpc, StepAllocatesNothingAfterWarmUp) {
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}});
  TeamState x = l.x;
  Feet feet = l.feet;
  for (int step = 0; step < 3; ++step) Advance(l, mpc.Step(step / 30.0, x, feet), x, feet);
  // The counter sees Eigen's heap (it goes through malloc, not operator new).
  ASSERT_GE(testing::CountAllocations([] {
              Eigen::VectorXd v = Eigen::VectorXd::Ones(64);
              benchmark_sink = v.sum();
            }),
            1);
  long allocations = 0;
  {
    testing::AllocationCounter counter;
    mpc.Step(3 / 30.0, x, feet);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
}

TEST(Mpc, NonFiniteMeasurementIsRejectedWithAStatus) {
  Loop l = StandingTeam(2, Gait::Stand());
  Mpc mpc(l.team, Terrain{}, l.gaits, {});
  mpc.Step(0.0, l.x, l.feet);
  TeamState bad = l.x;
  bad[1].p.x() = std::numeric_limits<double>::quiet_NaN();
  mpc.Step(1 / 30.0, bad, l.feet);
  EXPECT_EQ(mpc.stats().status, SqpStatus::kInvalidInput);
  EXPECT_TRUE(mpc.stats().used_previous_plan);
}

TEST(Mpc, InvalidConfigurationThrowsNamingTheValue) {
  Loop l = StandingTeam(2, Gait::Stand());
  MpcSettings settings;
  settings.ocp.horizon = 0;
  try {
    Mpc mpc(l.team, Terrain{}, l.gaits, {}, settings);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("horizon"), std::string::npos);
  }
}

}  // namespace
}  // namespace caravan
