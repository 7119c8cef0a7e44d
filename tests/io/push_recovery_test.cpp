// Push recovery by capture-point footholds (issue 10): the same push, at the gait phase where the
// nominal footholds do worst, survived with the reference footholds at the capture point and lost
// without them. Thresholds from the issue (payload within 10 cm), never from a previous run.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "testing/scratch_dir.hpp"

namespace caravan {
namespace {

std::string Outcome(const RunSummary& s) {
  if (!s.failure) return ToString(s.outcome);
  return std::string(ToString(s.outcome)) + " (" + Describe(*s.failure) + ")";
}

TEST(PushRecovery, CapturePointFootholdsSurviveAPushTheNominalFootholdsDoNot) {
  const Scenario s = LoadScenarioFile(testing::TestScenario("push_recovery.yaml"));
  ASSERT_GT(s.config.mpc.ocp.capture_point.gain, 0.0) << "the scenario should turn the feature on";
  const RunSummary with = ClosedLoop(s.config).Run();
  EXPECT_EQ(with.outcome, RunOutcome::kCompleted) << Outcome(with);
  EXPECT_LT(with.payload_max_displacement, 0.10);

  SimulationConfig off = s.config;
  off.mpc.ocp.capture_point.gain = 0.0;
  const RunSummary without = ClosedLoop(off).Run();
  EXPECT_EQ(without.outcome, RunOutcome::kFailed) << "without capture-point footholds: " << Outcome(without);
  std::printf("push_recovery: with %s (payload %.3f m), without %s\n", Outcome(with).c_str(),
              with.payload_max_displacement, Outcome(without).c_str());
}

}  // namespace
}  // namespace caravan
