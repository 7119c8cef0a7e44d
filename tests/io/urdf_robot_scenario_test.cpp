// A scenario whose robot names its own URDF (robots[].urdf, issue 13 item 5): the path is relative to
// the scenario file, the derived robot runs a closed loop on the srbd plant, config.json reproduces it,
// and what is not supported or not found gets a message naming the key.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "testing/scratch_dir.hpp"
#include "testing/small_quadruped_urdf.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;
using namespace caravan::testing;  // NOLINT: the test robot

const fs::path kScratch = AddScratchRoot("caravan_urdf_scenario_test_");

// my_dog.urdf and a scenario beside it in a folder of their own; `robot` is the robot's YAML map body.
std::string WriteScenario(const std::string& folder, const std::string& robot, const std::string& extra = "") {
  const fs::path dir = kScratch / folder;
  fs::create_directories(dir);
  std::ofstream(dir / "my_dog.urdf") << DogUrdf();
  const fs::path file = dir / "scenario.yaml";
  std::ofstream(file) << "name: my_dog\nduration: 1.5\n" << extra
                      << "payload: {mass: 3.0, inertia: [0.05, 0.3, 0.3], size: [0.8, 0.1, 0.1]}\n"
                         "robots:\n  - "
                      << robot << "\n";
  return file.string();
}

constexpr const char* kDog = "{urdf: my_dog.urdf, stance: {hip: 0.0, thigh: 0.5, calf: -1.1}, handle: [0, 0, 0], gait: trot}";

TEST(UrdfRobotScenario, RelativeUrdfRunsAClosedLoopOnTheSrbdPlant) {
  const Scenario s = LoadScenarioFile(WriteScenario("run", kDog));
  ASSERT_EQ(s.config.team.robots.size(), 1u);
  const RobotDescription& r = s.config.team.robots[0];
  EXPECT_EQ(r.name, "my_dog");
  EXPECT_NEAR(r.thigh_length, kL1, 1e-15);
  EXPECT_NEAR(r.calf_length, kL2, 1e-15);
  EXPECT_EQ(s.presets[0], "");
  EXPECT_TRUE(fs::path(s.urdf_robots[0].urdf).is_absolute());
  EXPECT_EQ(s.urdf_robots[0].legs[3].foot_link, "RH_FOOT");

  ClosedLoop loop(s.config);
  const RunSummary sum = loop.Run();
  EXPECT_EQ(sum.outcome, RunOutcome::kCompleted) << (sum.failure ? Describe(*sum.failure) : "");
  EXPECT_FALSE(sum.failure.has_value());
  EXPECT_GT(sum.landings, 0);  // it trotted
  EXPECT_LT(sum.payload_max_displacement, 0.05);  // and held the payload where it was
}

TEST(UrdfRobotScenario, ConfigJsonReproducesTheDerivedRobot) {
  const Scenario s = LoadScenarioFile(WriteScenario("json", kDog));
  const std::string json = ScenarioToJson(s);
  EXPECT_NE(json.find("\"RH_FOOT\""), std::string::npos);  // the names the convention found are written
  const Scenario t = LoadScenarioText(json, "config.json");
  const RobotDescription &a = s.config.team.robots[0], &b = t.config.team.robots[0];
  EXPECT_EQ(a.mass, b.mass);
  EXPECT_EQ(a.inertia, b.inertia);
  for (size_t f = 0; f < kNumFeet; ++f) EXPECT_EQ(a.hip_B[f], b.hip_B[f]);
  EXPECT_EQ(a.hand_offset_B, b.hand_offset_B);
  ASSERT_EQ(a.arm_joints.size(), b.arm_joints.size());  // the Z1's joint limits come back from the URDF
  EXPECT_FALSE(a.arm_joints.empty());
  EXPECT_EQ(ScenarioToJson(t), json);
}

TEST(UrdfRobotScenario, KeysAfterUrdfOverrideWhatItDerives) {
  const Scenario s = LoadScenarioFile(WriteScenario(
      "override", "{urdf: my_dog.urdf, arm: none, mass: 20.0, handle: [0, 0, 0], hand_offset: [0.1, 0, 0.2]}"));
  EXPECT_EQ(s.config.team.robots[0].mass, 20.0);
  EXPECT_TRUE(s.config.team.robots[0].arm_joints.empty());
}

// What the loader must refuse, and the key each message names.
TEST(UrdfRobotScenario, BadUrdfEntriesNameTheKey) {
  struct Case {
    std::string robot, extra, key, text;
  };
  const std::vector<Case> cases = {
      {"{urdf: my_dog.urdf, legs: {RH: {foot_link: RH_toe}}, handle: [0, 0, 0]}", "", "robots[0].legs.RH.foot_link",
       "RH_toe"},
      {"{urdf: nowhere.urdf, handle: [0, 0, 0]}", "", "robots[0].urdf", "nowhere.urdf"},
      {"{urdf: my_dog.urdf, preset: laikago, handle: [0, 0, 0]}", "", "robots[0].urdf", "not both"},
      {"{preset: laikago, stance: {hip: 0, thigh: 0.6, calf: -1.2}, handle: [0, 0, 0]}", "", "robots[0].stance",
       "urdf"},
      {"{urdf: my_dog.urdf, arm: ur5, handle: [0, 0, 0]}", "", "robots[0].arm", "ur5"},
      {"{urdf: my_dog.urdf, legs: {LF: {knee: LF_KFE}}, handle: [0, 0, 0]}", "", "robots[0].legs.LF.knee", "calf_joint"},
      {kDog, "plant: {model: mujoco}\n", "robots[0].urdf", "srbd"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string file = WriteScenario("bad" + std::to_string(i), cases[i].robot, cases[i].extra);
    try {
      LoadScenarioFile(file);
      ADD_FAILURE() << cases[i].robot << " loaded";
    } catch (const ScenarioError& e) {
      EXPECT_EQ(e.key(), cases[i].key) << e.what();
      EXPECT_NE(std::string(e.what()).find(cases[i].text), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace caravan
