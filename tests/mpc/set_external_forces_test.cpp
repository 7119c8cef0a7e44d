// Mpc::SetExternalForces (issue 10 item 4): a known force on a body enters the model from the next
// Step, the plan pushes back against it, zeros change nothing, bad values are rejected naming the
// problem, and nothing allocates.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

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

// The ground forces the plan's stage 0 puts on every stance foot, summed over the team [N].
Vec3 PlannedGroundForce(const MpcPlan& plan) {
  Vec3 f = Vec3::Zero();
  for (size_t i = 0; i < plan.u[0].size(); ++i) {
    for (int k = 0; k < kNumFeet; ++k) {
      if (plan.contacts[0][i][static_cast<size_t>(k)]) f += plan.u[0][i].f_W[static_cast<size_t>(k)];
    }
  }
  return f;
}

std::vector<Vec3> PushOnRobot1(const Vec3& f) { return {Vec3::Zero(), f, Vec3::Zero()}; }

TEST(SetExternalForces, ZerosChangeNothing) {
  Team t;
  Mpc plain(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  Mpc set(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 5; ++step) {
    set.SetExternalForces(std::vector<Vec3>(3, Vec3::Zero()));
    const MpcPlan& a = plain.Step(step * kDt, x, feet);
    const MpcPlan& b = set.Step(step * kDt, x, feet);
    for (size_t k = 0; k < a.u.size(); ++k) {
      for (size_t i = 0; i < a.u[k].size(); ++i) EXPECT_EQ(a.u[k][i].f_W, b.u[k][i].f_W) << "stage " << k;
    }
    AdvanceAlongPlan(t.team, a, x, feet);
  }
}

TEST(SetExternalForces, TheGroundHoldsAKnownPushFromTheNextStep) {
  // Standing still, a controller told of a 120 N push along y on robot 1 plans stance forces that
  // cancel it (the team's momentum then stays constant); one not told plans none. Newton for the
  // whole team: the hands' forces are internal, so the ground must supply -120 N.
  Team t;
  const Vec3 push(0.0, 120.0, 0.0);
  Mpc told(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  Mpc untold(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  told.SetExternalForces(PushOnRobot1(push));
  EXPECT_EQ(told.external_forces()[1], Vec3::Zero()) << "takes effect at the next Step";
  const MpcPlan& a = told.Step(0.0, t.x, t.feet);
  const MpcPlan& b = untold.Step(0.0, t.x, t.feet);
  EXPECT_EQ(told.external_forces()[1], push);
  EXPECT_NEAR(PlannedGroundForce(a).y(), -push.y(), 0.05 * push.y());
  EXPECT_NEAR(PlannedGroundForce(b).y(), 0.0, 0.05 * push.y());
  // Vertically both carry the team's weight.
  EXPECT_NEAR(PlannedGroundForce(a).z(), PlannedGroundForce(b).z(), 0.02 * PlannedGroundForce(b).z());
}

TEST(SetExternalForces, ATeamPushedInAPerfectPlantDriftsLessWhenTheControllerKnowsThePush) {
  // The perfect plant integrates the model with the push; the told controller keeps robot 1 near its
  // start, the untold one lets it drift (it learns of the push only from the state error).
  Team t;
  TeamDescription pushed = t.team;
  pushed.external_force_W = PushOnRobot1(Vec3(0.0, 80.0, 0.0));
  auto drift = [&](bool tell) {
    Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
    TeamState x = t.x;
    Feet feet = t.feet;
    double worst = 0.0;
    for (int step = 0; step < 30; ++step) {
      if (tell) mpc.SetExternalForces(pushed.external_force_W);
      AdvanceAlongPlan(pushed, mpc.Step(step * kDt, x, feet), x, feet);
      worst = std::max(worst, std::abs(x[1].p.y() - t.x[1].p.y()));
    }
    return worst;
  };
  const double told = drift(true), untold = drift(false);
  EXPECT_LT(told, 0.01);
  EXPECT_GT(untold, 3.0 * told);
}

TEST(SetExternalForces, RejectsAWrongSizeOrANonFiniteForceNamingIt) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  auto message = [&](const std::vector<Vec3>& f) -> std::string {
    try {
      mpc.SetExternalForces(f);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message(std::vector<Vec3>(2, Vec3::Zero())).find("3 forces are needed"), std::string::npos);
  EXPECT_NE(message(PushOnRobot1(Vec3(0.0, std::nan(""), 0.0))).find("body 1"), std::string::npos);
  // A rejected call leaves nothing pending.
  mpc.Step(0.0, t.x, t.feet);
  for (const Vec3& f : mpc.external_forces()) EXPECT_EQ(f, Vec3::Zero());
}

TEST(SetExternalForces, SetAndStepAllocateNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  std::vector<Vec3> f = PushOnRobot1(Vec3::Zero());
  int step = 0;
  auto set_and_step = [&] {
    f[1].y() = 5.0 * (step % 4);
    mpc.SetExternalForces(f);
    AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
    ++step;
  };
  for (int i = 0; i < 10; ++i) set_and_step();
  long allocations = 0;
  {
    testing::AllocationCounter counter;
    for (int i = 0; i < 30; ++i) set_and_step();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace caravan
