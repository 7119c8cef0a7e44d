// Online payload estimation in the closed loop (issue 10 item 5): a payload twice as heavy as the
// controller's model sags the beam by centimetres; with mpc.payload_estimation on, under 1 cm. A CoM
// offset is found, and estimation allocates nothing per step.
#include <gtest/gtest.h>

#include <cmath>

#include "caravan/model/presets.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

// Two Laikagos holding the Table-I beam (16 kg), standing.
SimulationConfig StandingPair(double duration) {
  SimulationConfig c;
  std::string error;
  const auto laikago = LoadRobotPreset("laikago", &error);
  EXPECT_TRUE(laikago.has_value()) << error;
  for (double x : {1.2, -1.2}) {
    c.team.robots.push_back(*laikago);
    HandAttachment h;
    h.p_B0 = Vec3(x, 0.0, 0.0);
    c.team.payload.handles.push_back(h);
    c.gaits.emplace_back(Gait::Stand());
  }
  c.commands = {CommandSegment{}};
  c.payload_initial_position = Vec3(0.0, 0.0, laikago->nominal_height + laikago->hand_offset_B.z());
  c.duration = duration;
  return c;
}

class CountFrom final : public RunObserver {
 public:
  explicit CountFrom(double t0) : t0_(t0) {}
  void OnPlantStep(const PlantStepView& v) override {
    if (start_ < 0 && v.plant.time() >= t0_) start_ = caravan::testing::AllocationCount();
    if (start_ >= 0) end_ = caravan::testing::AllocationCount();
    seen_estimate_ = seen_estimate_ || v.payload_estimate != nullptr;
  }
  long Allocations() const { return end_ - start_; }
  bool seen_estimate_ = false;

 private:
  double t0_;
  long start_ = -1, end_ = -1;
};

TEST(PayloadEstimation, TwiceTheModelledPayloadSagsUnderACentimetreOnlyWithEstimation) {
  // 4 s: the sag is averaged over the last 2 (RunSummary::kSagWindow).
  SimulationConfig off = StandingPair(4.0);
  off.mismatch.payload_mass = 2.0 * off.team.payload.mass;
  SimulationConfig on = off;
  on.payload_estimation.enabled = true;
  const RunSummary s_off = ClosedLoop(off).Run();
  const RunSummary s_on = ClosedLoop(on).Run();
  ASSERT_EQ(s_on.outcome, RunOutcome::kCompleted);
  ASSERT_EQ(s_off.outcome, RunOutcome::kCompleted);
  EXPECT_DOUBLE_EQ(s_on.payload_sag_from, 2.0);
  EXPECT_LT(std::abs(s_on.payload_sag), 0.01) << "sag with estimation [m]";
  EXPECT_GT(s_off.payload_sag, 0.02) << "sag without estimation [m]: the model error the estimate removes";
  EXPECT_GT(s_off.payload_sag, 3.0 * std::abs(s_on.payload_sag));
  ASSERT_TRUE(s_on.payload_estimate.has_value());
  EXPECT_FALSE(s_off.payload_estimate.has_value());
  EXPECT_NEAR(s_on.payload_estimate->mass, *on.mismatch.payload_mass, 0.03 * *on.mismatch.payload_mass);
}

TEST(PayloadEstimation, AComOffsetAlongTheBeamIsFoundAndLevelsThePayload) {
  SimulationConfig c = StandingPair(4.0);
  c.mismatch.payload_com = Vec3(0.3, 0.0, 0.0);
  c.payload_estimation.enabled = true;
  ClosedLoop loop(c);
  const RunSummary s = loop.Run();
  ASSERT_EQ(s.outcome, RunOutcome::kCompleted);
  ASSERT_TRUE(s.payload_estimate.has_value());
  EXPECT_NEAR(s.payload_estimate->com_B.x(), 0.3, 0.03);
  EXPECT_NEAR(s.payload_estimate->com_B.y(), 0.0, 0.03);
  EXPECT_NEAR(s.payload_estimate->mass, c.team.payload.mass, 0.03 * c.team.payload.mass);
  // The loop fed the estimate to the controller (at the last MPC step, 33 ms before the end).
  EXPECT_LT((loop.mpc().payload_com() - s.payload_estimate->com_B).norm(), 1e-3);
  EXPECT_LT(std::abs(s.payload_sag), 0.01);
}

TEST(PayloadEstimation, TheLoopAllocatesNothingPerStepWithEstimation) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  SimulationConfig c = StandingPair(1.0);
  c.gaits = {GaitSchedule(Gait::Trot()), GaitSchedule(Gait::Trot())};
  c.mismatch.payload_mass = 1.5 * c.team.payload.mass;
  c.payload_estimation.enabled = true;
  ClosedLoop loop(c);
  CountFrom counter(0.2);
  const RunSummary s = loop.Run(&counter);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
  EXPECT_TRUE(counter.seen_estimate_);
  EXPECT_EQ(counter.Allocations(), 0) << "allocations between t = 0.2 s and the end of the run";
}

TEST(PayloadEstimation, AComOffsetOnTheFullBodyPlantIsRejected) {
  SimulationConfig c = StandingPair(1.0);
  c.plant_model = "mujoco";
  c.presets = {"laikago", "laikago"};
  c.mismatch.payload_com = Vec3(0.3, 0.0, 0.0);
  EXPECT_NE(c.Validate().find("payload_com"), std::string::npos) << c.Validate();
}

}  // namespace
}  // namespace caravan
