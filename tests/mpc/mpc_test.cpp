#include "caravan/mpc/mpc.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>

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

// The same team standing on `ground`: raised by the ground height under the payload, each foot on the
// ground under its (x, y).
Loop StandingTeamOn(const HeightMap& ground, int robots, const Gait& gait) {
  Loop l = StandingTeam(robots, gait);
  const double z0 = ground.Height(0.0, 0.0);
  for (auto& body : l.x) body.p.z() += z0;
  for (auto& feet_i : l.feet) {
    for (auto& foot : feet_i) foot.z() = ground.Height(foot.x(), foot.y());
  }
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

// The measurement with the quaternions of the bodies in `negate` (bit b for body b) negated: the
// same orientations, as an estimator may report them.
TeamState NegateQuaternions(const TeamState& x, unsigned negate) {
  TeamState out = x;
  for (size_t b = 0; b < out.size(); ++b) {
    if ((negate >> b) & 1u) out[b].q.coeffs() = -out[b].q.coeffs();
  }
  return out;
}

// Every place q enters the problem is sign-invariant: rotations (R(-q) = R(q)), the defects'
// BoxMinus (QuatLog takes the w >= 0 hemisphere) and (12b)'s min over signs. So the sign alignment of
// (1b) (paper §IV-A) changes no optimization result in this formulation: what it decides is the sign
// of the plan's stage-0 quaternions, which without it would be the measurement's and could differ
// from stages 1..N (those keep the warm start's). These tests compare coefficients, never through
// the sign-invariant BoxMinus.
TEST(Mpc, PlanQuaternionsKeepTheWarmStartSignWhateverSignIsMeasured) {
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.2, 0.0, 0.4}}});
  TeamState x = l.x;
  Feet feet = l.feet;
  std::mt19937 rng(17);
  std::uniform_int_distribution<unsigned> mask(0u, (1u << x.size()) - 1u);
  MpcPlan previous;
  int flipped = 0;  // bodies measured with the sign opposite to the warm start's
  for (int step = 0; step < 15; ++step) {
    const TeamState measured = NegateQuaternions(x, mask(rng));
    const MpcPlan& plan = mpc.Step(step / 30.0, measured, feet);
    for (size_t b = 0; b < x.size(); ++b) {
      // x_0 is the measurement (1b), up to the sign of all four coefficients.
      const Eigen::Vector4d q0 = plan.x[0][b].q.coeffs(), qm = measured[b].q.coeffs();
      EXPECT_LT(std::min((q0 - qm).norm(), (q0 + qm).norm()), 1e-12) << "step " << step << " body " << b;
      if (step > 0) {
        // ... with the sign of the warm start, the previous plan's stage 1.
        const Eigen::Vector4d warm = previous.x[1][b].q.coeffs();
        EXPECT_GT(q0.dot(warm), 0.0) << "step " << step << " body " << b;
        flipped += qm.dot(warm) < 0.0 ? 1 : 0;
      }
      // Continuous along the horizon: neighbouring stages differ by a small rotation, never by a sign.
      for (size_t k = 0; k + 1 < plan.x.size(); ++k) {
        EXPECT_GT(plan.x[k][b].q.coeffs().dot(plan.x[k + 1][b].q.coeffs()), 0.0)
            << "step " << step << " body " << b << " stage " << k;
      }
    }
    previous = plan;
    Advance(l, plan, x, feet);
  }
  EXPECT_GT(flipped, 5);  // the alignment had something to do
  EXPECT_GT(std::abs(Yaw(x[0].q)), 0.05);  // and the orientations did change
}

TEST(Mpc, NegatingTheMeasuredQuaternionOnlyNegatesThePlanQuaternions) {
  // Two controllers, one measuring some quaternions with the other sign at every other step: the
  // plans agree coefficient by coefficient, except that each body's quaternions carry one sign,
  // set by the first (cold-start) measurement and kept by the alignment at every later step.
  Loop l = StandingTeam(2, Gait::Trot());
  Mpc a(l.team, Terrain{}, l.gaits, {{0.0, {0.2, 0.0, 0.4}}});
  Mpc b(l.team, Terrain{}, l.gaits, {{0.0, {0.2, 0.0, 0.4}}});
  TeamState x = l.x;
  Feet feet = l.feet;
  const unsigned even_bodies = 0b101u, odd_bodies = 0b010u;
  // Body j is negated at the steps with step + j even, so at step 0 the payload and robot 2.
  const std::vector<double> sign = {-1.0, 1.0, -1.0};
  auto close = [](const auto& u, const auto& v) {
    return (u - v).norm() <= 1e-12 * std::max(1.0, v.norm());
  };
  for (int step = 0; step < 10; ++step) {
    const double t = step / 30.0;
    const MpcPlan& pa = a.Step(t, x, feet);
    const MpcPlan& pb = b.Step(t, NegateQuaternions(x, step % 2 == 0 ? even_bodies : odd_bodies), feet);
    for (size_t k = 0; k < pa.x.size(); ++k) {
      for (size_t j = 0; j < pa.x[k].size(); ++j) {
        const BodyState &xa = pa.x[k][j], &xb = pb.x[k][j];
        EXPECT_TRUE(close(xb.q.coeffs(), sign[j] * xa.q.coeffs())) << "step " << step << " stage " << k << " body " << j;
        EXPECT_TRUE(close(xb.p, xa.p) && close(xb.v, xa.v) && close(xb.w, xa.w)) << "step " << step << " stage " << k;
      }
    }
    for (size_t k = 0; k < pa.u.size(); ++k) {
      for (size_t i = 0; i < pa.u[k].size(); ++i) {
        const RobotInput &ua = pa.u[k][i], &ub = pb.u[k][i];
        EXPECT_TRUE(close(ub.f_h, ua.f_h) && close(ub.tau_h, ua.tau_h)) << "step " << step << " stage " << k;
        for (int f = 0; f < kNumFeet; ++f) {
          EXPECT_TRUE(close(ub.f_W[static_cast<size_t>(f)], ua.f_W[static_cast<size_t>(f)]) &&
                      close(ub.r_W[static_cast<size_t>(f)], ua.r_W[static_cast<size_t>(f)]))
              << "step " << step << " stage " << k;
        }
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

// The stage a one-interval shift fills by holding the old last one (k = N - 1): its feet in stance carry
// the held stage's total foot force in equal shares and its swing feet none, so a foot that enters
// stance at the new end of the horizon does not start at zero force (MpcSettings::warm_start_tail).
// Off, the stage is held as it was. Checked over the steps of a trot where the contacts at N - 1 change.
TEST(Mpc, TailStageOfTheShiftedPlanSpreadsTheHeldForceOverItsStanceFeet) {
  for (const bool spread : {true, false}) {
    Loop l = StandingTeam(2, Gait::Trot());
    MpcSettings settings;
    settings.warm_start_tail = spread;
    Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, settings);
    TeamState x = l.x;
    Feet feet = l.feet;
    MpcPlan prev = mpc.Step(0.0, x, feet);
    const int N = static_cast<int>(prev.u.size());
    const size_t last = static_cast<size_t>(N - 1);
    int changed = 0;
    for (int step = 1; step <= 12; ++step) {
      Advance(l, prev, x, feet);
      const MpcPlan& plan = mpc.Step(step * prev.dt, x, feet);
      const OcpIterate& warm = mpc.warm_start();
      for (size_t i = 0; i + 1 < x.size(); ++i) {
        const ContactFlags& now = plan.contacts[last][i];
        const ContactFlags& before = prev.contacts[last][i];
        Vec3 held = Vec3::Zero();
        int n_stance = 0;
        for (size_t f = 0; f < kNumFeet; ++f) {
          held += prev.u[last][i].f_W[f];
          n_stance += now[f] ? 1 : 0;
        }
        if (now != before) ++changed;
        for (size_t f = 0; f < kNumFeet; ++f) {
          const Vec3& w = warm.u[last][i].f_W[f];
          if (!spread) {
            EXPECT_EQ(w, prev.u[last][i].f_W[f]) << "step " << step << " robot " << i << " foot " << f;
          } else if (now[f]) {
            EXPECT_LT((w - held / n_stance).norm(), 1e-9 * (1.0 + held.norm())) << "step " << step << " foot " << f;
          } else {
            EXPECT_EQ(w, Vec3::Zero()) << "step " << step << " robot " << i << " swing foot " << f;
          }
        }
      }
      prev = plan;
    }
    EXPECT_GT(changed, 0) << "the trot never changed the contacts at the end of the horizon";
  }
}

// How many times each foot property below was checked.
struct FootChecks {
  int touchdowns = 0, stance_pairs = 0, at_measurement = 0;
  double z_min = std::numeric_limits<double>::infinity(), z_max = -std::numeric_limits<double>::infinity();
};

// (6), (7) and p_{-1,f} (paper §III-B) on one plan, from its public outputs only: the paper's foot
// position p_k + r_{k,f} (plan.x, plan.u[k][i].r_W) against the ground the test built, and against
// plan.feet_W. Stage N has no input, so no r_{N,f}.
void ExpectPlannedFeetObeyTouchdownAndStance(const MpcPlan& plan, const HeightMap& ground, const Feet& measured,
                                             FootChecks& n, int step) {
  constexpr double kTol = 1e-12;  // metres; p + (p_f - p) rounds p_f by a few ulps
  const size_t N = plan.u.size();
  for (size_t i = 0; i < measured.size(); ++i) {
    for (size_t f = 0; f < kNumFeet; ++f) {
      auto foot = [&](size_t k) { return Vec3(plan.x[k][i + 1].p + plan.u[k][i].r_W[f]); };
      bool since_measurement = true;  // in stance at every stage 0..k
      for (size_t k = 0; k < N; ++k) {
        const bool stance = plan.contacts[k][i][f];
        since_measurement = since_measurement && stance;
        if (!stance) continue;
        const Vec3 p_f = foot(k);
        EXPECT_LT((plan.feet_W[k][i][f] - p_f).norm(), kTol) << "step " << step << " stage " << k;
        if (since_measurement) {
          // p_{-1,f} is the measured foot, and (7) keeps it there for the whole stance.
          EXPECT_LT((p_f - measured[i][f]).norm(), kTol) << "step " << step << " stage " << k << " robot " << i + 1
                                                          << " foot " << kFootNames[f];
          ++n.at_measurement;
        } else if (!plan.contacts[k - 1][i][f]) {
          // (6): a touchdown lands on the ground.
          EXPECT_NEAR(p_f.z(), ground.Height(p_f.x(), p_f.y()), kTol)
              << "step " << step << " stage " << k << " robot " << i + 1 << " foot " << kFootNames[f];
          n.z_min = std::min(n.z_min, p_f.z());
          n.z_max = std::max(n.z_max, p_f.z());
          ++n.touchdowns;
        }
        if (k > 0 && plan.contacts[k - 1][i][f]) {
          // (7): a stance foot does not move.
          EXPECT_LT((p_f - foot(k - 1)).norm(), kTol)
              << "step " << step << " stage " << k << " robot " << i + 1 << " foot " << kFootNames[f];
          ++n.stance_pairs;
        }
      }
      const PlannedFoothold& td = plan.next_touchdown[i][f];
      if (td.valid) {
        const auto k = static_cast<size_t>(std::lround((td.time - plan.t0) / plan.dt));
        EXPECT_LT((td.p_W - plan.feet_W[k][i][f]).norm(), kTol) << "step " << step;
        EXPECT_NEAR(td.p_W.z(), ground.Height(td.p_W.x(), td.p_W.y()), kTol) << "step " << step;
        if (k < N) {
          EXPECT_LT((td.p_W - foot(k)).norm(), kTol) << "step " << step;
        }
      }
    }
  }
}

TEST(Mpc, PlannedFeetLandOnTheGroundAndStayPutInStance) {
  // (6) and (7) are carried by the foot-state reformulation; they must hold exactly on every plan,
  // not only at convergence, including across liftoffs and touchdowns. Checked in the test from the
  // plan's outputs against the ground it was given: a ramp, so that the foot heights vary.
  const auto ramp = std::make_shared<RampTerrain>(0.06, 0.05, 0.0, 0.02);  // z from 0.02 to 0.08 m
  Terrain terrain;
  terrain.height = ramp;
  for (const Gait& gait : {Gait::Trot(), Gait::Crawl()}) {
    Loop l = StandingTeamOn(*ramp, 2, gait);
    Mpc mpc(l.team, terrain, l.gaits, {{0.0, {0.3, 0.0, 0.0}}});
    TeamState x = l.x;
    Feet feet = l.feet;
    FootChecks n;
    for (int step = 0; step < 45; ++step) {
      const MpcPlan& plan = mpc.Step(step / 30.0, x, feet);
      ExpectPlannedFeetObeyTouchdownAndStance(plan, *ramp, feet, n, step);
      // The structural block pattern given to the Riccati solver covers every QP.
      EXPECT_EQ(mpc.stats().qp_dense_fallbacks, 0) << step;
      Advance(l, plan, x, feet);
    }
    EXPECT_GT(n.touchdowns, 50) << gait.name;
    EXPECT_GT(n.stance_pairs, 1000) << gait.name;
    EXPECT_GT(n.at_measurement, 500) << gait.name;
    EXPECT_GT(n.z_max - n.z_min, 0.01) << gait.name;  // the landings are at different heights
    EXPECT_GT(x[0].p.x(), 0.2) << gait.name;           // the team did walk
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
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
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

// With the stages' derivatives shared out over two threads (OcpSettings::threads) the plans are the
// same, bit for bit, as with one: each stage writes its own blocks and the cost is summed in order.
TEST(Mpc, TwoThreadsGiveTheSamePlansAsOne) {
  Loop l = StandingTeam(3, Gait::Trot());
  MpcSettings one, two;
  two.ocp.threads = 2;
  Mpc a(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, one);
  Mpc b(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, two);
  TeamState x = l.x;
  Feet feet = l.feet;
  for (int step = 0; step < 12; ++step) {
    SCOPED_TRACE(step);
    const MpcPlan& pa = a.Step(step / 30.0, x, feet);
    const MpcPlan& pb = b.Step(step / 30.0, x, feet);
    ASSERT_EQ(a.stats().cost, b.stats().cost);
    ASSERT_EQ(a.stats().iterations, b.stats().iterations);
    for (size_t k = 0; k < pa.u.size(); ++k) {
      for (size_t i = 0; i < pa.u[k].size(); ++i) {
        for (size_t f = 0; f < kNumFeet; ++f) ASSERT_EQ(pa.u[k][i].f_W[f], pb.u[k][i].f_W[f]) << k << " " << i;
        ASSERT_EQ(pa.u[k][i].f_h, pb.u[k][i].f_h);
        ASSERT_EQ(pa.u[k][i].tau_h, pb.u[k][i].tau_h);
      }
    }
    for (size_t k = 0; k < pa.x.size(); ++k) {
      for (size_t body = 0; body < pa.x[k].size(); ++body) ASSERT_EQ(pa.x[k][body].p, pb.x[k][body].p);
    }
    Advance(l, pa, x, feet);
  }
}

TEST(Mpc, StepWithTwoThreadsAllocatesNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Loop l = StandingTeam(2, Gait::Trot());
  MpcSettings settings;
  settings.ocp.threads = 2;
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, settings);
  TeamState x = l.x;
  Feet feet = l.feet;
  for (int step = 0; step < 3; ++step) Advance(l, mpc.Step(step / 30.0, x, feet), x, feet);
  long allocations = 0;
  for (int step = 3; step < 6; ++step) {
    const MpcPlan* plan = nullptr;
    {
      testing::AllocationCounter counter;  // the workers' allocations are counted too (one counter)
      plan = &mpc.Step(step / 30.0, x, feet);
      allocations += counter.count();
    }
    Advance(l, *plan, x, feet);
  }
  EXPECT_EQ(allocations, 0);
}

// The capture-point foothold references (both velocity sources) keep Step allocation-free.
TEST(Mpc, StepWithCapturePointFootholdsAllocatesNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  for (bool use_plan : {false, true}) {
    Loop l = StandingTeam(2, Gait::Trot());
    MpcSettings settings;
    settings.ocp.capture_point.gain = 1.0;
    settings.ocp.capture_point.payload_weight = 0.5;
    settings.ocp.capture_point.use_plan = use_plan;
    Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, settings);
    TeamState x = l.x;
    Feet feet = l.feet;
    for (int step = 0; step < 3; ++step) Advance(l, mpc.Step(step / 30.0, x, feet), x, feet);
    long allocations = 0;
    {
      testing::AllocationCounter counter;
      mpc.Step(3 / 30.0, x, feet);
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0) << "use_plan " << use_plan;
  }
}

// The actuator limits (legs through the closed-form IK, hand box, arm joints) and the internal
// squeeze keep Step allocation-free.
TEST(Mpc, StepWithActuatorLimitsAndSqueezeAllocatesNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Loop l = StandingTeam(2, Gait::Trot());
  for (RobotDescription& r : l.team.robots) {
    r.leg_torque_limit = Vec3(20.0, 55.0, 55.0);
    r.hip_offset = 0.04;
    r.hand_torque_limit = 30.0;
    r.arm_joints = {{"j1", Vec3(0.0, 0.0, 1.0), Vec3(0.2, 0.0, 0.1), 30.0},
                    {"j2", Vec3(0.0, 1.0, 0.0), Vec3(0.2, 0.0, 0.15), 60.0},
                    {"j3", Vec3(0.0, 1.0, 0.0), Vec3(-0.1, 0.0, 0.4), 30.0},
                    {"j4", Vec3(0.0, 1.0, 0.0), Vec3(0.15, 0.0, 0.35), 30.0}};
  }
  MpcSettings settings;
  settings.ocp.constraints.actuator = true;
  settings.ocp.constraints.arm_joints = true;
  settings.ocp.weights.w_squeeze = 1e-3;
  Mpc mpc(l.team, Terrain{}, l.gaits, {{0.0, {0.3, 0.0, 0.0}}}, settings);
  TeamState x = l.x;
  Feet feet = l.feet;
  for (int step = 0; step < 3; ++step) Advance(l, mpc.Step(step / 30.0, x, feet), x, feet);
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
