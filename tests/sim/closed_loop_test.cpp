// The closed loop with the controller: rates are independent, the loop allocates nothing once warm,
// model mismatch reaches only the plant, and the delay mode holds the standing input until the first
// plan's solve time has passed.
#include "caravan/sim/closed_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "caravan/model/presets.hpp"

#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

// Two Laikagos holding the Table-I beam, trotting in place.
SimulationConfig TwoLaikagos(const Gait& gait = Gait::Trot()) {
  SimulationConfig c;
  std::string error;
  const auto laikago = LoadRobotPreset("laikago", &error);
  EXPECT_TRUE(laikago.has_value()) << error;
  for (double x : {1.2, -1.2}) {
    c.team.robots.push_back(*laikago);
    HandAttachment h;
    h.p_B0 = Vec3(x, 0.0, 0.0);
    c.team.payload.handles.push_back(h);
    c.gaits.emplace_back(gait);
  }
  c.commands = {CommandSegment{}};
  c.payload_initial_position = Vec3(0.0, 0.0, laikago->nominal_height + laikago->hand_offset_B.z());
  c.duration = 1.0;
  return c;
}

class CountFrom final : public RunObserver {
 public:
  explicit CountFrom(double t0) : t0_(t0) {}
  void OnPlantStep(const PlantStepView& v) override {
    if (start_ < 0 && v.plant.time() >= t0_) start_ = caravan::testing::AllocationCount();
    if (start_ >= 0) end_ = caravan::testing::AllocationCount();
    ++rows_;
  }
  void OnMpcStep(const MpcStepView&) override { ++mpc_; }
  long Allocations() const { return end_ - start_; }
  long rows_ = 0, mpc_ = 0;

 private:
  double t0_;
  long start_ = -1, end_ = -1;
};

TEST(ClosedLoop, RunsAtIndependentMpcAndPlantRates) {
  SimulationConfig c = TwoLaikagos();
  c.plant.rate = 500.0;
  c.mpc_rate = 15.0;
  ClosedLoop loop(c);
  CountFrom counter(0.0);
  const RunSummary s = loop.Run(&counter);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
  EXPECT_EQ(s.plant_steps, 501);  // t = 0, 2 ms, ..., 1 s
  EXPECT_EQ(counter.rows_, 501);
  EXPECT_EQ(s.mpc_steps, 15);
  EXPECT_EQ(counter.mpc_, 15);
  EXPECT_DOUBLE_EQ(s.simulated_time, 1.0);
  EXPECT_GT(s.landings, 0);
  EXPECT_LT(s.payload_max_displacement, 0.05);
}

TEST(ClosedLoop, AllocatesNothingPerStepOnceWarm) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  ClosedLoop loop(TwoLaikagos());
  CountFrom counter(0.2);
  const RunSummary s = loop.Run(&counter);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
  EXPECT_EQ(counter.Allocations(), 0) << "allocations between t = 0.2 s and the end of the run";
}

TEST(ClosedLoop, ModelMismatchReachesOnlyThePlant) {
  SimulationConfig c = TwoLaikagos(Gait::Stand());
  c.mismatch.payload_mass = 1.25 * c.team.payload.mass;
  ClosedLoop loop(c);
  EXPECT_EQ(loop.mpc().team().payload.mass, c.team.payload.mass);
  EXPECT_EQ(loop.plant().team().payload.mass, 1.25 * c.team.payload.mass);
  const RunSummary s = loop.Run();
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
}

TEST(ClosedLoop, DelayModeHoldsTheStandingInputUntilTheFirstPlanIsReady) {
  SimulationConfig c = TwoLaikagos(Gait::Stand());
  c.delay_by_solve_time = true;
  c.duration = 0.3;
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u0;
  InitialTeamState(c, x, feet, u0);
  class FirstRow final : public RunObserver {
   public:
    void OnPlantStep(const PlantStepView& v) override {
      if (v.plant.step_index() == 0) applied_ = v.plant.applied();
    }
    TeamInput applied_;
  } first;
  ClosedLoop loop(c);
  const RunSummary s = loop.Run(&first);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
  ASSERT_EQ(first.applied_.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    for (size_t f = 0; f < kNumFeet; ++f) EXPECT_LT((first.applied_[i].f_W[f] - u0[i].f_W[f]).norm(), 1e-9);
    EXPECT_LT((first.applied_[i].f_h - u0[i].f_h).norm(), 1e-9);
  }
}

// Delay mode with the modelled solve time (the default) gives the same run twice, bit for bit, and
// the plan in force switches exactly one modelled solve time after each MPC step.
TEST(ClosedLoop, DelayModeWithTheModelledSolveTimeIsReproducible) {
  SimulationConfig c = TwoLaikagos();
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 3.0;
  c.solve_time.per_iteration_ms = 2.0;
  c.duration = 0.5;
  class Record final : public RunObserver {
   public:
    void OnPlantStep(const PlantStepView& v) override {
      for (const BodyState& b : v.plant.state()) rows_.push_back(b.p);
      applied_.push_back(v.plant.applied()[0].f_h);
    }
    void OnMpcStep(const MpcStepView& v) override { steps_.push_back({v.time, v.stats.iterations}); }
    std::vector<Vec3> rows_, applied_;
    std::vector<std::pair<double, int>> steps_;
  };
  Record a, b;
  ClosedLoop(c).Run(&a);
  ClosedLoop(c).Run(&b);
  ASSERT_EQ(a.rows_.size(), b.rows_.size());
  for (size_t i = 0; i < a.rows_.size(); ++i) ASSERT_EQ(a.rows_[i], b.rows_[i]) << "row " << i;
  // The hand force applied changes exactly at t_step + fixed + per_iteration * iterations (1 kHz rows).
  ASSERT_GE(a.steps_.size(), 2u);
  const auto [t1, iters1] = a.steps_[1];
  const long switch_row = std::lround((t1 + 1e-3 * (3.0 + 2.0 * iters1)) * c.plant.rate);
  EXPECT_NE(a.applied_[static_cast<size_t>(switch_row)], a.applied_[static_cast<size_t>(switch_row - 1)]);
  for (long r = std::lround(t1 * c.plant.rate) + 1; r < switch_row; ++r) {
    EXPECT_EQ(a.applied_[static_cast<size_t>(r)], a.applied_[static_cast<size_t>(r - 1)]) << "row " << r;
  }
}

// The cut budgets reach the loop: a plant whose ground is ice (mu 0) cuts every tangential force of
// plans made for mu 0.8, beyond the friction budget, and the run ends on friction_cutoff with value
// and limit in N s; the same team on the controller's own ground stays within both budgets.
TEST(ClosedLoop, ARunFailsWhenThePlantCutsMoreThanTheFrictionBudget) {
  SimulationConfig c = TwoLaikagos();
  c.commands = {CommandSegment{0.0, VelocityCommand{0.4, 0.0, 0.0}}};
  const RunSummary good = ClosedLoop(c).Run();
  EXPECT_EQ(good.outcome, RunOutcome::kCompleted);
  EXPECT_LE(good.friction_removed_window_peak, good.friction_cutoff_limit);
  EXPECT_LE(good.swing_force_window_peak, good.swing_force_limit);
  EXPECT_NEAR(good.friction_cutoff_limit,
              c.failures.friction_cutoff_budget * TeamWeight(c.team) * c.failures.budget_window, 1e-9);
  c.plant.mu = 0.0;
  const RunSummary ice = ClosedLoop(c).Run();
  ASSERT_EQ(ice.outcome, RunOutcome::kFailed);
  ASSERT_TRUE(ice.failure.has_value());
  EXPECT_EQ(ice.failure->check, FailureCheck::kFrictionCutoff) << Describe(*ice.failure);
  EXPECT_GT(ice.failure->value, ice.failure->limit);
  EXPECT_DOUBLE_EQ(ice.failure->limit, ice.friction_cutoff_limit);
  EXPECT_GE(ice.friction_removed_window_peak, ice.failure->value);
  std::printf("good: friction cut peak %.4f N s, swing %.4f N s; ice: %s\n", good.friction_removed_window_peak,
              good.swing_force_window_peak, Describe(*ice.failure).c_str());
}

TEST(ClosedLoop, RejectsAnUnknownSolveTimeSource) {
  SimulationConfig c = TwoLaikagos();
  c.solve_time.source = "stopwatch";
  EXPECT_THROW(ClosedLoop{c}, std::invalid_argument);
}

TEST(ClosedLoop, RejectsInconsistentConfigurations) {
  SimulationConfig c = TwoLaikagos();
  c.gaits.pop_back();
  EXPECT_THROW(ClosedLoop{c}, std::invalid_argument);
  SimulationConfig d = TwoLaikagos();
  d.mpc_rate = 2000.0;
  EXPECT_THROW(ClosedLoop{d}, std::invalid_argument);
  SimulationConfig e = TwoLaikagos();
  e.mpc.ocp.horizon = 0;
  EXPECT_THROW(ClosedLoop{e}, std::invalid_argument);
}

}  // namespace
}  // namespace caravan
