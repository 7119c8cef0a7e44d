// The paper's experiments (DESIGN §6), run in closed loop from the shipped scenario files, judged by
// the outcome a user cares about. Thresholds come from the issue, never from a previous run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;

Scenario Shipped(const std::string& name) {
  return LoadScenarioFile((fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / (name + ".yaml")).string());
}

// Watches every plant step independently of the failure checks.
class Watch final : public RunObserver {
 public:
  void OnPlantStep(const PlantStepView& v) override {
    const Plant& plant = v.plant;
    const BodyState& payload = plant.state()[0];
    if (first_) {
      start_xy_ = payload.p.head<2>();
      first_ = false;
    }
    max_payload_displacement_ = std::max(max_payload_displacement_, (payload.p.head<2>() - start_xy_).norm());
    final_payload_ = payload.p;
    for (size_t i = 0; i < plant.feet_W().size(); ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) {
        if (!plant.contacts()[i][f]) continue;
        const Vec3& p = plant.feet_W()[i][f];
        for (const Ditch& d : plant.terrain().ditches) {
          deepest_in_ditch_ = std::max(deepest_in_ditch_, d.Constraint(p.x(), p.y()));
        }
      }
    }
  }
  double max_payload_displacement_ = 0.0;
  double deepest_in_ditch_ = -1e9;  ///< > 0: some stance foot was inside a ditch
  Vec3 final_payload_ = Vec3::Zero();

 private:
  bool first_ = true;
  Vec2 start_xy_ = Vec2::Zero();
};

std::string Outcome(const RunSummary& s) {
  if (!s.failure) return ToString(s.outcome);
  return std::string(ToString(s.outcome)) + " (" + Describe(*s.failure) + ")";
}

long CountOf(const RunSummary& s, FailureCheck c) { return s.failure_counts[static_cast<size_t>(c)]; }

// Issue 10's target for the plans: at most 1 % of the MPC steps over a tolerance (each reported as
// such, never as a success).
void ExpectPlansWithinTolerance(const RunSummary& s, const std::string& name) {
  ASSERT_GT(s.mpc_steps, 0);
  EXPECT_LE(static_cast<double>(s.plan_over_tolerance_steps), 0.01 * static_cast<double>(s.mpc_steps))
      << name << ": " << s.plan_over_tolerance_steps << " of " << s.mpc_steps << " plans over a tolerance";
  EXPECT_EQ(s.plan_over_tolerance_successes, 0) << name << ": plans over a tolerance reported as a success";
  EXPECT_LE(s.status_counts[static_cast<size_t>(SqpStatus::kOverTolerance)], s.plan_over_tolerance_steps) << name;
  std::printf("%s: %ld of %ld plans over a tolerance; unilateral %.2f N, friction %.2f N at most; %ld plans above "
              "1000x the median cost\n",
              name.c_str(), s.plan_over_tolerance_steps, s.mpc_steps,
              s.plan_violation_max[static_cast<size_t>(ConstraintKind::kUnilateral)],
              s.plan_violation_max[static_cast<size_t>(ConstraintKind::kFriction)], s.plan_cost_outlier_steps);
}

// issue 10 item 3: every run reports each robot's largest leg joint torques (srbd: the applied foot
// forces through the closed-form leg) against its URDF limits; every loaded foot was one the leg can
// reach; the knees carried the weight. With mpc.constraints.actuator on, the torques stay within the
// limits up to the actuator tolerance. Prints the peaks for the record (README).
void ExpectJointTorquesReported(const Scenario& scenario, const RunSummary& s) {
  const std::string& name = scenario.name;
  ASSERT_EQ(s.joint_torque_peak.size(), scenario.config.team.robots.size()) << name;
  const double tolerance = scenario.config.mpc.sqp.tolerance[ConstraintKind::kActuator];
  for (size_t i = 0; i < s.joint_torque_peak.size(); ++i) {
    const RunSummary::JointTorquePeak& p = s.joint_torque_peak[i];
    EXPECT_EQ(p.unreachable_steps, 0) << name << " robot " << i + 1;
    EXPECT_TRUE(p.torque.allFinite()) << name;
    EXPECT_GT(p.torque(2), 0.0) << name << " robot " << i + 1 << ": no knee torque";
    EXPECT_EQ(p.limit, scenario.config.team.robots[i].leg_torque_limit) << name;
    if (scenario.config.mpc.ocp.constraints.actuator) {
      for (int j = 0; j < 3; ++j) EXPECT_LE(p.torque(j), p.limit(j) + tolerance) << name << " joint kind " << j;
    }
    std::printf("%s robot %zu: largest leg joint torques hip %.1f, thigh %.1f, calf %.1f N m (limits %.1f, %.1f, "
                "%.1f)\n",
                name.c_str(), i + 1, p.torque(0), p.torque(1), p.torque(2), p.limit(0), p.limit(1), p.limit(2));
  }
}

// What the plant cut from the plans stayed within the budgets (issue 10): over every window the
// friction cone removed, and the swing feet dropped, less than the documented fractions of the
// team's weight, for each budget check the scenario makes fatal (push, ramp and ditches leave the
// ones they exceed counted only, saying so in their files). Also prints the peaks for the record.
void ExpectCutsWithinBudget(const Scenario& scenario, const RunSummary& s) {
  const std::string& name = scenario.name;
  const auto& fatal = scenario.config.failures.fatal;
  EXPECT_GT(s.friction_cutoff_limit, 0.0);
  EXPECT_GT(s.swing_force_limit, 0.0);
  if (fatal[static_cast<size_t>(FailureCheck::kFrictionCutoff)]) {
    EXPECT_LE(s.friction_removed_window_peak, s.friction_cutoff_limit)
        << name << ": friction cut-off peak at t = " << s.friction_removed_window_peak_time << " s";
    EXPECT_EQ(CountOf(s, FailureCheck::kFrictionCutoff), 0) << name;
  }
  if (fatal[static_cast<size_t>(FailureCheck::kSwingForceDropped)]) {
    EXPECT_LE(s.swing_force_window_peak, s.swing_force_limit)
        << name << ": swing force peak at t = " << s.swing_force_window_peak_time << " s";
    EXPECT_EQ(CountOf(s, FailureCheck::kSwingForceDropped), 0) << name;
  }
  std::printf("%s: friction cut %.3f N s over %.2f s at most (budget %.3f), %.1f N s in all; swing force dropped "
              "%.3f N s at most (budget %.3f), %.1f N s in all\n",
              name.c_str(), s.friction_removed_window_peak, s.budget_window, s.friction_cutoff_limit,
              s.friction_removed_impulse, s.swing_force_window_peak, s.swing_force_limit, s.swing_force_impulse);
}

TEST(Experiments, PushKeepsThePayloadWithin5cmAndNobodyFallsOrLetsGo) {
  const Scenario s = Shipped("push");
  ASSERT_FALSE(s.config.disturbances.empty());
  ClosedLoop loop(s.config);
  Watch watch;
  const RunSummary sum = loop.Run(&watch);
  EXPECT_EQ(sum.outcome, RunOutcome::kCompleted) << Outcome(sum);
  EXPECT_DOUBLE_EQ(sum.simulated_time, s.config.duration);
  EXPECT_LT(watch.max_payload_displacement_, 0.05);
  EXPECT_EQ(CountOf(sum, FailureCheck::kFallen), 0);
  EXPECT_EQ(CountOf(sum, FailureCheck::kGripLost), 0);
  ExpectPlansWithinTolerance(sum, "push");
  ExpectCutsWithinBudget(s, sum);
  ExpectJointTorquesReported(s, sum);
  RecordProperty("max_payload_displacement_m", std::to_string(watch.max_payload_displacement_));
  std::printf("push: max payload displacement %.4f m, outcome %s\n", watch.max_payload_displacement_,
              Outcome(sum).c_str());
}

TEST(Experiments, DitchesNoStanceFootInADitchAndThePayloadCrossesTheField) {
  const Scenario s = Shipped("ditches");
  const auto& ditches = s.config.terrain.ditches;
  ASSERT_EQ(ditches.size(), 12u);
  double far_edge = -1e9;
  for (const Ditch& d : ditches) far_edge = std::max(far_edge, -d.c / d.a + 0.5 * d.width);
  ClosedLoop loop(s.config);
  Watch watch;
  const RunSummary sum = loop.Run(&watch);
  EXPECT_EQ(sum.outcome, RunOutcome::kCompleted) << Outcome(sum);
  EXPECT_EQ(CountOf(sum, FailureCheck::kFootInDitch), 0);
  EXPECT_LE(watch.deepest_in_ditch_, 0.0) << "a stance foot was " << watch.deepest_in_ditch_ << " m inside a ditch";
  ExpectPlansWithinTolerance(sum, "ditches");
  EXPECT_GT(watch.final_payload_.x(), far_edge) << "the payload did not reach the far side (x = " << far_edge << ")";
  ExpectCutsWithinBudget(s, sum);
  ExpectJointTorquesReported(s, sum);
  std::printf("ditches: payload at x = %.3f (far edge %.3f), closest stance foot %.4f m from a ditch, %s\n",
              watch.final_payload_.x(), far_edge, -watch.deepest_in_ditch_, Outcome(sum).c_str());
}

TEST(Experiments, RampTheTeamCarriesThePayloadToTheTopPlateau) {
  const Scenario s = Shipped("ramp");
  const auto* ramp = dynamic_cast<const RampTerrain*>(s.config.terrain.height.get());
  ASSERT_NE(ramp, nullptr);
  ClosedLoop loop(s.config);
  Watch watch;
  const RunSummary sum = loop.Run(&watch);
  EXPECT_EQ(sum.outcome, RunOutcome::kCompleted) << Outcome(sum);
  EXPECT_EQ(CountOf(sum, FailureCheck::kFallen), 0);
  EXPECT_EQ(CountOf(sum, FailureCheck::kGripLost), 0);
  ExpectPlansWithinTolerance(sum, "ramp");
  // On the plateau: the ground under the payload within 5 % of the ramp's full height.
  const double ground = ramp->Height(watch.final_payload_.x(), watch.final_payload_.y());
  EXPECT_GE(ground - ramp->base(), 0.95 * ramp->H()) << "payload ended at x = " << watch.final_payload_.x();
  ExpectCutsWithinBudget(s, sum);
  ExpectJointTorquesReported(s, sum);
  std::printf("ramp: payload at x = %.3f over ground %.3f m (H = %.2f), %s\n", watch.final_payload_.x(), ground,
              ramp->H(), Outcome(sum).c_str());
}

// 10 s at the commanded speed after the first second, mean speed error below 0.1 m/s, no failure.
// `actuator`: with mpc.constraints.actuator on (issue 10 item 3), which the checks below then hold to
// the limits: every plan's leg and hand torques within the actuator tolerance (at most 1 % of the
// plans over any tolerance), the plant's leg torques within the URDF efforts, each hand torque axis
// within hand_torque_limit (|tau_h| <= sqrt(3) of it).
// `arm_joints`: with mpc.constraints.arm_joints on (the arm-joint polytope), held to the same plan
// tolerance. `line_search`: with mpc.sqp.rti_line_search on, which the limits need on some scenarios
// (README, "Actuator limits").
void ExpectCarriesAtTheCommandedSpeed(const std::string& name, bool actuator = false, bool arm_joints = false,
                                      bool line_search = false) {
  Scenario s = Shipped(name);
  if (actuator) {
    s.config.mpc.ocp.constraints.actuator = true;
    s.name += " with the actuator limits";
  }
  if (arm_joints) {
    s.config.mpc.ocp.constraints.arm_joints = true;
    s.name += " with the arm-joint limits";
  }
  if (line_search) {
    s.config.mpc.sqp.rti_line_search = true;
    s.name += " and the line search";
  }
  ASSERT_GE(s.config.duration - s.config.velocity_error_from, 10.0 - 1e-9);
  ASSERT_NEAR(s.config.velocity_error_from, 1.0, 1e-12);
  double speed = 0.0;
  for (const auto& c : s.config.commands) speed = std::max(speed, std::hypot(c.command.vx, c.command.vy));
  ASSERT_GE(speed, 0.3) << "a walking speed";
  ClosedLoop loop(s.config);
  const RunSummary sum = loop.Run();
  EXPECT_EQ(sum.outcome, RunOutcome::kCompleted) << name << ": " << Outcome(sum);
  EXPECT_DOUBLE_EQ(sum.simulated_time, s.config.duration);
  EXPECT_LT(sum.velocity_error_mean, 0.1) << name;
  ExpectPlansWithinTolerance(sum, name);
  ExpectCutsWithinBudget(s, sum);
  ExpectJointTorquesReported(s, sum);
  if (actuator) {
    const double tolerance = s.config.mpc.sqp.tolerance[ConstraintKind::kActuator];
    ASSERT_EQ(sum.hand_wrench_peak.size(), s.config.team.robots.size());
    for (size_t i = 0; i < sum.hand_wrench_peak.size(); ++i) {
      const double limit = s.config.team.robots[i].hand_torque_limit;
      ASSERT_TRUE(std::isfinite(limit)) << name << ": the preset has a hand torque limit";
      EXPECT_LE(sum.hand_wrench_peak[i].torque, std::sqrt(3.0) * (limit + tolerance)) << name << " robot " << i + 1;
      std::printf("%s robot %zu: largest hand torque %.1f N m (box %.1f per axis)\n", s.name.c_str(), i + 1,
                  sum.hand_wrench_peak[i].torque, limit);
    }
  }
  for (int c = 0; c < kNumFailureChecks; ++c) {
    EXPECT_EQ(sum.failure_counts[static_cast<size_t>(c)], 0) << ToString(static_cast<FailureCheck>(c));
  }
  std::printf("%s: mean payload speed error %.4f m/s (max %.4f) at %.2f m/s, %s\n", name.c_str(),
              sum.velocity_error_mean, sum.velocity_error_max, speed, Outcome(sum).c_str());
}

TEST(Experiments, TrotCarriesAtTheCommandedSpeed) { ExpectCarriesAtTheCommandedSpeed("trot"); }
TEST(Experiments, CrawlCarriesAtTheCommandedSpeed) { ExpectCarriesAtTheCommandedSpeed("crawl"); }
TEST(Experiments, PronkCarriesAtTheCommandedSpeed) { ExpectCarriesAtTheCommandedSpeed("pronk"); }
TEST(Experiments, TeamOfThreeCarriesAtTheCommandedSpeed) { ExpectCarriesAtTheCommandedSpeed("team3"); }
TEST(Experiments, TeamOfFourCarriesAtTheCommandedSpeed) { ExpectCarriesAtTheCommandedSpeed("team4"); }
// team8's bounded first solve (issue 11): one SQP iteration, the full QP step, one QP solve -- what
// lets delay mode run it in about one iteration's time. With the line search the same iteration
// rejects the full step and re-solves (refinements) or backtracks, at two to three times the cost.
TEST(Experiments, TeamOfEightFirstSolveIsOneFullStep) {
  for (bool line_search : {false, true}) {
    SCOPED_TRACE(line_search);
    Scenario s = Shipped("team8");
    ASSERT_FALSE(s.config.mpc.sqp.first_line_search);
    s.config.mpc.sqp.first_line_search = line_search;
    s.config.duration = 0.001;  // the first MPC step only
    ClosedLoop loop(s.config);
    loop.Run();
    const MpcStats& st = loop.mpc().stats();
    EXPECT_EQ(st.iterations, 1);
    if (!line_search) {
      EXPECT_EQ(st.line_search_alpha, 1.0);
      EXPECT_EQ(st.refinements, 0);
    } else {
      EXPECT_TRUE(st.line_search_alpha < 1.0 || st.refinements > 0) << st.line_search_alpha;
    }
  }
}

// The first solve with the actuator limits on (issue 10): near the optimum the Gauss-Newton step still
// moves tens of newtons of foot force inside the friction cones (W_f = 1e-8 makes that free) into a
// leg-torque penalty inactive where it was linearized, and no backtrack of it lowers the merit.
// Without the Levenberg-Marquardt retries that ends the solve as line_search_failed; with them a
// damped step is taken and the solve ends converged, at a cost no higher.
TEST(Experiments, FirstSolveWithTheActuatorLimitsConvergesWhereTheLineSearchAloneFails) {
  for (const char* name : {"trot", "team3"}) {
    SCOPED_TRACE(name);
    MpcStats without, with;
    for (int retries : {0, SqpSettings{}.proximal_retries}) {
      Scenario s = Shipped(name);
      s.config.mpc.ocp.constraints.actuator = true;
      s.config.mpc.sqp.proximal_retries = retries;
      s.config.duration = 0.001;  // the first MPC step only
      ClosedLoop loop(s.config);
      loop.Run();
      (retries == 0 ? without : with) = loop.mpc().stats();
    }
    EXPECT_EQ(without.status, SqpStatus::kLineSearchFailed);  // what the retries are for
    EXPECT_EQ(without.proximal_solves, 0);
    EXPECT_EQ(with.status, SqpStatus::kConverged) << ToString(with.status);
    EXPECT_GT(with.proximal_solves, 0);
    EXPECT_EQ(with.over_tolerance, ConstraintKind::kCount);
    EXPECT_LE(with.cost, without.cost * (1.0 + 1e-9));
  }
}

// Eight robots, N = 30, in delay mode with the delay compensation and a bounded first solve (issue 11).
TEST(Experiments, TeamOfEightCarriesAtTheCommandedSpeedInDelayMode) { ExpectCarriesAtTheCommandedSpeed("team8"); }
// The walking gaits that hold the actuator limits (issue 10 item 3; the others do not yet: README).
TEST(Experiments, TrotCarriesAtTheCommandedSpeedWithinTheActuatorLimits) {
  ExpectCarriesAtTheCommandedSpeed("trot", true);
}
TEST(Experiments, TeamOfThreeCarriesAtTheCommandedSpeedWithinTheActuatorLimits) {
  ExpectCarriesAtTheCommandedSpeed("team3", true);
}
TEST(Experiments, TeamOfFourCarriesAtTheCommandedSpeedWithinTheActuatorLimits) {
  ExpectCarriesAtTheCommandedSpeed("team4", true);
}
// With the line search in every real-time iteration (and its Levenberg-Marquardt retries) the crawl
// holds the legs' limits and the hand box too, and the gaits hold the arm-joint polytope.
TEST(Experiments, CrawlCarriesAtTheCommandedSpeedWithinTheActuatorLimitsWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("crawl", true, false, true);
}
TEST(Experiments, TrotCarriesAtTheCommandedSpeedWithinTheArmJointLimitsWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("trot", false, true, true);
}
TEST(Experiments, TrotCarriesAtTheCommandedSpeedWithinEveryLimitWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("trot", true, true, true);
}
TEST(Experiments, PronkCarriesAtTheCommandedSpeedWithinTheArmJointLimitsWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("pronk", false, true, true);
}
TEST(Experiments, TeamOfThreeCarriesAtTheCommandedSpeedWithinTheArmJointLimitsWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("team3", false, true, true);
}
TEST(Experiments, TeamOfFourCarriesAtTheCommandedSpeedWithinTheArmJointLimitsWithTheLineSearch) {
  ExpectCarriesAtTheCommandedSpeed("team4", false, true, true);
}

}  // namespace
}  // namespace caravan
