// Honest statuses and the globalization of the real-time iteration (issue 10, item 1): the
// violations a step reports are the plan's own, in newtons and metres; a plan beyond a tolerance is
// kOverTolerance, never a success; the extra iterations bring such a plan back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "caravan/mpc/mpc.hpp"
#include "testing/mpc_loop.hpp"

namespace caravan {
namespace {

using testing::StandingPair;

double Tolerance(const MpcSettings& s, ConstraintKind k) { return s.sqp.tolerance[k]; }
double Violation(const MpcStats& s, ConstraintKind k) { return s.max_violation[static_cast<size_t>(k)]; }

// (9) and (10) recomputed from the plan's public outputs on flat ground: the largest pull -f_z and
// the largest face of the inner octagon (the default FrictionModel), max_j f . d_j - mu cos(pi/8) f_z
// with d_j every 45 degrees from x, over the stance feet of stages 0..N-1, floored at 0 as the report is.
struct ForceViolations {
  double unilateral = 0.0, friction = 0.0;
};
ForceViolations FromPlan(const MpcPlan& plan, double mu) {
  ForceViolations v;
  for (size_t k = 0; k < plan.u.size(); ++k) {
    for (size_t i = 0; i < plan.u[k].size(); ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) {
        if (!plan.contacts[k][i][f]) continue;
        const Vec3& force = plan.u[k][i].f_W[f];
        v.unilateral = std::max(v.unilateral, -force.z());
        for (int j = 0; j < 8; ++j) {
          const double a = j * std::numbers::pi / 4.0;
          v.friction = std::max(v.friction, std::cos(a) * force.x() + std::sin(a) * force.y() -
                                                mu * std::cos(std::numbers::pi / 8.0) * force.z());
        }
      }
    }
  }
  return v;
}

// A trotting pair on a perfect plant; at `kick_step` robot 1's velocity jumps sideways by `kick`
// [m/s] (a push far beyond what the warm start predicts), so that the next full RTI step plans
// through the friction cone.
struct KickedTrot {
  StandingPair pair;
  int kick_step = 6;
  double kick = 1.5;
  int steps = 24;
};

MpcSettings TrotSettings(int extra_iterations) {
  MpcSettings s;
  s.sqp.max_extra_iterations = extra_iterations;
  return s;
}

// Without extra iterations (where some plans break the cone) and with the default ones (where the
// reported violations are those of the iterate the extra iterations end on).
class ReportedViolations : public ::testing::TestWithParam<int> {};

TEST_P(ReportedViolations, AreThePlansOwnInNewtons) {
  KickedTrot run;
  StandingPair& p = run.pair;
  const MpcSettings settings = TrotSettings(GetParam());
  Mpc mpc(p.team, Terrain{}, p.Gaits(Gait::Trot()), {}, settings);
  double largest = 0.0;
  int extra = 0;
  for (int n = 0; n < run.steps; ++n) {
    if (n == run.kick_step) p.x[1].v.y() += run.kick;
    const MpcPlan& plan = mpc.Step(n * settings.ocp.dt, p.x, p.feet);
    const MpcStats& s = mpc.stats();
    const ForceViolations v = FromPlan(plan, settings.ocp.mu);
    EXPECT_NEAR(Violation(s, ConstraintKind::kUnilateral), v.unilateral, 1e-9 * (1.0 + v.unilateral)) << n;
    EXPECT_NEAR(Violation(s, ConstraintKind::kFriction), v.friction, 1e-9 * (1.0 + v.friction)) << n;
    largest = std::max({largest, v.unilateral, v.friction});
    extra += s.extra_iterations;
    testing::AdvanceAlongPlan(p.team, plan, p.x, p.feet);
  }
  // The comparison meant something: without extra iterations some plan broke the cone or pulled;
  // with them, the extra iterations ran.
  if (GetParam() == 0) {
    EXPECT_GT(largest, Tolerance(settings, ConstraintKind::kFriction));
  } else {
    EXPECT_GT(extra, 0);
  }
}
INSTANTIATE_TEST_SUITE_P(Globalization, ReportedViolations, ::testing::Values(0, MpcSettings{}.sqp.max_extra_iterations));

TEST(Globalization, APlanOverAToleranceIsNotASuccessAndTheExtraIterationsBringItBack) {
  // Both controllers see the same measurements: those of the plant driven by the one without extra
  // iterations.
  KickedTrot run;
  StandingPair& p = run.pair;
  const MpcSettings plain = TrotSettings(0), globalized;  // the default extra iterations
  Mpc a(p.team, Terrain{}, p.Gaits(Gait::Trot()), {}, plain);
  Mpc b(p.team, Terrain{}, p.Gaits(Gait::Trot()), {}, globalized);
  int a_over = 0, b_over = 0, b_extra = 0;
  for (int n = 0; n < run.steps; ++n) {
    if (n == run.kick_step) p.x[1].v.y() += run.kick;
    const double t = n * plain.ocp.dt;
    const MpcPlan& plan = a.Step(t, p.x, p.feet);
    b.Step(t, p.x, p.feet);
    for (const Mpc* m : {&a, &b}) {
      const MpcStats& s = m->stats();
      const ConstraintKind k = s.over_tolerance;
      if (k != ConstraintKind::kCount) {
        // The status says so, and the named kind is over its tolerance in its own units.
        EXPECT_EQ(s.status, SqpStatus::kOverTolerance) << n;
        EXPECT_FALSE(Succeeded(s.status));
        EXPECT_GT(Violation(s, k), Tolerance(m->settings(), k)) << n << " " << ToString(k);
      } else {
        EXPECT_TRUE(Succeeded(s.status)) << n << " " << ToString(s.status);
        for (int c = 0; c < kNumConstraintKinds; ++c) {
          const auto kind = static_cast<ConstraintKind>(c);
          EXPECT_LE(Violation(s, kind), Tolerance(m->settings(), kind)) << n << " " << ToString(kind);
        }
      }
    }
    a_over += a.stats().over_tolerance != ConstraintKind::kCount;
    b_over += b.stats().over_tolerance != ConstraintKind::kCount;
    b_extra += b.stats().extra_iterations;
    EXPECT_EQ(a.stats().extra_iterations, 0);
    EXPECT_LE(b.stats().extra_iterations, globalized.sqp.max_extra_iterations);
    testing::AdvanceAlongPlan(p.team, plan, p.x, p.feet);
  }
  EXPECT_GT(globalized.sqp.max_extra_iterations, 0);
  EXPECT_GT(a_over, 0) << "the kick no longer drives a full RTI step out of the cone";
  EXPECT_GT(b_extra, 0);
  EXPECT_EQ(b_over, 0) << "the extra iterations left " << b_over << " plans over a tolerance";
}

TEST(Globalization, InvalidTolerancesAndExtraIterationsAreRejectedByName) {
  SqpSettings s;
  s.tolerance[ConstraintKind::kFriction] = 0.0;
  EXPECT_EQ(s.Validate(), "mpc.sqp.tolerance.friction must be positive");
  s = SqpSettings{};
  s.tolerance[ConstraintKind::kLegReach] = std::nan("");
  EXPECT_EQ(s.Validate(), "mpc.sqp.tolerance.leg_reach must be positive");
  s = SqpSettings{};
  s.max_extra_iterations = -1;
  EXPECT_EQ(s.Validate(), "mpc.sqp.max_extra_iterations must be >= 0");
  s = SqpSettings{};
  s.proximal_retries = -1;
  EXPECT_EQ(s.Validate(), "mpc.sqp.proximal_retries must be >= 0");
  for (double w : {0.0, -1.0, std::numeric_limits<double>::infinity(), std::nan("")}) {
    s = SqpSettings{};
    s.proximal_weight = w;
    EXPECT_EQ(s.Validate(), "mpc.sqp.proximal_weight must be finite and positive") << w;
  }
}

TEST(Globalization, FirstExceededNamesTheFirstKindOverItsToleranceAndCountsNaNAsOver) {
  ConstraintTolerances t;
  std::array<double, kNumConstraintKinds> v{};
  EXPECT_EQ(t.FirstExceeded(v), ConstraintKind::kCount);
  v[static_cast<size_t>(ConstraintKind::kFriction)] = t[ConstraintKind::kFriction];  // at the tolerance: fine
  EXPECT_EQ(t.FirstExceeded(v), ConstraintKind::kCount);
  v[static_cast<size_t>(ConstraintKind::kFriction)] = 2.0 * t[ConstraintKind::kFriction];
  v[static_cast<size_t>(ConstraintKind::kActuator)] = 2.0 * t[ConstraintKind::kActuator];
  EXPECT_EQ(t.FirstExceeded(v), ConstraintKind::kFriction);
  v[static_cast<size_t>(ConstraintKind::kLegReach)] = std::nan("");
  EXPECT_EQ(t.FirstExceeded(v), ConstraintKind::kLegReach);
}

}  // namespace
}  // namespace caravan
