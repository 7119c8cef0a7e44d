// The experiments on the full-body plant (issue 9): the shipped scenarios/full_body/*.yaml, articulated
// robots in MuJoCo with a whole-body controller each, judged by the outcome a user cares about.
// Thresholds come from the issue, never from a previous run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;

Scenario FullBody(const std::string& name) {
  return LoadScenarioFile((fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "full_body" / (name + ".yaml")).string());
}

std::string Outcome(const RunSummary& s) {
  if (!s.failure) return ToString(s.outcome);
  return std::string(ToString(s.outcome)) + " (" + Describe(*s.failure) + ")";
}

long CountOf(const RunSummary& s, FailureCheck c) { return s.failure_counts[static_cast<size_t>(c)]; }

long Saturated(const RunSummary& s) {
  long n = 0;
  for (const FullBodyRobotStatus& r : s.full_body->robots) {
    for (long g : r.saturated_steps) n += g;
  }
  return n;
}

RunSummary RunFullBody(const Scenario& scenario) {
  EXPECT_EQ(scenario.config.plant_model, "mujoco");
  ClosedLoop loop(scenario.config);
  const RunSummary s = loop.Run();
  EXPECT_EQ(s.plant, "mujoco");
  EXPECT_TRUE(s.full_body.has_value());
  EXPECT_EQ(s.full_body->simulator_warnings, 0);
  return s;
}

TEST(FullBodyExperiments, TwoLaikagosStandWithTheBeamWithoutDriftOrSaturation) {
  const Scenario scenario = FullBody("stand");
  EXPECT_TRUE(scenario.warnings.empty());
  const RunSummary s = RunFullBody(scenario);
  ASSERT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  EXPECT_NEAR(s.simulated_time, 5.0, 1e-9);
  EXPECT_LT(s.payload_max_displacement, 0.01);
  EXPECT_EQ(Saturated(s), 0);
  for (const FullBodyRobotStatus& r : s.full_body->robots) {
    EXPECT_LT(r.slip_distance, 0.01);  // feet that stand do not slide
    EXPECT_LT(r.max_grasp_force, 200.0);
  }
}

TEST(FullBodyExperiments, TrotAt03MetersPerSecondTracksTheCommand) {
  const RunSummary s = RunFullBody(FullBody("trot"));
  ASSERT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  EXPECT_NEAR(s.simulated_time, 10.0, 1e-9);
  EXPECT_LT(s.velocity_error_mean, 0.05);                    // after 2 s (velocity_error_from)
  EXPECT_GT(s.payload_final_position.x(), 0.8 * 0.3 * 10.0);  // it went somewhere
  EXPECT_EQ(CountOf(s, FailureCheck::kFallen), 0);
  EXPECT_EQ(CountOf(s, FailureCheck::kGraspTorn), 0);
  EXPECT_GT(s.landings, 4 * 2 * 10);  // every foot stepped about twice a second
}

TEST(FullBodyExperiments, CrawlCarriesTheBeam) {
  const RunSummary s = RunFullBody(FullBody("crawl"));
  ASSERT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  EXPECT_LT(s.velocity_error_mean, 0.05);
  EXPECT_GT(s.payload_final_position.x(), 0.8 * 0.3 * 10.0);
  EXPECT_EQ(CountOf(s, FailureCheck::kFallen), 0);
}

TEST(FullBodyExperiments, HeterogeneousTeamOfThreeWalksWithThreeGaits) {
  const RunSummary s = RunFullBody(FullBody("team3"));
  ASSERT_EQ(s.outcome, RunOutcome::kCompleted) << Outcome(s);
  EXPECT_LT(s.velocity_error_mean, 0.05);
  EXPECT_GT(s.payload_final_position.x(), 0.8 * 0.3 * 10.0);
  EXPECT_EQ(CountOf(s, FailureCheck::kFallen), 0);
  EXPECT_EQ(s.full_body->robots.size(), 3u);
}

// A grasp that cannot hold is reported as torn, in its own units, and ends the run.
TEST(FullBodyExperiments, AnImpossibleGraspToleranceTearsTheGrasp) {
  Scenario scenario = FullBody("stand");
  scenario.config.failures.grasp_tolerance = 1e-9;
  scenario.config.duration = 0.5;
  const RunSummary s = RunFullBody(scenario);
  ASSERT_EQ(s.outcome, RunOutcome::kFailed);
  ASSERT_TRUE(s.failure);
  EXPECT_EQ(s.failure->check, FailureCheck::kGraspTorn) << Outcome(s);
  EXPECT_GT(s.failure->value, 1e-9);
  EXPECT_NE(Describe(*s.failure).find("grasp weld violated by"), std::string::npos);
}

TEST(FullBodyScenarios, ThePaperPayloadInertiaIsReplacedWithAWarningOnlyOnMujoco) {
  const std::string body = R"(name: x
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15]}
robots:
  - {preset: laikago, handle: [1.2, 0, 0]}
  - {preset: laikago, handle: [-1.2, 0, 0]}
)";
  const Scenario srbd = LoadScenarioText(body, "x.yaml");
  EXPECT_TRUE(srbd.warnings.empty());
  EXPECT_DOUBLE_EQ(srbd.config.team.payload.inertia(0, 0), 1.6);
  const Scenario mj = LoadScenarioText(body + "plant: mujoco\n", "x.yaml");
  ASSERT_EQ(mj.warnings.size(), 1u);
  EXPECT_NE(mj.warnings[0].find("x.yaml:2:"), std::string::npos) << mj.warnings[0];
  EXPECT_NE(mj.warnings[0].find("triangle inequality"), std::string::npos) << mj.warnings[0];
  EXPECT_TRUE(IsPhysicalInertia(mj.config.team.payload.inertia));
  EXPECT_NEAR(mj.config.team.payload.inertia(1, 1), 16.0 / 12.0 * (4.2 * 4.2 + 0.15 * 0.15), 1e-12);
  // The long form and the shorthand are the same plant; a robot without preset is refused.
  EXPECT_EQ(LoadScenarioText(body + "plant: {model: mujoco}\n", "x.yaml").config.plant_model, "mujoco");
  try {
    LoadScenarioText("name: x\nplant: mujoco\nrobots:\n  - {handle: [0, 0, 0]}\n", "y.yaml");
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("needs a preset"), std::string::npos) << e.what();
  }
  try {
    LoadScenarioText(body + "plant: bullet\n", "z.yaml");
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown plant 'bullet'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace caravan
