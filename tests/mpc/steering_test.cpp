// Steering the controller at run time (issue 8): SetCommand, ChangeGait and SetTerrain take effect
// at the next Step(), agree with a controller built with the same command, gait or terrain from the
// start, and allocate nothing after warm-up.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "caravan/model/dynamics.hpp"
#include "caravan/mpc/mpc.hpp"
#include "testing/counting_allocator.hpp"
#include "testing/fixtures.hpp"
#include "testing/mpc_loop.hpp"

namespace caravan {
namespace {

using Feet = std::vector<std::array<Vec3, kNumFeet>>;
constexpr double kDt = 1.0 / 30.0;

using Team = testing::StandingPair;
using testing::AdvanceAlongPlan;

double MaxPlanDifference(const MpcPlan& a, const MpcPlan& b) {
  double d = 0.0;
  for (size_t k = 0; k < a.x.size(); ++k) {
    for (size_t i = 0; i < a.x[k].size(); ++i) {
      d = std::max({d, (a.x[k][i].p - b.x[k][i].p).norm(), (a.x[k][i].v - b.x[k][i].v).norm(),
                    (a.x[k][i].q.coeffs() - b.x[k][i].q.coeffs()).norm()});
    }
  }
  for (size_t k = 0; k < a.u.size(); ++k) {
    for (size_t i = 0; i < a.u[k].size(); ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) d = std::max(d, (a.u[k][i].f_W[f] - b.u[k][i].f_W[f]).norm());
    }
  }
  return d;
}

TEST(Steering, SetCommandBeforeTheFirstStepEqualsTheConstructorsCommand) {
  Team t;
  const VelocityCommand cmd{0.3, -0.1, 0.2};
  Mpc scheduled(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, cmd}});
  Mpc steered(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  steered.SetCommand(cmd);
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 6; ++step) {
    const MpcPlan& a = scheduled.Step(step * kDt, x, feet);
    const MpcPlan& b = steered.Step(step * kDt, x, feet);
    EXPECT_LT(MaxPlanDifference(a, b), 1e-12) << "step " << step;
    AdvanceAlongPlan(t.team, a, x, feet);
  }
}

TEST(Steering, SetCommandTakesEffectAtTheNextStepAndHoldsFromThere) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 3; ++step) AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
  mpc.SetCommand({0.4, 0.0, 0.0});
  // Not before the next Step: the last plan's reference still stands still.
  EXPECT_LT(mpc.plan().payload_reference[3].v.norm(), 1e-9);
  const MpcPlan& plan = mpc.Step(3 * kDt, x, feet);
  // The reference advances at the new command over the whole horizon (flat ground, heading +x).
  for (size_t k = 0; k + 1 < plan.payload_reference.size(); ++k) {
    EXPECT_NEAR(plan.payload_reference[k].v.x(), 0.4, 1e-9) << k;
    EXPECT_NEAR(plan.payload_reference[k].v.y(), 0.0, 1e-9) << k;
  }
  // It starts where the old (zero) command left the reference.
  EXPECT_LT((plan.payload_reference[0].p.head<2>() - t.x[0].p.head<2>()).norm(), 1e-9);
}

TEST(Steering, ChangeGaitMatchesAControllerBuiltWithTheSameSchedule) {
  Team t;
  const double change = 0.3;
  std::vector<GaitSchedule> with_change = t.Gaits(Gait::Trot());
  with_change[0].ChangeGait(change, Gait::Stand());
  Mpc scheduled(t.team, Terrain{}, with_change, {{0.0, {0.2, 0.0, 0.0}}});
  Mpc steered(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, {0.2, 0.0, 0.0}}});
  Mpc late(t.team, Terrain{}, t.Gaits(Gait::Trot()), {{0.0, {0.2, 0.0, 0.0}}});
  steered.ChangeGait(1, Gait::Stand(), change);  // known from the start, as the schedule
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 15; ++step) {
    if (step == 2) late.ChangeGait(1, Gait::Stand(), change);  // told later, before it happens
    const MpcPlan& a = scheduled.Step(step * kDt, x, feet);
    const MpcPlan& b = steered.Step(step * kDt, x, feet);
    const MpcPlan& c = late.Step(step * kDt, x, feet);
    EXPECT_EQ(a.contacts, b.contacts) << "step " << step;
    EXPECT_LT(MaxPlanDifference(a, b), 1e-12) << "step " << step;
    // The late controller plans with the same contacts from the step after its call on.
    if (step >= 2) {
      EXPECT_EQ(a.contacts, c.contacts) << "step " << step;
    }
    // Robot 1 stands from the change time on.
    for (size_t k = 0; k < c.contacts.size(); ++k) {
      if (step >= 2 && c.t0 + static_cast<double>(k) * kDt >= change + 1e-9) {
        EXPECT_EQ(c.contacts[k][0], (ContactFlags{true, true, true, true})) << "step " << step << " k " << k;
      }
    }
    AdvanceAlongPlan(t.team, a, x, feet);
  }
  EXPECT_EQ(steered.gait(2).segments().size(), 1u);
}

TEST(Steering, ChangeGaitRejectsAnUnknownRobotAndAnInvalidGait) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  EXPECT_THROW(mpc.ChangeGait(0, Gait::Stand(), 1.0), std::invalid_argument);
  EXPECT_THROW(mpc.ChangeGait(3, Gait::Stand(), 1.0), std::invalid_argument);
  Gait bad = Gait::Trot();
  bad.duty_factor = 0.0;
  EXPECT_THROW(mpc.ChangeGait(1, bad, 1.0), std::invalid_argument);
}

TEST(Steering, SetTerrainTakesEffectAtTheNextStep) {
  Team t;
  auto ramp = std::make_shared<RampTerrain>(0.6, 0.5, 0.0);  // H, kappa, x_g: z rises along +x
  Terrain sloped;
  sloped.height = ramp;
  Mpc steered(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  Mpc built(t.team, sloped, t.Gaits(Gait::Stand()), {});
  steered.Step(0.0, t.x, t.feet);
  built.Step(0.0, t.x, t.feet);
  const double z_flat = steered.plan().payload_reference[0].p.z();
  steered.SetTerrain(sloped);
  EXPECT_EQ(steered.terrain().height->Kind(), "flat");  // not before the next Step
  const MpcPlan& a = steered.Step(kDt, t.x, t.feet);
  EXPECT_EQ(steered.terrain().height->Kind(), "ramp");
  const MpcPlan& b = built.Step(kDt, t.x, t.feet);
  // The references now follow the ramp, as those of a controller that had it from the start.
  for (size_t k = 0; k < a.payload_reference.size(); ++k) {
    EXPECT_NEAR(a.payload_reference[k].p.z(), b.payload_reference[k].p.z(), 1e-12) << k;
  }
  EXPECT_GT(std::abs(a.payload_reference[0].p.z() - z_flat), 1e-3);
}

TEST(Steering, SetTerrainRejectsAnInvalidTerrain) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  Terrain bad;
  bad.ditches.push_back(Ditch{0.0, 0.0, 1.0, 0.1});  // (a, b) = 0: no line
  EXPECT_THROW(mpc.SetTerrain(bad), std::invalid_argument);
}

TEST(Steering, CommandsAndGaitChangesAllocateNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  const Gait gaits[2] = {Gait::Crawl(), Gait::Trot()};
  int step = 0;
  auto steer_and_step = [&] {
    mpc.SetCommand({0.1 * (step % 3), 0.0, 0.05});
    if (step % 10 == 5) {
      for (int robot = 1; robot <= 2; ++robot) mpc.ChangeGait(robot, gaits[(step / 10) % 2], (step + 3) * kDt);
    }
    AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
    ++step;
  };
  for (int i = 0; i < 40; ++i) steer_and_step();  // warm-up, including gait changes
  long allocations = 0;
  {
    testing::AllocationCounter counter;
    for (int i = 0; i < 60; ++i) steer_and_step();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  // The schedules stay bounded.
  EXPECT_LE(mpc.gait(1).segments().size(), 3u);
}

TEST(Steering, StepAfterSetTerrainAllocatesNothing) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 3; ++step) AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
  Terrain ditched;
  ditched.ditches.push_back(Ditch{1.0, 0.0, -3.0, 0.2});
  mpc.SetTerrain(ditched);  // the copy is made here
  long allocations = 0;
  {
    testing::AllocationCounter counter;
    mpc.Step(3 * kDt, x, feet);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(mpc.terrain().ditches.size(), 1u);
}

}  // namespace
}  // namespace caravan
