// Mpc::SetPayload (issue 10 item 5): the controller's payload mass and CoM offset change at the next
// Step, the warm start is kept, bad values are rejected naming the problem, and nothing allocates.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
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

// The payload's weight the plan's hands carry at stage 0: -sum f_h,z (f_h acts on the robots) [N].
double PlannedHandLift(const MpcPlan& plan) {
  double lift = 0.0;
  for (const RobotInput& u : plan.u[0]) lift -= u.f_h.z();
  return lift;
}

TEST(SetPayload, TheNominalPayloadChangesNothing) {
  Team t;
  Mpc plain(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  Mpc set(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 5; ++step) {
    set.SetPayload(t.team.payload.mass, Vec3::Zero());
    const MpcPlan& a = plain.Step(step * kDt, x, feet);
    const MpcPlan& b = set.Step(step * kDt, x, feet);
    for (size_t k = 0; k < a.x.size(); ++k) {
      for (size_t i = 0; i < a.x[k].size(); ++i) EXPECT_EQ(a.x[k][i].p, b.x[k][i].p) << "stage " << k;
    }
    AdvanceAlongPlan(t.team, a, x, feet);
  }
}

TEST(SetPayload, TheHandsCarryTheNewMassFromTheNextStep) {
  // From the same measurement at rest, a controller told a payload 1.5 times the model's plans its
  // hands to carry that weight; one not told, the model's.
  Team t;
  const double g = -t.team.gravity.z(), m = t.team.payload.mass;
  Mpc told(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  Mpc untold(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  told.SetPayload(1.5 * m, Vec3::Zero());
  EXPECT_EQ(told.payload_mass(), m) << "takes effect at the next Step";
  const MpcPlan& a = told.Step(0.0, t.x, t.feet);
  const MpcPlan& b = untold.Step(0.0, t.x, t.feet);
  EXPECT_EQ(told.payload_mass(), 1.5 * m);
  EXPECT_NEAR(told.team().payload.inertia(1, 1), 1.5 * t.team.payload.inertia(1, 1), 1e-12);
  EXPECT_NEAR(PlannedHandLift(a), 1.5 * m * g, 0.03 * 1.5 * m * g);
  EXPECT_NEAR(PlannedHandLift(b), m * g, 0.03 * m * g);
}

TEST(SetPayload, TheComOffsetMovesTheModelsPayloadAndKeepsTheWarmStart) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  for (int step = 0; step < 4; ++step) AdvanceAlongPlan(t.team, mpc.Step(step * kDt, x, feet), x, feet);
  // Farther than reinit_position (0.25 m): without moving the warm start along, this step would
  // re-initialize.
  const Vec3 c(0.4, 0.05, 0.0);
  ASSERT_GT(c.norm(), mpc.settings().reinit_position);
  mpc.SetPayload(t.team.payload.mass, c);
  const MpcPlan& plan = mpc.Step(4 * kDt, x, feet);
  EXPECT_FALSE(mpc.stats().reinitialized);
  EXPECT_LT(mpc.stats().prediction_error_position, 0.05);
  EXPECT_EQ(mpc.payload_com(), c);
  // x_0 of the payload is the CoM: the measured frame origin moved by R c.
  const BodyState com = BodyPointState(x[0], c);
  EXPECT_LT((plan.x[0][0].p - com.p).norm(), 1e-12);
  EXPECT_LT((plan.x[0][0].v - com.v).norm(), 1e-12);
  // The handles are where they were on the payload, now seen from the CoM.
  for (size_t i = 0; i < t.team.payload.handles.size(); ++i) {
    EXPECT_LT((mpc.team().payload.handles[i].p_B0 - (t.team.payload.handles[i].p_B0 - c)).norm(), 1e-15);
  }
  // Back to the nominal payload restores the constructor's handles exactly.
  mpc.SetPayload(t.team.payload.mass, Vec3::Zero());
  mpc.Step(5 * kDt, x, feet);
  for (size_t i = 0; i < t.team.payload.handles.size(); ++i) {
    EXPECT_EQ(mpc.team().payload.handles[i].p_B0, t.team.payload.handles[i].p_B0);
  }
}

TEST(SetPayload, RejectsABadMassOrOffsetNamingIt) {
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Stand()), {});
  auto message = [&](double mass, const Vec3& c) -> std::string {
    try {
      mpc.SetPayload(mass, c);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  for (double bad : {0.0, -3.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_NE(message(bad, Vec3::Zero()).find("mass"), std::string::npos) << bad;
  }
  EXPECT_NE(message(16.0, Vec3(3.0, 0.0, 0.0)).find("offset"), std::string::npos);  // beyond half of 4.2 m
  EXPECT_NE(message(16.0, Vec3(std::nan(""), 0.0, 0.0)).find("offset"), std::string::npos);
  // A rejected call leaves nothing pending.
  TeamState x = t.x;
  Feet feet = t.feet;
  mpc.Step(0.0, x, feet);
  EXPECT_EQ(mpc.payload_mass(), t.team.payload.mass);
  EXPECT_EQ(mpc.payload_com(), Vec3::Zero());
}

TEST(SetPayload, SetPayloadAndStepAllocateNothingAfterWarmUp) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Team t;
  Mpc mpc(t.team, Terrain{}, t.Gaits(Gait::Trot()), {});
  TeamState x = t.x;
  Feet feet = t.feet;
  int step = 0;
  auto set_and_step = [&] {
    mpc.SetPayload(t.team.payload.mass * (1.0 + 0.01 * (step % 5)), Vec3(0.002 * (step % 7), 0.0, 0.0));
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
