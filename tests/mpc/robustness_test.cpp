// The controller defends itself (issue 12): Step rejects bad times and far-from-unit quaternions
// without changing anything, renormalizes near-unit quaternions, re-initializes when the measurement
// is far from the plan, and Reset() makes the next Step a cold start. All of it allocation-free
// after warm-up (Reset aside).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "caravan/model/dynamics.hpp"
#include "caravan/mpc/mpc.hpp"
#include "testing/counting_allocator.hpp"
#include "testing/fixtures.hpp"
#include "testing/mpc_loop.hpp"

namespace caravan {
namespace {

using Feet = std::vector<std::array<Vec3, kNumFeet>>;
constexpr double kDt = 1.0 / 30.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
const VelocityCommand kWalk{0.3, 0.0, 0.1};

using Team = testing::StandingPair;
using testing::AdvanceAlongPlan;

// Largest difference between two plans, entry by entry, relative to max(1, |b|): states (p, q
// coefficients, v, w), inputs (f_h, tau_h, f_W, r_W), footholds and contacts. Without `forces`, the
// forces (f_h, tau_h, f_W) are left out.
double PlanDifference(const MpcPlan& a, const MpcPlan& b, bool forces = true) {
  double d = 0.0;
  auto add = [&d](const auto& u, const auto& v) { d = std::max(d, (u - v).norm() / std::max(1.0, v.norm())); };
  if (a.x.size() != b.x.size() || a.u.size() != b.u.size()) return kInf;
  d = std::max(d, std::abs(a.t0 - b.t0));
  for (size_t k = 0; k < a.x.size(); ++k) {
    for (size_t j = 0; j < a.x[k].size(); ++j) {
      add(a.x[k][j].p, b.x[k][j].p);
      add(a.x[k][j].q.coeffs(), b.x[k][j].q.coeffs());
      add(a.x[k][j].v, b.x[k][j].v);
      add(a.x[k][j].w, b.x[k][j].w);
    }
    for (size_t i = 0; i < a.feet_W[k].size(); ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) add(a.feet_W[k][i][f], b.feet_W[k][i][f]);
    }
    if (a.contacts[k] != b.contacts[k]) return kInf;
  }
  for (size_t k = 0; k < a.u.size(); ++k) {
    for (size_t i = 0; i < a.u[k].size(); ++i) {
      if (forces) {
        add(a.u[k][i].f_h, b.u[k][i].f_h);
        add(a.u[k][i].tau_h, b.u[k][i].tau_h);
      }
      for (size_t f = 0; f < kNumFeet; ++f) {
        if (forces) add(a.u[k][i].f_W[f], b.u[k][i].f_W[f]);
        add(a.u[k][i].r_W[f], b.u[k][i].r_W[f]);
      }
    }
  }
  return d;
}

// Largest foot force of a plan [N].
double MaxFootForce(const MpcPlan& plan) {
  double f_max = 0.0;
  for (const auto& uk : plan.u) {
    for (const auto& ui : uk) {
      for (const auto& f : ui.f_W) f_max = std::max(f_max, f.norm());
    }
  }
  return f_max;
}

bool Failed(SqpStatus s) { return s == SqpStatus::kQpFailed || s == SqpStatus::kNonFinite; }

// ---------------------------------------------------------------------------------------------
// 1. Time.

TEST(Robustness, InvalidTimeStatusHasAName) {
  EXPECT_STREQ(ToString(SqpStatus::kInvalidTime), "invalid_time");
  EXPECT_STREQ(ToString(SqpStatus::kInvalidInput), "invalid_input");
}

TEST(Robustness, BadTimesAreRejectedAndChangeNothing) {
  // Two controllers in the same closed loop; `poked` gets, before some steps, a NaN, +inf, -inf
  // or a time before its last step (and a SetCommand just before them, which must stay pending).
  // Every bad call returns the previous plan with kInvalidTime, and every plan of an accepted step
  // equals the one of the controller that never got the bad calls.
  Team t;
  Mpc clean(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  Mpc poked(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  // Before the first step as well.
  poked.Step(kNaN, t.x, t.feet);
  EXPECT_EQ(poked.stats().status, SqpStatus::kInvalidTime);
  EXPECT_TRUE(poked.stats().used_previous_plan);
  TeamState x = t.x;
  Feet feet = t.feet;
  const std::vector<double> bad = {kNaN, kInf, -kInf, -1.0};  // -1: earlier than the last step
  int rejected = 0;
  for (int step = 0; step < 30; ++step) {
    const double time = step * kDt;
    if (step == 12) {
      clean.SetCommand({0.2, 0.1, -0.1});
      poked.SetCommand({0.2, 0.1, -0.1});
    }
    if (step >= 5 && step % 3 == 0) {
      const MpcPlan before = poked.plan();
      for (double b : bad) {
        const double bad_time = b == -1.0 ? time - 1.5 * kDt : b;
        const MpcPlan& returned = poked.Step(bad_time, x, feet);
        EXPECT_EQ(poked.stats().status, SqpStatus::kInvalidTime) << "step " << step << " time " << bad_time;
        EXPECT_TRUE(poked.stats().used_previous_plan) << step;
        EXPECT_EQ(PlanDifference(returned, before), 0.0) << "step " << step << " time " << bad_time;
        ++rejected;
      }
    }
    const MpcPlan& a = clean.Step(time, x, feet);
    const MpcPlan& b = poked.Step(time, x, feet);
    ASSERT_FALSE(Failed(clean.stats().status)) << step;
    EXPECT_EQ(b.t0, time);
    EXPECT_EQ(poked.stats().status, clean.stats().status) << step;
    EXPECT_FALSE(poked.stats().used_previous_plan) << step;
    EXPECT_LE(PlanDifference(b, a), 1e-12) << "step " << step;
    AdvanceAlongPlan(t.team, a, x, feet);
  }
  EXPECT_GT(rejected, 30);
  EXPECT_GT(x[0].p.x(), 0.15);  // the team walked
}

TEST(Robustness, StepAtTheTimeOfTheLastStepIsAccepted) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  mpc.Step(0.0, t.x, t.feet);
  mpc.Step(kDt, t.x, t.feet);
  mpc.Step(kDt, t.x, t.feet);
  EXPECT_NE(mpc.stats().status, SqpStatus::kInvalidTime);
  EXPECT_FALSE(mpc.stats().used_previous_plan);
}

// ---------------------------------------------------------------------------------------------
// 2. Reset.

TEST(Robustness, ResetMakesTheNextStepTheFirstStepOfAFreshControllerAndKeepsTheSettings) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  TeamState x = t.x;
  Feet feet = t.feet;
  int step = 0;
  const VelocityCommand turn{0.2, 0.0, 0.3};
  for (; step < 12; ++step) {
    if (step == 4) mpc.SetCommand(turn);
    if (step == 6) mpc.ChangeGait(1, Gait::Crawl(), 8 * kDt);
    AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
  }
  mpc.Reset();
  // A controller built now with what `mpc` was told at run time: its gait schedules and command.
  Mpc fresh(t.team, Terrain{}, {mpc.gait(1), mpc.gait(2)}, {{-kInf, turn}});
  EXPECT_EQ(mpc.gait(1).GaitAt(step * kDt).name, Gait::Crawl().name);  // ChangeGait was kept
  for (int k = 0; k < 10; ++k, ++step) {
    const MpcPlan& a = mpc.Step(step * kDt, x, feet);
    const MpcPlan& b = fresh.Step(step * kDt, x, feet);
    EXPECT_EQ(mpc.stats().status, fresh.stats().status) << k;
    EXPECT_EQ(mpc.stats().iterations, fresh.stats().iterations) << k;
    EXPECT_FALSE(mpc.stats().reinitialized) << k;
    EXPECT_LE(PlanDifference(a, b), 1e-12) << "step " << k << " after Reset";
    AdvanceAlongPlan(t.team, b, x, feet);
  }
  // The clock is kept: going back in time is still rejected.
  mpc.Reset();
  mpc.Step(0.0, x, feet);
  EXPECT_EQ(mpc.stats().status, SqpStatus::kInvalidTime);
}

TEST(Robustness, ResetBeforeTheFirstStepChangesNothing) {
  Team t;
  Mpc a(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  Mpc b(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  b.Reset();
  EXPECT_LE(PlanDifference(b.Step(0.0, t.x, t.feet), a.Step(0.0, t.x, t.feet)), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// 3. Quaternions.

TeamState ScaleQuaternions(TeamState x, double scale) {
  for (auto& b : x) b.q.coeffs() *= scale;
  return x;
}

TeamState Normalized(TeamState x) {
  for (auto& b : x) b.q.normalize();
  return x;
}

TEST(Robustness, NearUnitQuaternionsAreRenormalized) {
  // One controller measures unit quaternions, the others the same scaled by 1 +- 0.0009 and
  // 1 +- 0.009 (inside Mpc::kQuaternionNormTolerance; before issue 12, 1.0009 was used as it came
  // and 0.991 rejected). Each scaled one is compared with
  //  - a controller measuring the scaled quaternions normalized by the test: the same numbers, so
  //    the whole plan agrees to 1e-12 (nothing in Step uses the unnormalized measurement);
  //  - the unit one: normalizing 1.0009 q returns q up to an ulp. States, footholds and foot
  //    offsets agree to 1e-12; the forces to 1e-8 relative, because the individual foot forces of a
  //    robot have a null space (internal forces) whose only curvature is Table I's W_f = 1e-8, a
  //    condition number near 1e12 that turns ulps into ~1e-10 (see Mpc.RiccatiAndSparseKkt...).
  Team t;
  const std::vector<double> scales = {1.0009, 0.9991, 1.009, 0.991};
  Mpc unit(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  std::vector<std::unique_ptr<Mpc>> scaled, normalized;
  for (size_t s = 0; s < scales.size(); ++s) {
    scaled.push_back(std::make_unique<Mpc>(t.team, Terrain{}, t.Gaits(Gait::Trot()), CommandSchedule{{0.0, kWalk}}));
    normalized.push_back(std::make_unique<Mpc>(t.team, Terrain{}, t.Gaits(Gait::Trot()), CommandSchedule{{0.0, kWalk}}));
  }
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 15; ++step) {
    const MpcPlan& a = unit.Step(step * kDt, x, feet);
    ASSERT_FALSE(Failed(unit.stats().status)) << step;
    for (size_t s = 0; s < scales.size(); ++s) {
      const TeamState measured = ScaleQuaternions(x, scales[s]);
      const MpcPlan& b = scaled[s]->Step(step * kDt, measured, feet);
      const MpcPlan& c = normalized[s]->Step(step * kDt, Normalized(measured), feet);
      EXPECT_EQ(scaled[s]->stats().status, unit.stats().status) << "step " << step << " scale " << scales[s];
      EXPECT_LE(PlanDifference(b, c), 1e-12) << "step " << step << " scale " << scales[s];
      EXPECT_LE(PlanDifference(b, a, /*forces=*/false), 1e-12) << "step " << step << " scale " << scales[s];
      EXPECT_LE(PlanDifference(b, a), 1e-8) << "step " << step << " scale " << scales[s];
      for (const auto& body : b.x[0]) EXPECT_NEAR(body.q.norm(), 1.0, 1e-15) << "step " << step;
    }
    AdvanceAlongPlan(t.team, a, x, feet);
  }
}

TEST(Robustness, FarFromUnitQuaternionsAreRejectedAndChangeNothing) {
  Team t;
  Mpc clean(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  Mpc poked(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 12; ++step) {
    if (step >= 2) {
      const MpcPlan before = poked.plan();
      for (double scale : {1.011, 0.989, 1.5, 0.0}) {
        for (size_t body = 0; body < x.size(); ++body) {
          TeamState bad = x;
          bad[body].q.coeffs() *= scale;
          const MpcPlan& returned = poked.Step(step * kDt, bad, feet);
          EXPECT_EQ(poked.stats().status, SqpStatus::kInvalidInput) << "scale " << scale << " body " << body;
          EXPECT_TRUE(poked.stats().used_previous_plan);
          EXPECT_EQ(PlanDifference(returned, before), 0.0);
        }
      }
    }
    const MpcPlan& a = clean.Step(step * kDt, x, feet);
    const MpcPlan& b = poked.Step(step * kDt, x, feet);
    EXPECT_LE(PlanDifference(b, a), 1e-12) << "step " << step;
    AdvanceAlongPlan(t.team, a, x, feet);
  }
}

// ---------------------------------------------------------------------------------------------
// 4. Re-initialization.

// Moves every body and foot of the measurement by `d` (world).
void Teleport(TeamState& x, Feet& feet, const Vec3& d) {
  for (auto& b : x) b.p += d;
  for (auto& fi : feet) {
    for (auto& f : fi) f += d;
  }
}

// Turns the measurement about the vertical through the payload's centre by `yaw`.
void Turn(TeamState& x, Feet& feet, double yaw) {
  const Vec3 c = x[0].p;
  const Quat r(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  for (auto& b : x) {
    b.p = c + r * (b.p - c);
    b.q = r * b.q;
    b.v = r * b.v;
    b.w = r * b.w;
  }
  for (auto& fi : feet) {
    for (auto& f : fi) f = c + r * (f - c);
  }
}

struct Recovery {
  int failed = 0, reinitialized = 0, reinitialized_at = -1;
  double max_force_after = 0.0;
  double last_prediction_error = kInf;
};

// The closed loop of the tests, with the measurement disturbed by `disturb` before step `at`.
template <typename Disturb>
Recovery RunWithDisturbance(const Gait& gait, int at, Disturb disturb, TeamState* x_end = nullptr,
                            Vec3* p_at = nullptr) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(gait), {{0.0, kWalk}});
  TeamState x = t.x;
  Feet feet = t.feet;
  Recovery r;
  for (int step = 0; step < at + 30; ++step) {
    if (step == at) {
      disturb(x, feet);
      if (p_at) *p_at = x[0].p;
    }
    const MpcPlan& plan = mpc.Step(step * kDt, x, feet);
    const MpcStats& s = mpc.stats();
    if (Failed(s.status) || s.used_previous_plan) ++r.failed;
    if (s.reinitialized) {
      ++r.reinitialized;
      r.reinitialized_at = step;
    }
    if (step >= at) r.max_force_after = std::max(r.max_force_after, MaxFootForce(plan));
    r.last_prediction_error = s.prediction_error_position;
    AdvanceAlongPlan(t.team, plan, x, feet);
  }
  if (x_end) *x_end = x;
  return r;
}

TEST(Robustness, TeamTeleportedByOneMetreReinitializesAndRecovers) {
  // Before issue 12, 22 of these 30 steps were qp_failed.
  for (const Vec3& d : {Vec3(1.0, 0.0, 0.0), Vec3(0.0, 1.0, 0.0), Vec3(-0.7, 0.7, 0.0)}) {
    for (const Gait& gait : {Gait::Trot(), Gait::Crawl()}) {
      TeamState x_end;
      Vec3 p_at = Vec3::Zero();
      const Recovery r = RunWithDisturbance(gait, 15, [&](TeamState& x, Feet& feet) { Teleport(x, feet, d); },
                                            &x_end, &p_at);
      const std::string what = gait.name + " by (" + std::to_string(d.x()) + ", " + std::to_string(d.y()) + ")";
      EXPECT_EQ(r.failed, 0) << what;
      EXPECT_EQ(r.reinitialized, 1) << what;
      EXPECT_EQ(r.reinitialized_at, 15) << what;
      // The plan recovers: forces of the order of the weights (the team is 25.2 kg per robot plus the
      // payload; failing QPs planned hundreds of kN), the plan predicts the plant again, and the team
      // walks on from where it was put at the commanded 0.3 m/s (heading frame; yaw rate 0.1).
      EXPECT_LT(r.max_force_after, 1000.0) << what;
      EXPECT_LT(r.last_prediction_error, 1e-3) << what;
      const double walked = (x_end[0].p - p_at).head<2>().norm();
      EXPECT_GT(walked, 0.5 * 0.3 * 30 * kDt) << what;
      EXPECT_LT(walked, 0.5) << what;  // it did not walk back to where it came from
    }
  }
}

TEST(Robustness, PayloadMeasuredOneMetreOffReinitializesWithoutFailingQps) {
  // Issue 12's case: the payload alone measured 1 m off (an estimator glitch: the hands are then 1 m
  // from their handles). Before the fix, 22 of 30 steps were qp_failed.
  const Team t;
  for (const Gait& gait : {Gait::Trot(), Gait::Crawl()}) {
    const Recovery r = RunWithDisturbance(gait, 15, [](TeamState& x, Feet&) { x[0].p.x() += 1.0; });
    EXPECT_EQ(r.failed, 0) << gait.name;
    EXPECT_EQ(r.reinitialized, 1) << gait.name;
    EXPECT_EQ(r.reinitialized_at, 15) << gait.name;
    // The measurement is inconsistent (hands off their handles), so the first plans pull hard, but
    // of the order of the weights, not the tens of kN of failing QPs: within 5x the team's weight
    // (3.2 kN). Measured: the trot's first plan after the glitch peaks at 2.76 kN with the active-set
    // refinement of the extra iterations (1.18 kN without; a step reported over_tolerance either way),
    // which is why this bound is no longer 2.5 kN.
    double weight = t.team.payload.mass;
    for (const RobotDescription& robot : t.team.robots) weight += robot.mass;
    EXPECT_LT(r.max_force_after, 5.0 * weight * 9.81) << gait.name;
    EXPECT_LT(r.last_prediction_error, 1e-3) << gait.name;
  }
}

TEST(Robustness, TeamTurnedByOneRadianReinitializesAndRecovers) {
  const Recovery r = RunWithDisturbance(Gait::Trot(), 15, [](TeamState& x, Feet& feet) { Turn(x, feet, 1.0); });
  EXPECT_EQ(r.failed, 0);
  EXPECT_EQ(r.reinitialized, 1);
  EXPECT_EQ(r.reinitialized_at, 15);
  EXPECT_LT(r.max_force_after, 1000.0);
  EXPECT_LT(r.last_prediction_error, 1e-3);
}

TEST(Robustness, SmallDisturbancesKeepTheWarmStart) {
  // A 5 cm shove of the payload alone, well below MpcSettings::reinit_position: no re-initialization.
  const Recovery r = RunWithDisturbance(Gait::Trot(), 15, [](TeamState& x, Feet&) { x[0].p.y() += 0.05; });
  EXPECT_EQ(r.failed, 0);
  EXPECT_EQ(r.reinitialized, 0);
}

TEST(Robustness, ReinitializationCanBeDisabledAndThresholdsAreValidated) {
  Team t;
  MpcSettings settings;
  settings.reinit_position = kInf;
  settings.reinit_angle = kInf;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}}, settings);
  mpc.Step(0.0, t.x, t.feet);
  TeamState x = t.x;
  Feet feet = t.feet;
  Teleport(x, feet, Vec3(1.0, 0.0, 0.0));
  mpc.Step(kDt, x, feet);
  EXPECT_FALSE(mpc.stats().reinitialized);
  EXPECT_NEAR(mpc.stats().prediction_error_position, 1.0, 0.05);
  for (double bad : {0.0, -1.0, kNaN}) {
    MpcSettings s;
    s.reinit_position = bad;
    EXPECT_NE(s.Validate().find("reinit_position"), std::string::npos) << bad;
    s = MpcSettings{};
    s.reinit_angle = bad;
    EXPECT_NE(s.Validate().find("reinit_angle"), std::string::npos) << bad;
  }
  EXPECT_EQ(MpcSettings{}.Validate(), "");
}

// ---------------------------------------------------------------------------------------------
// Allocation-free after warm-up, on every new path.

TEST(Robustness, NewPathsAllocateNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, kWalk}});
  TeamState x = t.x;
  Feet feet = t.feet;
  int step = 0;
  for (; step < 3; ++step) AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
  // Copies of the measurement for the new paths, made before counting.
  TeamState scaled = ScaleQuaternions(x, 1.005), far = ScaleQuaternions(x, 1.5), teleported = x;
  Feet teleported_feet = feet;
  Teleport(teleported, teleported_feet, Vec3(1.0, 0.0, 0.0));
  auto count = [](auto&& f) {
    testing::AllocationCounter counter;
    f();
    return counter.count();
  };
  const double time = step * kDt;
  EXPECT_EQ(count([&] { mpc.Step(kNaN, x, feet); }), 0);
  EXPECT_EQ(mpc.stats().status, SqpStatus::kInvalidTime);
  EXPECT_EQ(count([&] { mpc.Step(time - 1.0, x, feet); }), 0);
  EXPECT_EQ(mpc.stats().status, SqpStatus::kInvalidTime);
  EXPECT_EQ(count([&] { mpc.Step(time, far, feet); }), 0);
  EXPECT_EQ(mpc.stats().status, SqpStatus::kInvalidInput);
  EXPECT_EQ(count([&] { mpc.Step(time, scaled, feet); }), 0);
  EXPECT_FALSE(Failed(mpc.stats().status));
  EXPECT_FALSE(mpc.stats().reinitialized);
  EXPECT_EQ(count([&] { mpc.Step(time + kDt, teleported, teleported_feet); }), 0);
  EXPECT_TRUE(mpc.stats().reinitialized);
  EXPECT_FALSE(Failed(mpc.stats().status));
}

}  // namespace
}  // namespace caravan
