// Robustness sweeps (caravan/io/sweep.hpp): trial parameters reproducible from (seed, index), a fixed
// parameter fixed without moving the others, ranges and bodies validated with messages naming the
// option, trial scenarios that load with exactly the push (and plant errors) asked for, and the
// survival statistics on hand-made tables whose answers are worked out by hand.
#include "caravan/io/sweep.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "caravan/sim/simulation.hpp"
#include "testing/scratch_dir.hpp"

namespace caravan {
namespace {

using caravan::testing::ReadFile;
using caravan::testing::TestScenario;

struct Loaded {
  std::string yaml;
  Scenario scenario;
};

Loaded ShortPush() {
  const std::string path = TestScenario("short_push.yaml");
  return {ReadFile(path), LoadScenarioFile(path)};
}

SweepSpec Resolve(const SweepArgs& args, const Scenario& scenario) {
  SweepSpec spec;
  const std::string error = ResolveSweepSpec(args, scenario, &spec);
  EXPECT_EQ(error, "");
  return spec;
}

std::string ResolveError(const SweepArgs& args) {
  SweepSpec spec;
  return ResolveSweepSpec(args, ShortPush().scenario, &spec);
}

void ExpectSameTrial(const SweepTrial& a, const SweepTrial& b) {
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.push_body, b.push_body);
  EXPECT_EQ(a.push_magnitude, b.push_magnitude);
  EXPECT_EQ(a.push_direction, b.push_direction);
  EXPECT_EQ(a.push_start, b.push_start);
  EXPECT_EQ(a.push_duration, b.push_duration);
  EXPECT_EQ(a.mass_error, b.mass_error);
  EXPECT_EQ(a.friction, b.friction);
}

TEST(Sweep, TrialParametersDependOnlyOnSeedAndIndex) {
  const Scenario s = ShortPush().scenario;
  SweepArgs args;
  args.trials = 8;
  args.seed = 42;
  args.mass_error = "-0.5:1";
  args.friction = "0.3:1";
  const SweepSpec spec = Resolve(args, s);
  args.trials = 500;  // more trials leave the first ones as they were
  const SweepSpec more = Resolve(args, s);
  args.seed = 43;
  const SweepSpec other = Resolve(args, s);
  long differs = 0;
  for (long i = 0; i < spec.trials; ++i) {
    ExpectSameTrial(SampleTrial(spec, i), SampleTrial(spec, i));
    ExpectSameTrial(SampleTrial(spec, i), SampleTrial(more, i));
    if (SampleTrial(other, i).push_magnitude != SampleTrial(spec, i).push_magnitude) ++differs;
  }
  EXPECT_EQ(differs, spec.trials) << "another seed draws other values";
  EXPECT_NE(SampleTrial(spec, 0).push_magnitude, SampleTrial(spec, 1).push_magnitude);
}

TEST(Sweep, DrawsCoverTheirRangesAndEveryBody) {
  const Scenario s = ShortPush().scenario;
  SweepArgs args;
  args.trials = 400;
  args.push_body = "robot1,robot2,payload";
  args.push_magnitude = "10:20";
  args.push_direction = "-90:90";
  args.mass_error = "-0.5:1";
  const SweepSpec spec = Resolve(args, s);
  std::set<std::string> bodies;
  double lo = 1e9, hi = -1e9;
  for (long i = 0; i < spec.trials; ++i) {
    const SweepTrial t = SampleTrial(spec, i);
    bodies.insert(t.push_body);
    EXPECT_GE(t.push_magnitude, 10.0);
    EXPECT_LT(t.push_magnitude, 20.0);
    EXPECT_GE(t.push_direction, -90.0);
    EXPECT_LT(t.push_direction, 90.0);
    EXPECT_GE(t.mass_error, -0.5);
    EXPECT_LT(t.mass_error, 1.0);
    EXPECT_GE(t.push_start, spec.push_start.lo);
    EXPECT_LE(t.push_start, spec.push_start.hi);
    lo = std::min(lo, t.push_magnitude);
    hi = std::max(hi, t.push_magnitude);
  }
  EXPECT_EQ(bodies.size(), 3u);
  // 400 uniform draws leave no gap of more than a few percent at either end.
  EXPECT_LT(lo, 10.5);
  EXPECT_GT(hi, 19.5);
}

TEST(Sweep, OneValueFixesTheParameterAndLeavesTheOthersAsTheyWere) {
  const Scenario s = ShortPush().scenario;
  SweepArgs args;
  args.trials = 16;
  const SweepSpec varied = Resolve(args, s);
  args.push_magnitude = "150";
  const SweepSpec fixed = Resolve(args, s);
  EXPECT_TRUE(fixed.push_magnitude.Fixed());
  for (long i = 0; i < fixed.trials; ++i) {
    const SweepTrial a = SampleTrial(varied, i), b = SampleTrial(fixed, i);
    EXPECT_EQ(b.push_magnitude, 150.0);
    EXPECT_EQ(a.push_direction, b.push_direction);
    EXPECT_EQ(a.push_start, b.push_start);
    EXPECT_EQ(a.push_body, b.push_body);
  }
  const auto params = VariedParameters(fixed);
  EXPECT_EQ(std::count(params.begin(), params.end(), "push_magnitude"), 0);
  EXPECT_EQ(std::count(params.begin(), params.end(), "push_direction"), 1);
}

TEST(Sweep, DefaultsComeFromTheScenario) {
  const Scenario s = ShortPush().scenario;
  const SweepSpec spec = Resolve(SweepArgs{}, s);
  // short_push: the first push at 0.5 s for 0.3 s; robot 1 trots.
  const Disturbance& first = s.config.disturbances.front();
  const double period = s.config.gaits[0].GaitAt(first.start_time).period;
  EXPECT_EQ(spec.push_start.lo, first.start_time);
  EXPECT_DOUBLE_EQ(spec.push_start.hi, first.start_time + period);
  EXPECT_EQ(spec.push_duration.lo, first.duration);
  EXPECT_TRUE(spec.push_duration.Fixed());
  EXPECT_EQ(spec.push_magnitude.lo, 0.0);
  EXPECT_EQ(spec.push_magnitude.hi, 400.0);
  EXPECT_EQ(spec.push_bodies, (std::vector<std::string>{"robot1", "robot2"}));
  EXPECT_TRUE(spec.mass_error.Fixed());
  EXPECT_EQ(spec.mass_error.lo, 0.0);
  EXPECT_EQ(spec.friction.lo, s.config.plant.mu);
  EXPECT_FALSE(spec.set_mass);
  EXPECT_FALSE(spec.set_friction);
}

TEST(Sweep, BadRangesBodiesAndTrialCountsGetMessagesNamingTheOption) {
  auto with = [](auto set) {
    SweepArgs a;
    set(a);
    return ResolveError(a);
  };
  auto contains = [](const std::string& message, const std::string& part) {
    return message.find(part) != std::string::npos;
  };
  std::string e = with([](SweepArgs& a) { a.push_magnitude = "400:0"; });
  EXPECT_TRUE(contains(e, "--push-magnitude: '400:0': LO must not exceed HI")) << e;
  e = with([](SweepArgs& a) { a.push_magnitude = "lots"; });
  EXPECT_TRUE(contains(e, "--push-magnitude: 'lots': expected a number")) << e;
  e = with([](SweepArgs& a) { a.push_direction = "0:nan"; });
  EXPECT_TRUE(contains(e, "--push-direction")) << e;
  e = with([](SweepArgs& a) { a.push_magnitude = "-5:5"; });
  EXPECT_TRUE(contains(e, "--push-magnitude: '-5:5': must be >= 0")) << e;
  e = with([](SweepArgs& a) { a.push_start = "1:3"; });
  EXPECT_TRUE(contains(e, "--push-start: '1:3': must lie in [0, 2]")) << e;
  e = with([](SweepArgs& a) { a.mass_error = "-1:0"; });
  EXPECT_TRUE(contains(e, "--mass-error")) << e;
  e = with([](SweepArgs& a) { a.friction = "-0.1:0.5"; });
  EXPECT_TRUE(contains(e, "--friction")) << e;
  e = with([](SweepArgs& a) { a.push_body = "robot1,robot3"; });
  EXPECT_TRUE(contains(e, "--push-body: 'robot1,robot3': unknown body 'robot3': expected payload or robot1 to robot2"))
      << e;
  for (const char* body : {"robot0", "robot01", "robot", "Payload", "robot1,", ",robot1", ""}) {
    SweepArgs a;
    a.push_body = body;
    if (a.push_body.empty()) continue;  // "" is the default
    EXPECT_TRUE(contains(ResolveError(a), "--push-body")) << body;
  }
  e = with([](SweepArgs& a) { a.push_body = "robot1,robot1"; });
  EXPECT_TRUE(contains(e, "given twice")) << e;
  e = with([](SweepArgs& a) { a.trials = 0; });
  EXPECT_TRUE(contains(e, "--trials: 0")) << e;
  EXPECT_EQ(with([](SweepArgs& a) { a.push_body = "payload,robot2"; }), "");
}

TEST(Sweep, TrialScenarioLoadsWithExactlyThePushAndThePlantErrors) {
  const Loaded base = ShortPush();
  ASSERT_EQ(base.scenario.config.disturbances.size(), 2u);
  SweepArgs args;
  args.trials = 4;
  args.mass_error = "-0.5:1";
  args.friction = "0.3:0.9";
  args.push_body = "payload,robot2";
  const SweepSpec spec = Resolve(args, base.scenario);
  for (long i = 0; i < spec.trials; ++i) {
    const SweepTrial t = SampleTrial(spec, i);
    const Scenario trial = LoadScenarioText(TrialScenarioYaml(base.yaml, base.scenario, spec, t), "trial");
    const SimulationConfig& c = trial.config;
    ASSERT_EQ(c.disturbances.size(), 1u) << "the push replaces the scenario's disturbances";
    const Disturbance& d = c.disturbances[0];
    EXPECT_EQ(BodyName(d.body), t.push_body);
    EXPECT_EQ(d.start_time, t.push_start);
    EXPECT_EQ(d.duration, t.push_duration);
    EXPECT_NEAR(d.force_W.norm(), t.push_magnitude, 1e-9 * (1.0 + t.push_magnitude));
    EXPECT_NEAR(d.force_W.z(), 0.0, 0.0);
    EXPECT_NEAR(std::atan2(d.force_W.y(), d.force_W.x()),
                std::remainder(t.push_direction * 3.14159265358979323846 / 180.0, 2.0 * 3.14159265358979323846),
                1e-9);
    // The controller keeps its model; the plant gets the errors.
    EXPECT_EQ(c.team.payload.mass, base.scenario.config.team.payload.mass);
    ASSERT_TRUE(c.mismatch.payload_mass.has_value());
    EXPECT_NEAR(*c.mismatch.payload_mass, (1.0 + t.mass_error) * c.team.payload.mass, 1e-12);
    EXPECT_EQ(PlantTeam(c).payload.mass, *c.mismatch.payload_mass);
    EXPECT_EQ(c.plant.mu, t.friction);
    EXPECT_EQ(c.mpc.ocp.mu, base.scenario.config.mpc.ocp.mu);
    // Everything else as in the scenario.
    EXPECT_EQ(c.duration, base.scenario.config.duration);
    EXPECT_EQ(c.team.num_robots(), base.scenario.config.team.num_robots());
  }
}

TEST(Sweep, FrictionOnAScalarPlantKeepsItsModel) {
  const std::string yaml =
      "name: p\nduration: 1\nplant: srbd\nrobots:\n  - {preset: laikago, handle: [1.2, 0, 0], gait: trot}\n";
  const Scenario s = LoadScenarioText(yaml, "p");
  SweepArgs args;
  args.trials = 1;
  args.friction = "0.4";
  const SweepSpec spec = Resolve(args, s);
  const Scenario trial = LoadScenarioText(TrialScenarioYaml(yaml, s, spec, SampleTrial(spec, 0)), "trial");
  EXPECT_EQ(trial.config.plant_model, "srbd");
  EXPECT_EQ(trial.config.plant.mu, 0.4);
  EXPECT_FALSE(trial.config.mismatch.payload_mass.has_value()) << "no --mass-error: the plant's payload is untouched";
  // No disturbance in the scenario: pushes start at 40 % of the duration, for 0.8 s.
  EXPECT_DOUBLE_EQ(spec.push_start.lo, 0.4);
  EXPECT_EQ(spec.push_duration.lo, 0.8);
}

const std::filesystem::path kScratchRoot = caravan::testing::AddScratchRoot("caravan_sweep_test_");

TEST(Sweep, CollectReadsEachTrialsSummaryAndNamesTheOnesThatDidNotFinish) {
  const Loaded base = ShortPush();
  SweepArgs args;
  args.trials = 4;
  const SweepSpec spec = Resolve(args, base.scenario);
  const std::filesystem::path dir = caravan::testing::VacantPath(kScratchRoot, "collect");
  ASSERT_EQ(EmitSweep(dir.string(), base.yaml, base.scenario, spec, "/bin/caravan"), "");
  EXPECT_NE(EmitSweep(dir.string(), base.yaml, base.scenario, spec, "/bin/caravan"), "") << "not into a used folder";
  auto write = [&](const char* trial, const std::string& json) {
    std::filesystem::create_directories(dir / "trials" / trial / "run");
    std::ofstream(dir / "trials" / trial / "run" / "summary.json") << json;
  };
  // A failed run whose velocity error is undefined (summary.json writes NaN as null).
  write("0000", R"({"outcome": "failed", "failure": {"check": "fallen", "body": "robot1", "time": 0.75},
      "simulated_time": 0.75, "payload_tracking": {"max_displacement_m": 0.5, "position_error_max_m": 0.25,
      "position_error_rms_m": 0.125, "yaw_error_max_rad": 0.0625, "velocity_error_mean_mps": null}})");
  write("0001", R"({"outcome": "running"})");
  write("0002", "{not json");
  std::string error;
  const auto table = CollectSweep(dir.string(), &error);
  ASSERT_TRUE(table.has_value()) << error;
  ASSERT_EQ(table->rows.size(), 4u);
  const SweepResult& failed = table->rows[0];
  EXPECT_EQ(failed.outcome, "failed");
  EXPECT_TRUE(failed.Finished());
  EXPECT_FALSE(failed.Survived());
  EXPECT_EQ(failed.failure_check, "fallen");
  EXPECT_EQ(failed.failure_time, 0.75);
  EXPECT_EQ(failed.position_error_max, 0.25);
  EXPECT_TRUE(std::isnan(failed.velocity_error_mean));
  EXPECT_EQ(table->rows[1].outcome, "unfinished");
  EXPECT_EQ(table->rows[2].outcome, "bad_summary");
  EXPECT_EQ(table->rows[3].outcome, "not_run");
  // The parameters come back exactly as they were drawn.
  for (long i = 0; i < 4; ++i) ExpectSameTrial(table->rows[static_cast<size_t>(i)].trial, SampleTrial(spec, i));
  EXPECT_FALSE(CollectSweep((dir / "trials").string(), &error).has_value());
  EXPECT_NE(error.find("sweep.json"), std::string::npos) << error;
}

TEST(Sweep, SurvivalBinsCountTheTrialsInEachBin) {
  // Values 0, 10, ..., 90 over [0, 100] in 4 bins: [0, 25) holds 0, 10, 20; [25, 50) 30, 40; [50, 75)
  // 50, 60, 70; [75, 100] 80, 90. The trials at 20, 40 and 90 failed.
  std::vector<double> v;
  std::vector<bool> alive;
  for (int i = 0; i < 10; ++i) {
    v.push_back(10.0 * i);
    alive.push_back(i != 2 && i != 4 && i != 9);
  }
  const auto bins = SurvivalByValue(v, alive, 0.0, 100.0, 4);
  ASSERT_EQ(bins.size(), 4u);
  const long trials[] = {3, 2, 3, 2}, survived[] = {2, 1, 3, 1};
  for (size_t b = 0; b < 4; ++b) {
    EXPECT_EQ(bins[b].trials, trials[b]) << b;
    EXPECT_EQ(bins[b].survived, survived[b]) << b;
    EXPECT_EQ(bins[b].lo, 25.0 * static_cast<double>(b));
  }
  // The top edge belongs to the last bin.
  EXPECT_EQ(SurvivalByValue({100.0}, {true}, 0.0, 100.0, 4)[3].trials, 1);
}

TEST(Sweep, LargestMagnitudeSurvivedAtNinetyFivePercent) {
  // 10, 20, ..., 200 N; the pushes of 120, 180, 190 and 200 N were not survived. At or below 110 N every
  // trial survived (11/11); at 120 N 11/12 = 91.7 %, and the rate never climbs back to 95 % (16/17 =
  // 94.1 % at 170 N is the best after it): 110 N.
  std::vector<double> v;
  std::vector<bool> alive;
  for (int i = 1; i <= 20; ++i) {
    v.push_back(10.0 * i);
    alive.push_back(i != 12 && i != 18 && i != 19 && i != 20);
  }
  EXPECT_EQ(LargestValueSurvivedAtRate(v, alive, 0.95), 110.0);
  // The order of the table does not matter.
  std::reverse(v.begin(), v.end());
  std::reverse(alive.begin(), alive.end());
  EXPECT_EQ(LargestValueSurvivedAtRate(v, alive, 0.95), 110.0);
  // Only the smallest failed: 19 of the 20 at or below 200 N is exactly 95 %, so the rate recovers.
  std::vector<bool> first_failed(20, true);
  first_failed.back() = false;  // v is reversed: the last is 10 N
  EXPECT_EQ(LargestValueSurvivedAtRate(v, first_failed, 0.95), 200.0);
  EXPECT_FALSE(LargestValueSurvivedAtRate({50.0}, {false}, 0.95).has_value());
  EXPECT_FALSE(LargestValueSurvivedAtRate({}, {}, 0.95).has_value());
  // Equal values count together: at 30 N, 2 of 3 (66.7 %) whatever order the ties come in.
  EXPECT_EQ(LargestValueSurvivedAtRate({10.0, 30.0, 30.0}, {true, true, false}, 0.6), 30.0);
  EXPECT_EQ(LargestValueSurvivedAtRate({10.0, 30.0, 30.0}, {true, true, false}, 0.7), 10.0);
}

TEST(Sweep, TableAndSummaryOfAHandMadeSweep) {
  SweepTable table;
  table.scenario = "hand";
  table.spec.trials = 4;
  table.spec.push_magnitude = {0.0, 400.0};
  table.spec.push_direction = {0.0, 0.0};
  table.spec.push_bodies = {"robot1", "robot2"};
  const char* outcomes[] = {"completed", "failed", "completed", "not_run"};
  const double magnitudes[] = {50.0, 350.0, 100.0, 200.0};
  for (int i = 0; i < 4; ++i) {
    SweepResult r;
    r.trial.index = i;
    r.trial.push_body = i % 2 ? "robot2" : "robot1";
    r.trial.push_magnitude = magnitudes[i];
    r.outcome = outcomes[i];
    r.failure_time = std::nan("");
    if (r.outcome == "failed") {
      r.failure_check = "fallen";
      r.failure_body = "robot2";
      r.failure_time = 3.5;
    }
    table.rows.push_back(r);
  }
  const std::string csv = SweepTableCsv(table);
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(header,
            "index,seed,push_body,push_magnitude_N,push_direction_deg,push_start_s,push_duration_s,mass_error,friction,"
            "outcome,survived,failure_check,failure_body,failure_time_s,simulated_time_s,payload_max_displacement_m,"
            "position_error_max_m,position_error_rms_m,yaw_error_max_rad,velocity_error_mean_mps");
  EXPECT_NE(csv.find(",350,0,0,0,0,0,failed,0,fallen,robot2,3.5,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",not_run,,,,,,,,,,\n"), std::string::npos) << csv;
  const std::string text = SweepSummaryText(table);
  EXPECT_NE(text.find("3 finished, 1 not (0003 not_run)"), std::string::npos) << text;
  EXPECT_NE(text.find("survived: 2 of 3 (66.7 %)"), std::string::npos) << text;
  // 50 and 100 N survived, 350 N did not: 2/2 at or below 100 N, 2/3 at 350 N.
  EXPECT_NE(text.find("trials at or below it: 100.0 N (2 trials at or below it)"), std::string::npos) << text;
  const auto params = VariedParameters(table.spec);
  EXPECT_EQ(params, (std::vector<std::string>{"push_body", "push_magnitude"}));
  const std::string svg = SurvivalSvg(table, "push_body");
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find(">2/2</text>"), std::string::npos) << "robot1: 2 of 2 finished survived";
  EXPECT_NE(svg.find(">0/1</text>"), std::string::npos) << "robot2: 0 of 1 finished survived";
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

}  // namespace
}  // namespace caravan
