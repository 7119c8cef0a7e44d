// The full-body plant's step is a hot path: after setup, ApplyInputs and Advance allocate nothing
// (MuJoCo works in the mjData arena; the whole-body controllers in preallocated scratch).
#include <gtest/gtest.h>

#include "caravan/model/presets.hpp"
#include "caravan/ocp/references.hpp"
#include "caravan/sim/mujoco_plant.hpp"
#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

TEST(MujocoPlantAllocation, StepsAllocateNothingAfterSetup) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  SimulationConfig c;
  c.plant_model = "mujoco";
  c.presets = {"laikago", "laikago"};
  for (int i = 0; i < 2; ++i) {
    std::string error;
    const auto robot = LoadRobotPreset("laikago", &error);
    ASSERT_TRUE(robot) << error;
    c.team.robots.push_back(*robot);
    HandAttachment h;
    h.p_B0 = Vec3(i == 0 ? 1.2 : -1.2, 0.0, 0.0);
    c.team.payload.handles.push_back(h);
    c.gaits.emplace_back(Gait::Trot(0.5, 0.6));
  }
  c.team.payload.inertia = SolidBoxInertia(c.team.payload.mass, c.team.payload.size);
  c.payload_initial_position = PayloadPoseOnTerrain(c.team, c.terrain, PlanarPose{}).p;
  c.disturbances = {Disturbance{1, 0.05, 0.1, Vec3(0.0, 30.0, 0.0), Vec3::Zero()}};
  MujocoPlant plant(c, c.gaits, c.plant);
  TeamState x0;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  InitialTeamState(c, x0, feet, u);
  plant.Reset(x0, feet);
  plant.SetTouchdownTarget(1, 1, feet[0][1] + Vec3(0.05, 0.0, 0.0), 0.3);
  for (int k = 0; k < 20; ++k) plant.Step(u);  // warm-up: contacts appear, MuJoCo sizes its arena
  const long n = testing::CountAllocations([&] {
    for (int k = 0; k < 500; ++k) plant.Step(u);  // swings, touchdowns and the push included
  });
  EXPECT_EQ(n, 0);
  EXPECT_GT(plant.landings(), 0);
}

}  // namespace
}  // namespace caravan
