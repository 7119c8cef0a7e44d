// Scenario files: every shipped one loads; config.json reproduces a scenario exactly; defaults are
// filled in; random ditches are seeded and separated; bad files get one message naming the file,
// the line and the key.
#include "caravan/io/scenario.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "testing/scratch_dir.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;

// This process's scratch folder; removed at the end when every test passed (kept for a look otherwise).
const fs::path kScratchRoot = testing::AddScratchRoot("caravan_scenario_test_");

std::vector<fs::path> ShippedScenarios() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(CARAVAN_SOURCE_DIR) / "scenarios")) {
    if (e.path().extension() == ".yaml") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Writes `text` to a file named `name` in a fresh folder and loads it; returns the error message.
std::string LoadError(const std::string& name, const std::string& text, std::string* path_out = nullptr) {
  const fs::path dir = kScratchRoot;
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream(path) << text;
  if (path_out) *path_out = path.string();
  try {
    LoadScenarioFile(path.string());
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

const char* kMinimal = R"(name: minimal
robots:
  - {preset: laikago, handle: [1.2, 0, 0]}
  - {preset: laikago, handle: [-1.2, 0, 0]}
)";

TEST(ScenarioFiles, EveryShippedScenarioLoads) {
  const auto files = ShippedScenarios();
  std::vector<std::string> names;
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    const Scenario s = LoadScenarioFile(f.string());
    EXPECT_EQ(s.name, f.stem().string());
    EXPECT_GE(s.config.team.num_robots(), 2);
    EXPECT_EQ(s.config.Validate(), "");
    names.push_back(s.name);
  }
  for (const char* expected : {"push", "ditches", "ramp", "trot", "crawl", "pronk", "team3", "team4", "team8"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected << ".yaml is missing";
  }
}

TEST(ScenarioFiles, ExperimentsMatchThePaper) {
  const fs::path dir = fs::path(CARAVAN_SOURCE_DIR) / "scenarios";
  const Scenario push = LoadScenarioFile((dir / "push.yaml").string());
  ASSERT_EQ(push.config.disturbances.size(), 1u);
  EXPECT_EQ(push.config.disturbances[0].body, 1);
  EXPECT_DOUBLE_EQ(push.config.disturbances[0].start_time, 3.2);
  EXPECT_DOUBLE_EQ(push.config.disturbances[0].duration, 0.8);
  EXPECT_EQ(push.config.disturbances[0].force_W, Vec3(0.0, 164.0, 0.0));
  EXPECT_EQ(push.presets, (std::vector<std::string>{"laikago", "laikago"}));

  const Scenario ditches = LoadScenarioFile((dir / "ditches.yaml").string());
  ASSERT_EQ(ditches.config.terrain.ditches.size(), 12u);
  for (const Ditch& d : ditches.config.terrain.ditches) {
    EXPECT_LE(d.width, 0.32);
    EXPECT_EQ(d.b, 0.0);  // along the y axis
  }
  EXPECT_GE(ditches.config.gaits[0].segments().size(), 2u);

  const Scenario ramp = LoadScenarioFile((dir / "ramp.yaml").string());
  const auto* r = dynamic_cast<const RampTerrain*>(ramp.config.terrain.height.get());
  ASSERT_NE(r, nullptr);
  EXPECT_DOUBLE_EQ(r->H(), 1.6);
  EXPECT_DOUBLE_EQ(r->kappa(), 0.8);
  EXPECT_GE(ramp.config.gaits[0].segments().size(), 2u);

  for (const char* team : {"team3", "team4"}) {
    const Scenario s = LoadScenarioFile((dir / (std::string(team) + ".yaml")).string());
    const size_t n = std::string(team) == "team3" ? 3u : 4u;
    ASSERT_EQ(s.presets.size(), n);
    EXPECT_NE(std::find(s.presets.begin(), s.presets.end(), "a1"), s.presets.end());
    EXPECT_NE(std::find(s.presets.begin(), s.presets.end(), "aliengo"), s.presets.end());
    // Hands at a common height, and different gaits.
    std::vector<std::string> gaits;
    for (size_t i = 0; i < n; ++i) {
      const RobotDescription& rb = s.config.team.robots[i];
      EXPECT_NEAR(rb.nominal_height + rb.hand_offset_B.z(), s.config.team.robots[0].nominal_height +
                                                               s.config.team.robots[0].hand_offset_B.z(), 0.01);
      gaits.push_back(s.config.gaits[i].segments()[0].gait.name + std::to_string(s.config.gaits[i].segments()[0].gait.period));
    }
    std::sort(gaits.begin(), gaits.end());
    EXPECT_EQ(std::unique(gaits.begin(), gaits.end()), gaits.end()) << team << ": every robot has its own gait";
  }
}

TEST(ScenarioFiles, DefaultScenarioIsThePushScenario) {
  const Scenario def = DefaultScenario();
  const Scenario push = LoadScenarioFile((fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "push.yaml").string());
  EXPECT_EQ(ScenarioToJson(def), ScenarioToJson(push));
}

TEST(ScenarioFiles, ConfigJsonReproducesTheScenarioExactly) {
  for (const auto& f : ShippedScenarios()) {
    SCOPED_TRACE(f.string());
    const Scenario s = LoadScenarioFile(f.string());
    const std::string json = ScenarioToJson(s);
    const Scenario again = LoadScenarioText(json, "config.json");
    EXPECT_EQ(ScenarioToJson(again), json);
    // Spot checks that the values, not only their text, survive.
    EXPECT_EQ(again.config.team.payload.inertia, s.config.team.payload.inertia);
    EXPECT_EQ(again.config.mpc.ocp.dt, s.config.mpc.ocp.dt);
    EXPECT_EQ(again.config.payload_initial_position, s.config.payload_initial_position);
    ASSERT_EQ(again.config.terrain.ditches.size(), s.config.terrain.ditches.size());
    for (size_t j = 0; j < s.config.terrain.ditches.size(); ++j) {
      EXPECT_EQ(again.config.terrain.ditches[j].c, s.config.terrain.ditches[j].c);
    }
  }
}

TEST(ScenarioFiles, FillsEveryDefault) {
  const Scenario s = LoadScenarioText(kMinimal, "minimal.yaml");
  const SimulationConfig& c = s.config;
  EXPECT_EQ(c.team.payload.mass, 16.0);  // Table I
  EXPECT_EQ(c.team.payload.inertia, Mat3(Vec3(1.6, 24.0, 1.6).asDiagonal()));
  EXPECT_FALSE(c.mismatch.payload_mass.has_value());
  EXPECT_EQ(PlantTeam(c).payload.mass, 16.0);
  EXPECT_EQ(c.mpc.ocp.horizon, 15);
  EXPECT_EQ(c.mpc.ocp.penalty[PenaltyFamily::kLegReach].K, 42.0);
  EXPECT_EQ(c.plant.rate, 1000.0);
  EXPECT_EQ(c.plant.mu, c.mpc.ocp.mu);
  ASSERT_EQ(c.commands.size(), 1u);
  EXPECT_EQ(c.commands[0].command.vx, 0.0);
  EXPECT_EQ(c.gaits[0].GaitAt(0.0).name, "stand");
  // The payload rests on the hands: its height follows from the robots' nominal stance.
  const RobotDescription& r = c.team.robots[0];
  EXPECT_NEAR(c.payload_initial_position.z(), r.nominal_height + r.hand_offset_B.z(), 0.02);
  // Everything is in config.json.
  const std::string json = ScenarioToJson(s);
  for (const char* key : {"\"plant_rate\"", "\"mass\"", "\"inertia\"", "\"hips\"", "\"W_p\"", "\"penalty\"",
                          "\"gait\"", "\"terrain\"", "\"commands\"", "\"disturbances\"", "\"mismatch\"", "\"rate\"",
                          "\"horizon\"", "\"dt\"", "\"qp_backend\"", "\"fatal\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
}

TEST(ScenarioFiles, MismatchChangesOnlyThePlantsPayload) {
  const Scenario s = LoadScenarioText(std::string(kMinimal) + "mismatch: {payload_mass: 20, payload_inertia: [2, 30, 2]}\n",
                                      "m.yaml");
  EXPECT_EQ(s.config.team.payload.mass, 16.0);
  EXPECT_EQ(PlantTeam(s.config).payload.mass, 20.0);
  EXPECT_EQ(PlantTeam(s.config).payload.inertia(1, 1), 30.0);
}

TEST(ScenarioFiles, PayloadEstimationAndAComMismatchLoad) {
  const Scenario s = LoadScenarioText(std::string(kMinimal) +
                                          "mismatch: {payload_com: [0.3, -0.02, 0]}\n"
                                          "mpc: {payload_estimation: {enabled: true, time_constant: 3.5}}\n",
                                      "e.yaml");
  EXPECT_TRUE(s.config.payload_estimation.enabled);
  EXPECT_EQ(s.config.payload_estimation.time_constant, 3.5);
  EXPECT_EQ(PlantPayloadCom(s.config), Vec3(0.3, -0.02, 0.0));
  // The plant's handles are seen from its CoM; the controller's stay.
  EXPECT_EQ(PlantTeam(s.config).payload.handles[0].p_B0, Vec3(1.2 - 0.3, 0.02, 0.0));
  EXPECT_EQ(s.config.team.payload.handles[0].p_B0, Vec3(1.2, 0.0, 0.0));
  // Off by default; the round trip through config.json keeps both.
  EXPECT_FALSE(LoadScenarioText(kMinimal, "m.yaml").config.payload_estimation.enabled);
  const Scenario again = LoadScenarioText(ScenarioToJson(s), "config.json");
  EXPECT_TRUE(again.config.payload_estimation.enabled);
  EXPECT_EQ(PlantPayloadCom(again.config), PlantPayloadCom(s.config));
}

TEST(ScenarioErrors, BadPayloadEstimationAndComValuesAreNamed) {
  const std::string bound = LoadError("bound.yaml", std::string(kMinimal) + "mpc: {payload_estimation: {mass_max: 0.5}}\n");
  EXPECT_NE(bound.find("mass_max"), std::string::npos) << bound;
  const std::string com = LoadError("com.yaml", std::string(kMinimal) + "mismatch: {payload_com: [3, 0, 0]}\n");
  EXPECT_NE(com.find("payload_com"), std::string::npos) << com;
}

TEST(ScenarioFiles, RandomDitchesAreSeededInsideTheRangeAndSeparated) {
  auto load = [](int seed) {
    return LoadScenarioText(std::string(kMinimal) +
                                "ditches: {random: {count: 12, max_width: 0.32, x_range: [2, 12], min_gap: 0.3, seed: " +
                                std::to_string(seed) + "}}\n",
                            "d.yaml")
        .config.terrain.ditches;
  };
  const auto a = load(7), b = load(7), c = load(8);
  ASSERT_EQ(a.size(), 12u);
  bool differs = false;
  double last_edge = 2.0;
  for (size_t j = 0; j < a.size(); ++j) {
    EXPECT_EQ(a[j].c, b[j].c);
    EXPECT_EQ(a[j].width, b[j].width);
    differs = differs || a[j].c != c[j].c;
    const double centre = -a[j].c / a[j].a;
    EXPECT_GE(centre - 0.5 * a[j].width, last_edge - 1e-12);
    EXPECT_LE(a[j].width, 0.32);
    EXPECT_GE(a[j].width, 0.16);
    if (j > 0) {
      EXPECT_GE(centre - 0.5 * a[j].width - last_edge, 0.3 - 1e-12);
    }
    last_edge = centre + 0.5 * a[j].width;
  }
  EXPECT_LE(last_edge, 12.0 + 1e-12);
  EXPECT_TRUE(differs);
  // Too many for the range: a clear message.
  const std::string e = LoadError("tight.yaml", std::string(kMinimal) +
                                                    "ditches: {random: {count: 30, max_width: 0.32, x_range: [2, 4]}}\n");
  EXPECT_NE(e.find("tight.yaml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("ditches.random.x_range"), std::string::npos) << e;
}

// ---- Bad files: one message with the file, the line, the column and the key ---------------------

TEST(ScenarioErrors, UnknownKeyNamesFileLineAndKeyAndSuggests) {
  std::string path;
  const std::string e = LoadError("typo.yaml", "name: typo\nduration: 5\nrobts:\n  - {preset: laikago}\n", &path);
  EXPECT_EQ(e.rfind(path + ":3:1: robts: unknown key; did you mean 'robots'?", 0), 0u) << e;
  const std::string nested =
      LoadError("nested.yaml", std::string(kMinimal) + "mpc:\n  horizon: 10\n  sqp: {max_iter: 3}\n");
  EXPECT_NE(nested.find("nested.yaml:7:9: mpc.sqp.max_iter: unknown key"), std::string::npos) << nested;
  const std::string robot =
      LoadError("robot.yaml", "robots:\n  - {preset: laikago, handle: [0, 0, 0], mas: 3}\n");
  EXPECT_NE(robot.find("robot.yaml:2:42: robots[0].mas: unknown key; did you mean 'mass'?"), std::string::npos) << robot;
}

TEST(ScenarioErrors, WrongTypeNamesTheKey) {
  const std::string e = LoadError("type.yaml", std::string(kMinimal) + "payload:\n  mass: heavy\n");
  EXPECT_NE(e.find("type.yaml:6:9: payload.mass: expected a number, got 'heavy'"), std::string::npos) << e;
  const std::string vec = LoadError("vec.yaml", std::string(kMinimal) + "gravity: [0, -9.81]\n");
  EXPECT_NE(vec.find("vec.yaml:5:10: gravity: expected a list of 3 numbers"), std::string::npos) << vec;
  const std::string quoted = LoadError("quoted.yaml", std::string(kMinimal) + "duration: \"5\"\n");
  EXPECT_NE(quoted.find("quoted.yaml:5:11: duration: expected a number, got the quoted string '5'"), std::string::npos)
      << quoted;
  const std::string map = LoadError("map.yaml", "robots: {preset: laikago}\n");
  EXPECT_NE(map.find("map.yaml:1:9: robots: expected a list"), std::string::npos) << map;
}

TEST(ScenarioErrors, NegativeMassNamesTheRobot) {
  const std::string e = LoadError("mass.yaml",
                                  "robots:\n  - {preset: laikago, handle: [1, 0, 0]}\n"
                                  "  - {preset: laikago, handle: [-1, 0, 0], mass: -3}\n");
  EXPECT_NE(e.find("mass.yaml:3:49: robots[1].mass: must be positive, got -3"), std::string::npos) << e;
  const std::string pl = LoadError("pmass.yaml", std::string(kMinimal) + "payload: {mass: 0}\n");
  EXPECT_NE(pl.find("pmass.yaml:5:17: payload.mass: must be positive"), std::string::npos) << pl;
}

TEST(ScenarioErrors, UnknownPresetListsTheKnownOnes) {
  const std::string e = LoadError("preset.yaml", "robots:\n  - preset: laikagoo\n    handle: [1, 0, 0]\n");
  EXPECT_NE(e.find("preset.yaml:2:13: robots[0].preset: unknown preset 'laikagoo' (known: "), std::string::npos) << e;
  EXPECT_NE(e.find("aliengo"), std::string::npos) << e;
}

TEST(ScenarioErrors, UnknownGaitListsTheKnownOnes) {
  const std::string e =
      LoadError("gait.yaml", "robots:\n  - {preset: a1, handle: [1, 0, 0], gait: trott}\n");
  EXPECT_NE(e.find("gait.yaml:2:43: robots[0].gait: unknown gait 'trott' (known: stand, trot"), std::string::npos) << e;
  const std::string seq = LoadError("gaits.yaml",
                                    "robots:\n  - preset: a1\n    handle: [1, 0, 0]\n    gait:\n"
                                    "      - {at: 0, gait: trot}\n      - {at: 2, gait: gallop}\n");
  EXPECT_NE(seq.find("gaits.yaml:6:23: robots[0].gait[1].gait: unknown gait 'gallop'"), std::string::npos) << seq;
  const std::string order = LoadError("order.yaml",
                                      "robots:\n  - preset: a1\n    handle: [1, 0, 0]\n    gait:\n"
                                      "      - {at: 0, gait: trot}\n      - {at: 0, gait: crawl}\n");
  EXPECT_NE(order.find("order.yaml:6:14: robots[0].gait[1].at: gait changes must be in increasing time order"),
            std::string::npos)
      << order;
  const std::string duty =
      LoadError("duty.yaml", "robots:\n  - {preset: a1, handle: [1, 0, 0], gait: {gait: trot, duty: 1.5}}\n");
  EXPECT_NE(duty.find("duty.yaml:2:62: robots[0].gait.duty: must be at most 1"), std::string::npos) << duty;
}

TEST(ScenarioErrors, OtherMistakesAreNamedToo) {
  const std::string syntax = LoadError("syntax.yaml", "robots:\n  - {preset: laikago, handle: [1, 0, 0]\n");
  EXPECT_NE(syntax.find("syntax.yaml:"), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("not valid YAML"), std::string::npos) << syntax;
  const std::string handle = LoadError("handle.yaml", "robots:\n  - {preset: laikago}\n");
  EXPECT_NE(handle.find("handle.yaml:2:5: robots[0].handle: every robot needs its handle"), std::string::npos) << handle;
  const std::string body = LoadError("body.yaml", std::string(kMinimal) +
                                                      "disturbances:\n  - {body: robot3, at: 1, duration: 1}\n");
  EXPECT_NE(body.find("body.yaml:6:12: disturbances[0].body: unknown body 'robot3' (known: payload, robot1 .. robot2)"),
            std::string::npos)
      << body;
  const std::string check =
      LoadError("check.yaml", std::string(kMinimal) + "failures: {fatal: [grip_lost, tipped]}\n");
  EXPECT_NE(check.find("check.yaml:5:31: failures.fatal[1]: unknown check 'tipped'"), std::string::npos) << check;
  const std::string terrain = LoadError("terrain.yaml", std::string(kMinimal) + "terrain: {kind: hills}\n");
  EXPECT_NE(terrain.find("terrain.yaml:5:17: terrain.kind: unknown terrain 'hills'"), std::string::npos) << terrain;
  const std::string reach = LoadError(
      "reach.yaml", "robots:\n  - {preset: laikago, handle: [1, 0, 0], hand_offset: [0.9, 0, 0.3]}\n");
  EXPECT_NE(reach.find("reach.yaml:2:55: robots[0].hand_offset: puts the hand"), std::string::npos) << reach;
  const std::string empty = LoadError("empty.yaml", "");
  EXPECT_NE(empty.find("empty.yaml: the scenario is empty"), std::string::npos) << empty;
  try {
    LoadScenarioFile("/nonexistent/dir/none.yaml");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/none.yaml: cannot open"), std::string::npos) << e.what();
  }
}

TEST(ScenarioErrors, ErrorCarriesItsParts) {
  try {
    LoadScenarioText("name: x\nrobots: []\n", "parts.yaml");
    ADD_FAILURE() << "no error for a team without robots";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "parts.yaml");
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.column(), 9);
    EXPECT_EQ(e.key(), "robots");
  }
}

// ---- One schema: docs/scenario.md, deprecated keys ---------------------------------------------

TEST(ScenarioSchema, DocsScenarioMdIsWhatTheCodeGenerates) {
  const fs::path doc = fs::path(CARAVAN_SOURCE_DIR) / "docs" / "scenario.md";
  EXPECT_TRUE(testing::ReadFile(doc) == ScenarioSchemaMarkdown())
      << doc.string() << " is out of date; regenerate it with: build/apps/caravan schema > docs/scenario.md";
}

// Every key path config.json writes ("mpc.penalty.ditch.K", "robots[].gait[].at") is documented.
void CollectKeys(const nlohmann::json& j, const std::string& path, std::set<std::string>& keys) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string key = path.empty() ? it.key() : path + "." + it.key();
      keys.insert(key);
      CollectKeys(*it, key, keys);
    }
  } else if (j.is_array()) {
    for (const auto& e : j) CollectKeys(e, path + "[]", keys);
  }
}

TEST(ScenarioSchema, DocumentsEveryKeyThatConfigJsonWrites) {
  std::vector<Scenario> scenarios;
  for (const auto& f : ShippedScenarios()) scenarios.push_back(LoadScenarioFile(f.string()));
  // What the shipped ones leave out: a height field, regions, a mismatch.
  scenarios.push_back(LoadScenarioText(
      std::string(kMinimal) + "terrain: {kind: heightfield, origin: [-5, -5], spacing: 5, nx: 3, ny: 3, "
                              "heights: [0, 0, 0, 0, 0, 0, 0, 0, 0]}\n"
                              "regions: [{x: [-4, 4], y: [-2, 2]}]\nmismatch: {payload_mass: 20}\n",
      "more.yaml"));
  const std::string md = ScenarioSchemaMarkdown();
  std::set<std::string> keys;
  for (const Scenario& s : scenarios) CollectKeys(nlohmann::json::parse(ScenarioToJson(s)), "", keys);
  for (const std::string& key : keys) EXPECT_NE(md.find("| `" + key + "` |"), std::string::npos) << key;
  EXPECT_NE(md.find("| `mpc.penalty.K` | `mpc.penalty.<family>.K`"), std::string::npos)
      << "the deprecated keys";
}

const char* kOldPenalty = R"(name: penalty
robots:
  - {preset: laikago, handle: [1.2, 0, 0]}
  - {preset: laikago, handle: [-1.2, 0, 0]}
mpc:
  penalty: {K: 1000.0, eps: 0.02}
)";

std::string NewPenalty() {
  std::string text =
      std::string(kOldPenalty).substr(0, std::string(kOldPenalty).find("  penalty:")) + "  penalty:\n";
  for (int f = 0; f < kNumPenaltyFamilies; ++f) {  // every family, those added since included
    text += "    " + std::string(ToString(static_cast<PenaltyFamily>(f))) + ": {K: 1000.0, eps: 0.02}\n";
  }
  return text;
}

TEST(ScenarioDeprecation, TheSinglePenaltyLoadsLikeEveryFamilyWithOneWarningNamingTheReplacement) {
  const Scenario old = LoadScenarioText(kOldPenalty, "old.yaml");
  const Scenario now = LoadScenarioText(NewPenalty(), "new.yaml");
  EXPECT_EQ(ScenarioToJson(old), ScenarioToJson(now));
  EXPECT_TRUE(now.warnings.empty());
  ASSERT_EQ(old.warnings.size(), 1u);
  const std::string& w = old.warnings[0];
  EXPECT_EQ(w.rfind("old.yaml:6:16: warning: mpc.penalty.K and mpc.penalty.eps are deprecated", 0), 0u) << w;
  EXPECT_NE(
      w.find("use mpc.penalty.<family>.K and mpc.penalty.<family>.eps (leg_reach, arm_reach, unilateral, "
             "friction, ditch, region, actuator)"),
      std::string::npos)
      << w;
  for (const PenaltySettings& p : old.config.mpc.ocp.penalty.family) {
    EXPECT_EQ(p.K, 1000.0);
    EXPECT_EQ(p.eps, 0.02);
  }
  // config.json has the per-family form only.
  const auto penalty = nlohmann::json::parse(ScenarioToJson(old))["mpc"]["penalty"];
  EXPECT_EQ(penalty.size(), static_cast<size_t>(kNumPenaltyFamilies));
  EXPECT_FALSE(penalty.contains("K"));
  EXPECT_EQ(penalty["friction"]["eps"], 0.02);
  // Only K: one warning, for K.
  const Scenario k = LoadScenarioText(std::string(kMinimal) + "mpc: {penalty: {K: 5}}\n", "k.yaml");
  ASSERT_EQ(k.warnings.size(), 1u);
  EXPECT_NE(k.warnings[0].find("mpc.penalty.K is deprecated: "), std::string::npos) << k.warnings[0];
  EXPECT_EQ(k.config.mpc.ocp.penalty[PenaltyFamily::kRegion].K, 5.0);
  EXPECT_EQ(k.config.mpc.ocp.penalty[PenaltyFamily::kRegion].eps, PenaltySettings{}.eps);
}

TEST(ScenarioDeprecation, PerFamilyKeysOverrideTheSinglePenaltyWhereverTheyAre) {
  const Scenario s = LoadScenarioText(
      std::string(kMinimal) + "mpc: {penalty: {ditch: {K: 7}, friction: {eps: 3}, K: 5, eps: 0.1}}\n",
      "both.yaml");
  const PenaltyFamilies& p = s.config.mpc.ocp.penalty;
  EXPECT_EQ(p[PenaltyFamily::kDitch].K, 7.0);
  EXPECT_EQ(p[PenaltyFamily::kDitch].eps, 0.1);
  EXPECT_EQ(p[PenaltyFamily::kFriction].K, 5.0);
  EXPECT_EQ(p[PenaltyFamily::kFriction].eps, 3.0);
  EXPECT_EQ(p[PenaltyFamily::kLegReach].K, 5.0);
  EXPECT_EQ(p[PenaltyFamily::kLegReach].eps, 0.1);
  EXPECT_EQ(s.warnings.size(), 1u);
}

// Where two config.json trees differ, one line per difference (its key path and both values): the
// same keys, types, strings, booleans and integers, and doubles within kUlps * eps * max(1, |a|, |b|).
// The tolerance is for values derived by arithmetic (the laikago preset's lumped CoM, inertia and
// the positions relative to that CoM): whether a * b + c rounds once (a fused multiply-add, which
// GCC emits with -march=native on an FMA machine) or twice (clang here: no -march, so no FMA) moves
// them by ulps of their operands, which are of order one (metres, kilograms), not of the result:
// loaded under clang, push.yaml's shoulder.y and hand_offset.y (2.8e-5 m, differences of lever arms
// of 0.1 m) are 2.1e-19 m and hand_offset.z 5.6e-17 m (one ulp) off the file's values.
constexpr double kUlps = 4.0;
void JsonDifferences(const nlohmann::json& a, const nlohmann::json& b, const std::string& path,
                     std::vector<std::string>& out) {
  if (a.is_number_float() && b.is_number_float()) {
    const double x = a.get<double>(), y = b.get<double>();
    const double scale = std::max({1.0, std::abs(x), std::abs(y)});
    if (!(std::abs(x - y) <= kUlps * std::numeric_limits<double>::epsilon() * scale)) {
      std::ostringstream os;
      os.precision(std::numeric_limits<double>::max_digits10);
      os << path << ": " << x << " != " << y;
      out.push_back(os.str());
    }
  } else if (a.type() != b.type()) {
    out.push_back(path + ": " + a.dump() + " != " + b.dump());
  } else if (a.is_object()) {
    for (const auto& [key, value] : a.items()) {
      if (!b.contains(key)) {
        out.push_back(path + "." + key + ": missing on the right");
      } else {
        JsonDifferences(value, b[key], path + "." + key, out);
      }
    }
    for (const auto& [key, value] : b.items()) {
      if (!a.contains(key)) out.push_back(path + "." + key + ": missing on the left");
    }
  } else if (a.is_array()) {
    if (a.size() != b.size()) {
      out.push_back(path + ": " + std::to_string(a.size()) + " != " + std::to_string(b.size()) + " entries");
    } else {
      for (std::size_t i = 0; i < a.size(); ++i) JsonDifferences(a[i], b[i], path + "[" + std::to_string(i) + "]", out);
    }
  } else if (a != b) {
    out.push_back(path + ": " + a.dump() + " != " + b.dump());
  }
}

std::vector<std::string> JsonDifferences(const std::string& a, const std::string& b) {
  std::vector<std::string> out;
  JsonDifferences(nlohmann::json::parse(a), nlohmann::json::parse(b), "", out);
  return out;
}

TEST(ScenarioDeprecation, JsonDifferencesSeesEveryKindOfChangeButRoundingOfDerivedValues) {
  const std::string base = R"({"a": 0.1, "b": [1, 2.5], "c": {"d": "x", "e": true}, "f": 2.8e-05})";
  EXPECT_TRUE(JsonDifferences(base, base).empty());
  // A few ulps of order one on a small derived value, and on a value of order one, pass.
  const double eps = std::numeric_limits<double>::epsilon();
  nlohmann::json j = nlohmann::json::parse(base);
  j["f"] = 2.8e-05 + 2.0 * eps;
  j["a"] = 0.1 + eps;
  EXPECT_TRUE(JsonDifferences(base, j.dump()).empty()) << j.dump();
  // Anything more is a difference, named by its key path.
  j["f"] = 2.8e-05 * (1.0 + 1e-9);
  const std::vector<std::string> f = JsonDifferences(base, j.dump());
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].rfind(".f: ", 0), 0u) << f[0];
  for (const char* other : {R"({"a": 0.1, "b": [1, 2.5, 3], "c": {"d": "x", "e": true}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [2, 2.5], "c": {"d": "x", "e": true}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [1, 2.5], "c": {"d": "y", "e": true}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [1, 2.5], "c": {"d": "x", "e": false}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [1, 2.5], "c": {"d": "x"}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [1, 2.5], "c": {"d": "x", "e": true, "g": 1}, "f": 2.8e-05})",
                            R"({"a": "0.1", "b": [1, 2.5], "c": {"d": "x", "e": true}, "f": 2.8e-05})",
                            R"({"a": 0.1, "b": [1, 2.6], "c": {"d": "x", "e": true}, "f": 2.8e-05})"}) {
    EXPECT_EQ(JsonDifferences(base, other).size(), 1u) << other;
  }
}

TEST(ScenarioDeprecation, ConfigJsonWrittenBeforePerFamilyPenaltiesStillLoadsToTheSameScenario) {
  // Written by `caravan run scenarios/push.yaml` before the penalty was split by family.
  const Scenario old = LoadScenarioFile(
      (fs::path(CARAVAN_SOURCE_DIR) / "tests" / "io" / "data" / "push_config_single_penalty.json").string());
  Scenario push = LoadScenarioFile((fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "push.yaml").string());
  // Its failures.fatal lists the six checks of its day: grasp_torn (the full-body plant's) and the
  // plant's cut budgets, added since, are therefore counted, not fatal, for it; everything else
  // (the budgets' thresholds included, at their defaults) is the same. (push.yaml itself leaves
  // swing_force_dropped counted only, and says why.)
  EXPECT_TRUE(push.config.failures.fatal[static_cast<size_t>(FailureCheck::kGraspTorn)]);
  EXPECT_TRUE(push.config.failures.fatal[static_cast<size_t>(FailureCheck::kFrictionCutoff)]);
  for (FailureCheck c : {FailureCheck::kGraspTorn, FailureCheck::kFrictionCutoff, FailureCheck::kSwingForceDropped}) {
    EXPECT_FALSE(old.config.failures.fatal[static_cast<size_t>(c)]) << ToString(c);
    push.config.failures.fatal[static_cast<size_t>(c)] = false;
  }
  // push.yaml has since turned on the disturbance observer and the payload estimation (both added
  // later, off by default): the old file has them off.
  EXPECT_FALSE(old.config.disturbance_observer.enabled);
  EXPECT_FALSE(old.config.payload_estimation.enabled);
  push.config.disturbance_observer.enabled = false;
  push.config.payload_estimation.enabled = false;
  // The same scenario: every key and value, derived doubles up to the rounding of the build that
  // derives them (the file was written by a GCC -march=native build; see JsonDifferences).
  const std::vector<std::string> differences = JsonDifferences(ScenarioToJson(old), ScenarioToJson(push));
  EXPECT_TRUE(differences.empty()) << ::testing::PrintToString(differences);
  EXPECT_EQ(old.warnings.size(), 1u);
}

TEST(ScenarioDeprecation, ShippedScenariosUseNoDeprecatedKeys) {
  for (const auto& f : ShippedScenarios()) EXPECT_TRUE(LoadScenarioFile(f.string()).warnings.empty()) << f;
  EXPECT_TRUE(DefaultScenario().warnings.empty());
}

// Two files that used to fail with yaml-cpp's "invalid node" instead of loading or naming the key.
TEST(ScenarioFiles, APayloadWithoutInitialPositionRestsOnTheHands) {
  const Scenario s = LoadScenarioText(
      std::string(kMinimal) + "payload: {mass: 20, inertia: [[2, 0, 0], [0, 30, 0], [0, 0, 2]]}\n", "p.yaml");
  EXPECT_EQ(s.config.team.payload.mass, 20.0);
  EXPECT_EQ(s.config.team.payload.inertia(1, 1), 30.0);
  EXPECT_EQ(s.config.payload_initial_position.z(),
            LoadScenarioText(kMinimal, "m.yaml").config.payload_initial_position.z());
  const std::string e = LoadError("rate.yaml", std::string(kMinimal) + "plant_rate: 10\n");
  EXPECT_NE(e.find("rate.yaml:1:1: mpc.rate: must not exceed plant_rate"), std::string::npos) << e;
}

TEST(ScenarioErrors, PerFamilyPenaltiesAreCheckedLikeEveryKey) {
  const std::string eps =
      LoadError("eps.yaml", std::string(kMinimal) + "mpc:\n  penalty:\n    friction: {eps: 0}\n");
  EXPECT_NE(eps.find("eps.yaml:7:21: mpc.penalty.friction.eps: must be positive, got 0"), std::string::npos)
      << eps;
  const std::string typo =
      LoadError("fam.yaml", std::string(kMinimal) + "mpc: {penalty: {frction: {K: 1}}}\n");
  EXPECT_NE(typo.find("fam.yaml:5:17: mpc.penalty.frction: unknown key; did you mean 'friction'?"),
            std::string::npos)
      << typo;
  const std::string twice =
      LoadError("twice.yaml", std::string(kMinimal) + "mpc: {penalty: {ditch: {K: 1, K: 2}}}\n");
  EXPECT_NE(twice.find("mpc.penalty.ditch.K: appears twice"), std::string::npos) << twice;
}

}  // namespace
}  // namespace caravan

namespace caravan {
namespace {

// Issue 12: sizes and integers a scenario may ask for are bounded before anything is converted or
// allocated; each of these used to wrap, abort or run away with memory.
TEST(ScenarioFiles, OversizedAndWrappingValuesAreRejectedWithTheirKey) {
  const std::string base = "robots:\n  - {preset: laikago, handle: [1.2, 0.0, 0.0]}\n  - {preset: laikago, handle: [-1.2, 0.0, 0.0]}\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"mpc: {horizon: 4294967297}\n", "mpc.horizon: must be at most 300"},
      {"mpc: {horizon: 100000}\n", "mpc.horizon: must be at most 300"},
      {"mpc: {sqp: {max_iterations: 4294967297}}\n", "mpc.sqp.max_iterations: must be at most 1000"},
      {"ditches: {random: {count: 3000000000, max_width: 0.3, x_range: [1.0, 9.0]}}\n",
       "ditches.random.count: must be at most 10000"},
      {"terrain: {kind: heightfield, origin: [0, 0], spacing: 0.1, nx: 4294967296, ny: 2, heights: [0, 0]}\n",
       "terrain.nx: must be at most 4096"},
      {"terrain: {kind: heightfield, origin: [0, 0], spacing: 0.1, nx: 4096, ny: 4096, heights: [0, 0]}\n",
       "terrain.heights: nx x ny must be at most"},
      {"plant_rate: 1e300\n", "plant_rate: must be at most 100000 Hz"},
      {"duration: 1e8\n", "duration: must be at most 86400 s"},
      {"mpc: {reinit_position: 0}\n", "mpc.reinit_position: must be positive"},
      {"duration: 86400\nplant_rate: 100000\n", "duration: duration x plant_rate must be at most 1e9"},
  };
  for (const auto& [extra, expected] : cases) {
    try {
      LoadScenarioText(extra + base, "big.yaml");
      ADD_FAILURE() << "accepted: " << extra;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what() << "\n for: " << extra;
    }
  }
}

// ---- Bounded input: the file itself ---------------------------------------------------------------

TEST(ScenarioBounds, AFileOver16MiBIsRefusedBeforeParsing) {
  std::string text(std::string(kMinimal) + "description: >-\n");
  const std::string line = "  " + std::string(1000, 'x') + "\n";
  while (text.size() <= (16u << 20)) text += line;
  const auto start = std::chrono::steady_clock::now();
  const std::string e = LoadError("big.yaml", text);
  EXPECT_NE(e.find("big.yaml: the file is larger than 16777216 bytes (16 MiB)"), std::string::npos) << e;
  try {
    LoadScenarioText(text, "<text>");
    ADD_FAILURE() << "loaded";
  } catch (const ScenarioError& x) {
    EXPECT_NE(std::string(x.what()).find("<text>: the scenario is"), std::string::npos) << x.what();
    EXPECT_NE(std::string(x.what()).find("at most 16777216 (16 MiB)"), std::string::npos) << x.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
}

TEST(ScenarioBounds, ASecondYamlDocumentIsRefused) {
  const std::string e = LoadError("two.yaml", std::string(kMinimal) + "---\nname: other\n");
  EXPECT_NE(e.find("two.yaml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("a second YAML document"), std::string::npos) << e;
  // A leading '---' starts the one document.
  EXPECT_EQ(LoadError("one.yaml", "---\n" + std::string(kMinimal)), "");
}

TEST(ScenarioBounds, ControlCharactersInStringsAreRefused) {
  const std::string nul = LoadError("nul.yaml", std::string("name: \"a\\0b\"\n") + (kMinimal + 14));
  EXPECT_NE(nul.find("nul.yaml:1:7: name: must not contain control characters, got byte 0x00 at offset 1"),
            std::string::npos)
      << nul;
  const std::string robot = LoadError("robot.yaml", "robots:\n  - {preset: laikago, handle: [1, 0, 0], "
                                                    "name: \"r\\x07\"}\n");
  EXPECT_NE(robot.find("robot.yaml:2:48: robots[0].name: must not contain control characters, got byte 0x07"),
            std::string::npos)
      << robot;
  const std::string tab = LoadError("tab.yaml", std::string("name: \"a\\tb\"\n") + (kMinimal + 14));
  EXPECT_NE(tab.find("tab.yaml:1:7: name: must not contain control characters, got byte 0x09"), std::string::npos)
      << tab;
  const std::string kind = LoadError("kind.yaml", std::string(kMinimal) + "terrain: {kind: \"flat\\e\"}\n");
  EXPECT_NE(kind.find("terrain.kind: must not contain control characters, got byte 0x1b"), std::string::npos) << kind;
  // A description may hold tabs and line breaks, nothing else.
  EXPECT_EQ(LoadError("desc.yaml", std::string(kMinimal) + "description: \"a\\tb\\nc\"\n"), "");
  const std::string desc = LoadError("desc0.yaml", std::string(kMinimal) + "description: \"a\\0\"\n");
  EXPECT_NE(desc.find("desc0.yaml:5:14: description: must not contain control characters"), std::string::npos)
      << desc;
}

TEST(ScenarioBounds, ExplicitYamlTagsAreRefused) {
  const std::string str = LoadError("str.yaml", std::string(kMinimal) + "duration: !!str 5\n");
  EXPECT_NE(str.find("str.yaml:5:11: duration: explicit YAML tags are not allowed (got 'tag:yaml.org,2002:str')"),
            std::string::npos)
      << str;
  const std::string num = LoadError("float.yaml", std::string(kMinimal) + "mpc: {horizon: !!int 20}\n");
  EXPECT_NE(num.find("float.yaml:5:16: mpc.horizon: explicit YAML tags are not allowed"), std::string::npos) << num;
  const std::string local = LoadError("local.yaml", std::string(kMinimal) + "gravity: !vec [0, 0, -9.81]\n");
  EXPECT_NE(local.find("local.yaml:5:10: gravity: explicit YAML tags are not allowed (got '!vec')"),
            std::string::npos)
      << local;
  const std::string deep = LoadError("deep.yaml", "robots:\n  - {preset: !!str laikago, handle: [1, 0, 0]}\n");
  EXPECT_NE(deep.find("deep.yaml:2:14: robots[0].preset: explicit YAML tags"), std::string::npos) << deep;
}

TEST(ScenarioBounds, AtMost16Robots) {
  std::string text = "robots:\n";
  for (int i = 0; i < 17; ++i) text += "  - {preset: laikago, handle: [" + std::to_string(i) + ", 0, 0]}\n";
  const std::string e = LoadError("many.yaml", text);
  EXPECT_NE(e.find("many.yaml:2:3: robots: at most 16 robots, got 17"), std::string::npos) << e;
}

// Seconds LoadScenarioText takes to refuse `text`.
double SecondsToRefuse(const std::string& text) {
  const auto start = std::chrono::steady_clock::now();
  try {
    LoadScenarioText(text, "<text>");
    ADD_FAILURE() << "loaded";
  } catch (const ScenarioError&) {
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(ScenarioBounds, AHugeListUnderAnUnknownKeyFailsAtTheKeyQuickly) {
  std::string text = std::string(kMinimal) + "junk:\n";
  while (text.size() < (5u << 20)) text += "  - [1.5, 2.5, 3.5]\n";
  const std::string e = LoadError("junk.yaml", text);
  EXPECT_NE(e.find("junk.yaml:5:1: junk: unknown key"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(SecondsToRefuse(text), 0.2);  // building the tree takes seconds and half a gigabyte
  // Nested too: the keys of every map of the schema are checked before the tree is built.
  std::string nested = std::string(kMinimal) + "mpc:\n  horizon: 10\n  junk:\n";
  while (nested.size() < (5u << 20)) nested += "    - [1.5, 2.5, 3.5]\n";
  const std::string n = LoadError("nested_junk.yaml", nested);
  EXPECT_NE(n.find("nested_junk.yaml:7:3: mpc.junk: unknown key"), std::string::npos) << n.substr(0, 300);
  EXPECT_LT(SecondsToRefuse(nested), 0.2);
}

// The maps that more than one table reads -- terrain (a table per kind), a single map given for a list
// (commands, a robot's gait) and `ditches: {random: ...}` -- are checked before the tree is built too:
// each file ends in a syntax error, which the loader reports only if it parsed on past the unknown key.
TEST(ScenarioBounds, UnknownKeysInMapsReadBySeveralTablesFailAtTheKeyBeforeTheRestIsParsed) {
  auto huge_list = [](std::string text, const std::string& indent) {
    while (text.size() < (5u << 20)) text += indent + "- [1.5, 2.5, 3.5]\n";
    return text + "duration: [1, 2\n";  // never closed
  };
  const std::string robot = "robots:\n  - preset: laikago\n    handle: [1.2, 0, 0]\n";
  struct Case {
    std::string name, text, indent, error;
  };
  const std::vector<Case> cases = {
      {"terrain_no_kind", std::string(kMinimal) + "terrain:\n  height: 0.1\n  junk:\n", "    ",
       ":7:3: terrain.junk: unknown key (allowed here: kind, height, H, kappa, x_g, base, origin, spacing, nx, "
       "ny, heights)"},
      // Once the kind is known, its own table's keys: the message the tree's check gives.
      {"terrain_ramp", std::string(kMinimal) + "terrain:\n  kind: ramp\n  x_g: 1.0\n  jnuk:\n", "    ",
       ":8:3: terrain.jnuk: unknown key (allowed here: kind, H, kappa, x_g, base)"},
      {"terrain_flat_heights", std::string(kMinimal) + "terrain:\n  kind: flat\n  heights:\n", "    ",
       ":7:3: terrain.heights: unknown key; did you mean 'height'? (allowed here: kind, height)"},
      {"commands_one_map", std::string(kMinimal) + "commands:\n  vx: 0.1\n  junk:\n", "    ",
       ":7:3: commands.junk: unknown key (allowed here: at, vx, vy, yaw_rate)"},
      {"gait_one_map", robot + "    gait:\n      gait: trot\n      periods:\n", "        ",
       ":6:7: robots[0].gait.periods: unknown key; did you mean 'period'?"},
      {"ditches_map", std::string(kMinimal) + "ditches:\n  randon:\n", "    ",
       ":6:3: ditches.randon: unknown key; did you mean 'random'? (allowed here: random)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string text = huge_list(c.text, c.indent);
    const std::string e = LoadError(c.name + ".yaml", text);
    EXPECT_NE(e.find(c.name + ".yaml" + c.error), std::string::npos) << e.substr(0, 300);
    EXPECT_LT(SecondsToRefuse(text), 0.2);  // the tree of the list takes seconds and half a gigabyte
  }
  // What the tables allow still loads, in each form.
  EXPECT_EQ(LoadError("ok.yaml", robot + "    gait: {gait: trot, period: 0.5}\ncommands: {vx: 0.1}\n"
                                         "terrain: {x_g: 1.0, kind: ramp}\n"
                                         "ditches: {random: {count: 2, max_width: 0.1, x_range: [1, 3]}}\n"),
            "");
}

}  // namespace
}  // namespace caravan

