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

std::string Outcome(const RunSummary& s) {
  std::string out = ToString(s.outcome);
  if (s.failure) out.append(" (").append(Describe(*s.failure)).append(")");
  return out;
}

// The standing input the loop holds before its first plan (InitialTeamState's).
TeamInput StandingInput(const SimulationConfig& c) {
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u0;
  InitialTeamState(c, x, feet, u0);
  return u0;
}

// Robot 1's applied hand force at every plant row, and every plan with its iterations (copies: the
// delay-mode tests compare which plan was in force at each row).
class PlansInForce final : public RunObserver {
 public:
  void OnPlantStep(const PlantStepView& v) override { f_h_.push_back(v.plant.applied()[0].f_h); }
  void OnMpcStep(const MpcStepView& v) override {
    plans_.push_back(v.plan);
    iterations_.push_back(v.stats.iterations);
  }
  std::vector<Vec3> f_h_;
  std::vector<MpcPlan> plans_;
  std::vector<int> iterations_;
};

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

// The same in delay mode with the delay compensation (its prediction and the plans' hand-over).
TEST(ClosedLoop, DelayCompensationAllocatesNothingPerStepOnceWarm) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  SimulationConfig c = TwoLaikagos();
  c.commands = {CommandSegment{0.0, VelocityCommand{0.3, 0.0, 0.0}}};
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 20.0;
  c.solve_time.compensate = true;
  c.solve_time.first_solve = "before_start";
  ClosedLoop loop(c);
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
  const TeamInput u0 = StandingInput(c);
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

// While the first solve of a trot is computed, the plant's gait already lifts feet: the standing
// input then rests on the feet that are on the ground (each robot's total kept), so the plant drops
// no planned force on a swing foot.
TEST(ClosedLoop, DelayModeBeforeTheFirstPlanLoadsOnlyTheStanceFeet) {
  SimulationConfig c = TwoLaikagos();
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 150.0;  // a long first solve: it spans the start of a swing phase
  c.duration = 0.12;               // the whole run before the first plan (the team would tip soon after)
  const TeamInput u0 = StandingInput(c);
  class BeforeFirstPlan final : public RunObserver {
   public:
    explicit BeforeFirstPlan(const TeamInput& u0) : u0_(u0) {}
    void OnPlantStep(const PlantStepView& v) override {
      if (v.plant.time() >= 0.149) return;  // the first plan applies at 0.150 s + its iterations
      for (size_t i = 0; i < u0_.size(); ++i) {
        Vec3 total = Vec3::Zero(), standing = Vec3::Zero();
        for (size_t f = 0; f < kNumFeet; ++f) {
          total += v.plant.applied()[i].f_W[f];
          standing += u0_[i].f_W[f];
          if (!v.plant.contacts()[i][f]) {
            ++swing_rows_;
            EXPECT_EQ(v.plant.applied()[i].f_W[f], Vec3::Zero()) << "t " << v.plant.time();
          }
        }
        EXPECT_LT((total - standing).norm(), 1e-9) << "robot " << i << " t " << v.plant.time();
      }
      swing_peak_ = std::max(swing_peak_, v.plant.swing_force_window());
    }
    const TeamInput& u0_;
    int swing_rows_ = 0;
    double swing_peak_ = 0.0;
  } watch(u0);
  const RunSummary s = ClosedLoop(c).Run(&watch);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  EXPECT_GT(watch.swing_rows_, 0);  // the trot lifted feet before the first plan
  EXPECT_EQ(watch.swing_peak_, 0.0);
}

// A solve that takes longer than the MPC period: the next one starts at the row where this one is
// done, and this plan still goes into force there (it used to be overwritten by the next one unapplied,
// so the team held the standing input for the whole run).
TEST(ClosedLoop, DelayModeAppliesEveryPlanWhenASolveTakesLongerThanThePeriod) {
  SimulationConfig c = TwoLaikagos(Gait::Stand());
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 50.0;  // > 33.3 ms
  c.solve_time.compensate = true;  // (uncompensated, 50 ms of latency tips the standing team in 0.18 s)
  c.solve_time.per_iteration_ms = 0.0;
  c.duration = 0.5;
  PlansInForce r;
  const RunSummary s = ClosedLoop(c).Run(&r);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  ASSERT_GE(r.plans_.size(), 8u);
  for (size_t j = 0; j + 1 < r.plans_.size(); ++j) {
    SCOPED_TRACE(j);
    // Plan j is in force from its start (the first: once solved, 50 ms) to the next one's.
    const long from = j == 0 ? 50 : std::lround(r.plans_[j].t0 * c.plant.rate);
    const long to = std::lround(r.plans_[j + 1].t0 * c.plant.rate);
    ASSERT_LT(from, to);
    ASSERT_LE(to, static_cast<long>(r.f_h_.size()));
    for (long row = from + 1; row < to - 1; ++row) {
      EXPECT_EQ(r.f_h_[static_cast<size_t>(row)], r.plans_[j].InputAt(1e-3 * static_cast<double>(row))[0].f_h)
          << "row " << row;
    }
  }
}

// first_solve: before_start applies the first plan from t = 0 (a controller that is ready before
// the robots start); every later plan still waits for its solve time.
TEST(ClosedLoop, DelayModeFirstSolveBeforeStartAppliesThePlanAtTimeZero) {
  SimulationConfig c = TwoLaikagos();
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 20.0;
  c.solve_time.first_solve = "before_start";
  c.duration = 0.2;
  PlansInForce r;
  const RunSummary s = ClosedLoop(c).Run(&r);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  ASSERT_GE(r.plans_.size(), 2u);
  const auto hand_force = [](const MpcPlan& p, long row) { return p.InputAt(1e-3 * static_cast<double>(row))[0].f_h; };
  EXPECT_EQ(r.f_h_[0], hand_force(r.plans_[0], 0));  // row 0 already applies the first plan
  // The second plan is applied 20 ms + its iterations (1 ms each) after its step, the first until then.
  const long row = std::lround(r.plans_[1].t0 * c.plant.rate);
  const long switch_row = std::lround((r.plans_[1].t0 + 1e-3 * (20.0 + r.iterations_[1])) * c.plant.rate);
  // (to a row: the switch time is compared with the row's time in floating point)
  long k = 0;
  while (k < static_cast<long>(r.f_h_.size()) && r.f_h_[static_cast<size_t>(k)] == hand_force(r.plans_[0], k)) ++k;
  EXPECT_GT(k, row);
  EXPECT_NEAR(static_cast<double>(k), static_cast<double>(switch_row), 1.0);
  ASSERT_LT(k, static_cast<long>(r.f_h_.size()));
  EXPECT_EQ(r.f_h_[static_cast<size_t>(k)], hand_force(r.plans_[1], k));
}

// Delay compensation: each solve after the first plans from the state the plan in force will have
// reached when the solve is done (the last step's modelled delay ahead) and starts its plan there.
// That prediction is much closer to the plant's state at that time than the measurement it started
// from, for every body.
TEST(ClosedLoop, DelayCompensationPlansFromTheStateAtTheEndOfTheExpectedSolveTime) {
  SimulationConfig c = TwoLaikagos();
  c.commands = {CommandSegment{0.0, VelocityCommand{0.3, 0.0, 0.0}}};
  c.delay_by_solve_time = true;
  c.solve_time.fixed_ms = 25.0;
  c.solve_time.per_iteration_ms = 2.0;
  c.solve_time.compensate = true;
  c.solve_time.first_solve = "before_start";  // a delayed converged first solve (53 ms) tips the trot
  c.duration = 1.0;
  class Record final : public RunObserver {
   public:
    void OnPlantStep(const PlantStepView& v) override { states_.push_back(v.plant.state()); }
    void OnMpcStep(const MpcStepView& v) override {
      // The step runs before the row it was measured at is recorded.
      steps_.push_back({v.time, v.plan.t0, static_cast<long>(states_.size())});
      starts_.push_back(v.plan.x[0]);
    }
    struct Step {
      double time, t0;
      long measured_row;
    };
    std::vector<TeamState> states_, starts_;
    std::vector<Step> steps_;
  } r;
  const RunSummary s = ClosedLoop(c).Run(&r);
  EXPECT_EQ(s.outcome, RunOutcome::kCompleted);
  ASSERT_GE(r.steps_.size(), 10u);
  int compared = 0;
  for (size_t j = 2; j < r.steps_.size(); ++j) {
    SCOPED_TRACE(j);
    EXPECT_EQ(r.steps_[j].t0, r.steps_[j].time);
    const long measured_row = r.steps_[j].measured_row;
    const long at_row = std::lround(r.steps_[j].time * c.plant.rate);
    ASSERT_GT(at_row, measured_row + 20);  // 25 ms + 2 ms per iteration ahead, to the ms
    const double d = static_cast<double>(at_row - measured_row) / c.plant.rate;
    // Every compensated plan starts on the MPC grid (at the first plant row of an instant k / rate).
    const double k = std::floor(r.steps_[j].time * c.mpc_rate + 1e-6);
    EXPECT_EQ(at_row, static_cast<long>(std::ceil(k / c.mpc_rate * c.plant.rate - 1e-9)));
    if (at_row >= static_cast<long>(r.states_.size())) break;
    const TeamState& then = r.states_[static_cast<size_t>(measured_row)];
    const TeamState& now = r.states_[static_cast<size_t>(at_row)];
    for (size_t b = 0; b < now.size(); ++b) {
      const double stale = (then[b].p - now[b].p).norm() + d * (then[b].v - now[b].v).norm();
      const double predicted = (r.starts_[j][b].p - now[b].p).norm() + d * (r.starts_[j][b].v - now[b].v).norm();
      EXPECT_LT(predicted, 0.05 * stale) << "body " << b;  // exact but for touchdowns inside the solve
    }
    ++compared;
  }
  EXPECT_GE(compared, 20);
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
