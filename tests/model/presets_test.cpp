#include "caravan/model/presets.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace caravan {
namespace {

namespace fs = std::filesystem;

const std::string kRobots = std::string(CARAVAN_SOURCE_DIR) + "/data/robots/";

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Sums every <mass value="..."> outside XML comments by plain string search: independent of the
// tinyxml2 walk and the tree traversal under test.
double SumMassAttributes(const std::string& path) {
  std::string text = ReadFile(path);
  for (size_t a = text.find("<!--"); a != std::string::npos; a = text.find("<!--", a)) {
    const size_t b = text.find("-->", a);
    text.erase(a, b == std::string::npos ? std::string::npos : b + 3 - a);
  }
  double sum = 0.0;
  const std::string tag = "<mass value=\"";
  for (size_t a = text.find(tag); a != std::string::npos; a = text.find(tag, a + 1)) {
    sum += std::stod(text.substr(a + tag.size()));
  }
  return sum;
}

// Scratch space of this process (several builds may run the suite at once), removed at exit.
const fs::path& ScratchDir() {
  struct Scratch {
    fs::path path = fs::path(::testing::TempDir()) / ("caravan_presets_test_" + std::to_string(getpid()));
    ~Scratch() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  };
  static const Scratch scratch;
  return scratch.path;
}

fs::path WriteTempFile(const std::string& name, const std::string& text) {
  const fs::path path = ScratchDir() / name;
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path;
}

// Sets an environment variable for one scope and restores the previous value.
class ScopedEnv {
 public:
  ScopedEnv(const char* key, const std::string& value) : key_(key) {
    if (const char* old = std::getenv(key)) old_ = old;
    setenv(key, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(key_, old_->c_str(), 1);
    } else {
      unsetenv(key_);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* key_;
  std::optional<std::string> old_;
};

void ExpectPhysicalInertia(const Mat3& inertia, const std::string& who) {
  EXPECT_LT((inertia - inertia.transpose()).cwiseAbs().maxCoeff(), 1e-12) << who;
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  const Vec3 l = eig.eigenvalues();  // ascending
  EXPECT_GT(l(0), 0.0) << who;
  EXPECT_GE(l(0) + l(1), l(2)) << who << ": principal moments " << l.transpose();
}

TEST(UrdfLumping, LaikagoTotalMassIsTheSumOfItsLinkMasses) {
  const std::string path = kRobots + "laikago.urdf";
  std::string error;
  const auto lumped = LumpQuadrupedUrdf(path, 0.0, 0.6, -1.2, &error);
  ASSERT_TRUE(lumped) << error;
  EXPECT_NEAR(lumped->total_mass, SumMassAttributes(path), 1e-9);
  // Unitree's laikago_description: trunk 13.733 kg, per leg hip 1.096 + thigh 1.528 + calf 0.241
  // + foot 0.06 kg.
  EXPECT_NEAR(lumped->total_mass, 13.733 + 4.0 * (1.096 + 1.528 + 0.241 + 0.06), 1e-9);
}

TEST(UrdfLumping, EveryShippedUrdfTotalMassIsTheSumOfItsLinkMasses) {
  for (const char* name : {"laikago", "a1", "aliengo", "z1_arm"}) {
    const std::string path = kRobots + name + ".urdf";
    std::string error;
    const auto body = LumpUrdf(path, {}, &error);
    ASSERT_TRUE(body) << error;
    EXPECT_NEAR(body->total_mass, SumMassAttributes(path), 1e-9) << name;
  }
}

TEST(UrdfLumping, CompositeInertiaIsSymmetricPositiveDefiniteAndSatisfiesTriangleInequality) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> hip(-0.5, 0.5), thigh(0.0, 1.5), calf(-2.5, -0.7), arm(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    for (const char* name : {"laikago", "a1", "aliengo"}) {
      std::string error;
      const auto lumped =
          LumpQuadrupedUrdf(kRobots + name + ".urdf", hip(rng), thigh(rng), calf(rng), &error);
      ASSERT_TRUE(lumped) << error;
      ExpectPhysicalInertia(lumped->inertia, name);
    }
    std::string error;
    const auto z1 = LumpUrdf(kRobots + "z1_arm.urdf",
                             {{"joint1", arm(rng)},
                              {"joint2", 1.0 + arm(rng)},
                              {"joint3", -1.0 + arm(rng)},
                              {"joint4", arm(rng)},
                              {"joint5", arm(rng)},
                              {"joint6", arm(rng)}},
                             &error);
    ASSERT_TRUE(z1) << error;
    ExpectPhysicalInertia(z1->inertia, "z1_arm");
  }
}

// Root "base" (massless), a revolute joint about z at (0, 0, h) to link "rod" carrying a point
// mass m2 at (L, 0, 0), and a point mass m1 on the base at (-a, 0, 0).
std::string TwoPointMassUrdf(double m1, double a, double m2, double L, double h) {
  std::ostringstream os;
  os.precision(17);
  os << "<?xml version=\"1.0\"?>\n<robot name=\"two_points\">\n"
     << "  <link name=\"base\"/>\n"
     << "  <link name=\"p1\"><inertial><origin xyz=\"" << -a << " 0 0\" rpy=\"0.3 -0.2 1.0\"/><mass value=\""
     << m1 << "\"/><inertia ixx=\"0\" iyy=\"0\" izz=\"0\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
     << "  <link name=\"rod\"><inertial><origin xyz=\"" << L << " 0 0\"/><mass value=\"" << m2
     << "\"/><inertia ixx=\"0\" iyy=\"0\" izz=\"0\"/></inertial></link>\n"
     << "  <joint name=\"fix\" type=\"fixed\"><parent link=\"base\"/><child link=\"p1\"/></joint>\n"
     << "  <joint name=\"spin\" type=\"revolute\"><origin xyz=\"0 0 " << h
     << "\"/><parent link=\"base\"/><child link=\"rod\"/><axis xyz=\"0 0 2\"/></joint>\n"
     << "  <transmission name=\"t\"><joint name=\"spin\"/></transmission>\n"
     << "</robot>\n";
  return os.str();
}

TEST(UrdfLumping, TwoPointMassesGiveAnalyticComAndInertia) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> mass(0.5, 5.0), length(0.1, 1.0), angle(-3.0, 3.0);
  for (int trial = 0; trial < 5; ++trial) {
    const double m1 = mass(rng), m2 = mass(rng), a = length(rng), L = length(rng), h = length(rng);
    const double q = angle(rng);
    const fs::path path = WriteTempFile("two_points.urdf", TwoPointMassUrdf(m1, a, m2, L, h));
    std::string error;
    const auto body = LumpUrdf(path.string(), {{"spin", q}}, &error);
    ASSERT_TRUE(body) << error;
    const Vec3 p1(-a, 0.0, 0.0);
    const Vec3 p2(L * std::cos(q), L * std::sin(q), h);
    const double M = m1 + m2;
    EXPECT_NEAR(body->total_mass, M, 1e-12);
    EXPECT_LT((body->com_R - (m1 * p1 + m2 * p2) / M).norm(), 1e-12);
    // Two point masses about their CoM: the reduced mass at their separation d.
    const Vec3 d = p2 - p1;
    const Mat3 expected = m1 * m2 / M * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    EXPECT_LT((body->inertia - expected).cwiseAbs().maxCoeff(), 1e-12) << body->inertia << "\nvs\n"
                                                                       << expected;
  }
}

TEST(UrdfLumping, LinkInertiaIsRotatedByItsInertialOrigin) {
  const fs::path path = WriteTempFile("one_box.urdf",
                                      "<robot name=\"box\"><link name=\"b\"><inertial>"
                                      "<origin xyz=\"0.1 0.2 0.3\" rpy=\"0 0 1.5707963267948966\"/>"
                                      "<mass value=\"2\"/><inertia ixx=\"1\" iyy=\"2\" izz=\"3\" ixy=\"0\" "
                                      "ixz=\"0\" iyz=\"0\"/></inertial></link></robot>");
  std::string error;
  const auto body = LumpUrdf(path.string(), {}, &error);
  ASSERT_TRUE(body) << error;
  EXPECT_LT((body->com_R - Vec3(0.1, 0.2, 0.3)).norm(), 1e-12);
  // A quarter turn about z swaps the x and y moments.
  EXPECT_LT((body->inertia - Mat3(Vec3(2.0, 1.0, 3.0).asDiagonal())).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(UrdfLumping, CalfMinusTwiceThighPutsEachFootUnderItsThighJoint) {
  std::string error;
  for (const double thigh : {0.3, 0.6, 0.9}) {
    const auto lumped = LumpQuadrupedUrdf(kRobots + "laikago.urdf", 0.0, thigh, -2.0 * thigh, &error);
    ASSERT_TRUE(lumped) << error;
    for (int f = 0; f < kNumFeet; ++f) {
      const auto i = static_cast<size_t>(f);
      const Vec3 d = lumped->foot_T[i] - lumped->hip_T[i];
      const double side = (f == 0 || f == 2) ? 1.0 : -1.0;
      EXPECT_NEAR(d.x(), 0.0, 1e-12) << kFootNames[i];
      EXPECT_NEAR(d.y(), side * lumped->hip_offset, 1e-12) << kFootNames[i];
      EXPECT_NEAR(d.z(), -(lumped->thigh_length + lumped->calf_length) * std::cos(thigh), 1e-12)
          << kFootNames[i];
    }
  }
  EXPECT_NE(LumpQuadrupedUrdf(kRobots + "laikago.urdf", 0.0, 0.6, 0.0, &error)->foot_T[0].x(), 0.0);
}

TEST(UrdfLumping, LaikagoLegGeometryMatchesItsJointOrigins) {
  std::string error;
  const auto lumped = LumpQuadrupedUrdf(kRobots + "laikago.urdf", 0.0, 0.6, -1.2, &error);
  ASSERT_TRUE(lumped) << error;
  // laikago.urdf: thigh joint 0.037 m beside the hip, calf joint and foot 0.25 m down each link.
  EXPECT_NEAR(lumped->thigh_length, 0.25, 1e-12);
  EXPECT_NEAR(lumped->calf_length, 0.25, 1e-12);
  EXPECT_NEAR(lumped->hip_offset, 0.037, 1e-12);
  EXPECT_LT((lumped->trunk_box - Vec3(0.5616, 0.172, 0.1875)).norm(), 1e-12);
}

TEST(UrdfLumping, LaikagoHipsAreMirrorSymmetricInPaperFootOrder) {
  std::string error;
  const auto lumped = LumpQuadrupedUrdf(kRobots + "laikago.urdf", 0.0, 0.6, -1.2, &error);
  ASSERT_TRUE(lumped) << error;
  const auto& h = lumped->hip_T;
  const auto lf = static_cast<size_t>(Foot::kLF), rf = static_cast<size_t>(Foot::kRF);
  const auto lh = static_cast<size_t>(Foot::kLH), rh = static_cast<size_t>(Foot::kRH);
  // LF = Unitree FL: front (+x) left (+y).
  EXPECT_GT(h[lf].x(), 0.1);
  EXPECT_GT(h[lf].y(), 0.05);
  EXPECT_LT((h[rf] - Vec3(h[lf].x(), -h[lf].y(), h[lf].z())).norm(), 1e-12);
  EXPECT_LT((h[lh] - Vec3(-h[lf].x(), h[lf].y(), h[lf].z())).norm(), 1e-12);
  EXPECT_LT((h[rh] - Vec3(-h[lf].x(), -h[lf].y(), h[lf].z())).norm(), 1e-12);
  // Relative to the lumped CoM (which sits slightly forward, toward the arm) the mirror is only
  // approximate.
  const auto preset = LoadRobotPreset("laikago", &error);
  ASSERT_TRUE(preset) << error;
  const auto& b = preset->hip_B;
  EXPECT_NEAR(b[lf].y(), -b[rf].y(), 1e-3);
  EXPECT_NEAR(b[lf].x(), -b[lh].x(), 0.05);
  EXPECT_NEAR(b[lf].x(), b[rf].x(), 1e-12);
  EXPECT_NEAR(b[lf].z(), b[rh].z(), 1e-12);
}

TEST(UrdfLumping, MissingMalformedAndNonUnitreeFilesGiveMessagesNamingThem) {
  std::string error;
  const std::string missing = (ScratchDir() / "no_such_robot.urdf").string();
  EXPECT_FALSE(LumpQuadrupedUrdf(missing, 0.0, 0.6, -1.2, &error));
  EXPECT_NE(error.find(missing), std::string::npos) << error;

  const fs::path bad = WriteTempFile("bad.urdf", "<robot name=\"x\"><link name=\"a\"></robot>");
  EXPECT_FALSE(LumpUrdf(bad.string(), {}, &error));
  EXPECT_NE(error.find(bad.string()), std::string::npos) << error;
  EXPECT_NE(error.find("XML"), std::string::npos) << error;

  // The arm is a valid URDF, but not a Unitree quadruped.
  EXPECT_FALSE(LumpQuadrupedUrdf(kRobots + "z1_arm.urdf", 0.0, 0.6, -1.2, &error));
  EXPECT_NE(error.find("FL_hip_joint"), std::string::npos) << error;

  EXPECT_FALSE(LumpUrdf(kRobots + "z1_arm.urdf", {{"joint9", 0.1}}, &error));
  EXPECT_NE(error.find("joint9"), std::string::npos) << error;

  const fs::path number = WriteTempFile(
      "number.urdf",
      "<robot name=\"x\"><link name=\"a\"><inertial><mass value=\"heavy\"/><inertia ixx=\"1\" iyy=\"1\" "
      "izz=\"1\"/></inertial></link></robot>");
  EXPECT_FALSE(LumpUrdf(number.string(), {}, &error));
  EXPECT_NE(error.find("link 'a'/inertial/mass"), std::string::npos) << error;
}

TEST(RobotPresets, NamesListTheShippedPresetFiles) {
  const auto names = RobotPresetNames();
  for (const char* expected : {"laikago", "a1", "aliengo"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
}

TEST(RobotPresets, EveryPresetLoadsWithNominalFeetWithinLegReachAndHandWithinArmReach) {
  const auto names = RobotPresetNames();
  ASSERT_GE(names.size(), 3u);
  for (const auto& name : names) {
    std::string error;
    const auto details = LoadRobotPresetDetails(name, &error);
    ASSERT_TRUE(details) << error;
    const RobotDescription& r = details->robot;
    EXPECT_EQ(r.name, name);
    TeamDescription team;
    team.robots = {r};
    team.payload.handles.resize(1);
    EXPECT_EQ(ValidateTeam(team), "") << name;
    ExpectPhysicalInertia(r.inertia, name);
    for (int f = 0; f < kNumFeet; ++f) {
      const auto i = static_cast<size_t>(f);
      // The URDF's feet at the nominal stance, and the controller's nominal foot under the hip.
      EXPECT_LT((details->foot_B[i] - r.hip_B[i]).norm(), r.leg_reach) << name << " " << kFootNames[i];
      EXPECT_LT(r.nominal_height + r.hip_B[i].z(), r.leg_reach) << name << " " << kFootNames[i];
      EXPECT_NEAR(details->foot_B[i].z(), -r.nominal_height, 1e-12) << name << " " << kFootNames[i];
    }
    const Vec3 hand_from_shoulder = r.hand_offset_B - r.shoulder_B;
    EXPECT_LT(hand_from_shoulder.norm(), r.arm_reach) << name;
    EXPECT_LE(r.arm_reach, details->arm_stretched_length) << name;
    // In front of and above the shoulder, which sits above the CoM.
    EXPECT_GT(hand_from_shoulder.x(), 0.1) << name;
    EXPECT_GT(hand_from_shoulder.z(), 0.1) << name;
    EXPECT_GT(r.shoulder_B.z(), 0.0) << name;
    EXPECT_GT(r.body_size.minCoeff(), 0.0) << name;
    EXPECT_GT(r.thigh_length, 0.0) << name;
    EXPECT_GT(r.calf_length, 0.0) << name;
  }
}

TEST(RobotPresets, NominalCoMHeightsAreTypicalForEachRobot) {
  // Standing heights the presets aim at: Laikago ~0.45 m, Aliengo ~0.42 m, A1 ~0.30 m.
  for (const auto& [name, height] : {std::pair{"laikago", 0.45}, {"aliengo", 0.42}, {"a1", 0.30}}) {
    std::string error;
    const auto r = LoadRobotPreset(name, &error);
    ASSERT_TRUE(r) << error;
    EXPECT_NEAR(r->nominal_height, height, 0.02) << name;
  }
}

TEST(RobotPresets, LaikagoUsesTableIMassAndInertiaButUrdfHipsAndReach) {
  std::string error;
  const auto details = LoadRobotPresetDetails("laikago", &error);
  ASSERT_TRUE(details) << error;
  EXPECT_DOUBLE_EQ(details->robot.mass, 25.2);
  EXPECT_LT((details->robot.inertia - Mat3(Vec3(0.4, 1.0, 1.0).asDiagonal())).norm(), 1e-15);
  // The override replaced something different: URDF + arm weigh more.
  EXPECT_GT(std::abs(details->lumped_mass - 25.2), 1.0);
  const auto lumped = LumpQuadrupedUrdf(kRobots + "laikago.urdf", 0.0, 0.6, -1.2, &error);
  ASSERT_TRUE(lumped) << error;
  EXPECT_NEAR(details->robot.leg_reach, 0.9 * (lumped->thigh_length + lumped->calf_length), 1e-12);
  const Vec3 hips_span = details->robot.hip_B[0] - details->robot.hip_B[3];
  EXPECT_LT((hips_span - (lumped->hip_T[0] - lumped->hip_T[3])).norm(), 1e-12);
}

TEST(RobotPresets, A1AndAliengoUseTheLumpedUrdfAndArmMass) {
  std::string error;
  const auto z1 = LumpUrdf(kRobots + "z1_arm.urdf", {}, &error);
  ASSERT_TRUE(z1) << error;
  for (const char* name : {"a1", "aliengo"}) {
    const auto details = LoadRobotPresetDetails(name, &error);
    ASSERT_TRUE(details) << error;
    const double expected = SumMassAttributes(kRobots + name + ".urdf") + z1->total_mass;
    EXPECT_NEAR(details->robot.mass, expected, 1e-9) << name;
    EXPECT_LT((details->robot.inertia - details->lumped_inertia).norm(), 1e-15) << name;
  }
}

TEST(RobotPresets, NamesAreCaseInsensitive) {
  std::string error;
  const auto upper = LoadRobotPreset("AlienGo", &error);
  ASSERT_TRUE(upper) << error;
  EXPECT_EQ(upper->name, "aliengo");
}

TEST(RobotPresets, UnknownNameGivesMessageNamingItAndTheAvailablePresets) {
  std::string error;
  EXPECT_FALSE(LoadRobotPreset("spot_mini", &error));
  EXPECT_NE(error.find("spot_mini"), std::string::npos) << error;
  EXPECT_NE(error.find("laikago"), std::string::npos) << error;
  EXPECT_FALSE(LoadRobotPreset("../robots/a1", &error));
  EXPECT_NE(error.find("../robots/a1"), std::string::npos) << error;
}

// A data directory with the shipped URDFs and one preset file written by the test.
fs::path DataDirWithPreset(const std::string& preset_name, const std::string& yaml) {
  const fs::path dir = ScratchDir() / ("data_" + preset_name);
  fs::remove_all(dir);
  fs::create_directories(dir / "presets");
  fs::create_directory_symlink(fs::path(kRobots), dir / "robots");
  std::ofstream(dir / "presets" / (preset_name + ".yaml")) << yaml;
  return dir;
}

std::string LaikagoYamlWith(const std::string& from, const std::string& to) {
  std::string yaml = ReadFile(std::string(CARAVAN_SOURCE_DIR) + "/data/presets/laikago.yaml");
  const size_t at = yaml.find(from);
  if (at == std::string::npos) ADD_FAILURE() << "laikago.yaml lacks '" << from << "'";
  return at == std::string::npos ? yaml : yaml.replace(at, from.size(), to);
}

TEST(RobotPresets, DataDirectoryFollowsTheEnvironmentVariable) {
  const fs::path dir = DataDirWithPreset("copy", LaikagoYamlWith("name: laikago", "name: copy"));
  {
    const ScopedEnv env("CARAVAN_DATA_DIR", dir.string());
    EXPECT_EQ(DataDirectory(), dir.string());
    EXPECT_EQ(RobotPresetNames(), std::vector<std::string>{"copy"});
    std::string error;
    const auto copy = LoadRobotPreset("copy", &error);
    ASSERT_TRUE(copy) << error;
    EXPECT_DOUBLE_EQ(copy->mass, 25.2);
  }
  EXPECT_NE(DataDirectory(), dir.string());
}

TEST(RobotPresets, MissingUrdfGivesMessageNamingTheFileAndKey) {
  const fs::path dir =
      DataDirWithPreset("broken", LaikagoYamlWith("robots/laikago.urdf", "robots/nowhere.urdf"));
  const ScopedEnv env("CARAVAN_DATA_DIR", dir.string());
  std::string error;
  EXPECT_FALSE(LoadRobotPreset("broken", &error));
  EXPECT_NE(error.find("broken.yaml"), std::string::npos) << error;
  EXPECT_NE(error.find("'urdf'"), std::string::npos) << error;
  EXPECT_NE(error.find("nowhere.urdf"), std::string::npos) << error;
}

TEST(RobotPresets, BadValuesGiveMessagesNamingTheFileAndKey) {
  struct Case {
    std::string from, to, key;
  };
  const std::vector<Case> cases = {
      {"  reach: 0.4", "  # no reach", "arm.reach"},
      {"  reach: 0.4", "  reach: 2.0", "arm.reach"},
      {"mass: 25.2", "mass: -1", "overrides.mass"},
      {"inertia: [0.4, 1.0, 1.0]", "inertia: [0.1, 0.1, 1.0]", "overrides.inertia"},
      {"inertia: [0.4, 1.0, 1.0]", "inertia: [0.4, 1.0]", "overrides.inertia"},
      {"stance: {hip: 0.0, thigh: 0.6, calf: -1.2}", "stance: {hip: 0.0, thigh: 0.0, calf: 0.0}", "stance"},
      {"joint3: -0.3,", "joint3: -2.5,", "arm.joints"},
      {"leg_reach_margin: 0.9", "leg_reach_margn: 0.9", "leg_reach_margn"},
      {"thigh: 0.6", "thigh: tall", "stance.thigh"},
      {"joint2: 1.1,", "joint7: 1.1,", "arm.joints.joint7"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string name = "bad" + std::to_string(i);
    const fs::path dir = DataDirWithPreset(name, LaikagoYamlWith(cases[i].from, cases[i].to));
    const ScopedEnv env("CARAVAN_DATA_DIR", dir.string());
    std::string error;
    EXPECT_FALSE(LoadRobotPreset(name, &error)) << cases[i].to;
    EXPECT_NE(error.find(name + ".yaml"), std::string::npos) << error;
    EXPECT_NE(error.find("'" + cases[i].key + "'"), std::string::npos) << cases[i].to << " -> " << error;
  }
}

}  // namespace
}  // namespace caravan

namespace caravan {
namespace {

TEST(RobotPresets, LegTorqueLimitsAreTheUrdfEfforts) {
  // Laikago 20/55/55 N m, A1 33.5 on every joint, Aliengo 35.278/35.278/44.4 (their URDFs' <limit effort>).
  for (const auto& [name, limit] : {std::pair{"laikago", Vec3(20.0, 55.0, 55.0)}, {"a1", Vec3(33.5, 33.5, 33.5)},
                                    {"aliengo", Vec3(35.278, 35.278, 44.4)}}) {
    std::string error;
    const auto r = LoadRobotPreset(name, &error);
    ASSERT_TRUE(r) << error;
    EXPECT_EQ(r->leg_torque_limit, limit) << name;
  }
}

// The arm-joint rows of the hand-wrench limit are the virtual work of the wrench: tau_j = f . dp/dq_j
// + tau . omega_j with the hand point's motion taken from the arm URDF's chain at perturbed angles.
TEST(RobotPresets, ArmJointLoadsAreTheVirtualWorkOfTheHandWrench) {
  std::string error;
  const auto details = LoadRobotPresetDetails("laikago", &error);
  ASSERT_TRUE(details) << error;
  const RobotDescription& r = details->robot;
  ASSERT_EQ(r.arm_joints.size(), 6u);  // joint1 .. joint6 of the Z1
  const auto hand_pose = [&](const std::map<std::string, double>& q) {
    const auto arm = LumpUrdf(details->arm_urdf, q, nullptr);
    EXPECT_TRUE(arm);
    return Eigen::Isometry3d(details->arm_mount * arm->X_RL.at(details->hand_link));
  };
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 50.0);
  const Vec3 f(n(rng), n(rng), n(rng)), tau(0.1 * n(rng), 0.1 * n(rng), 0.1 * n(rng));
  double largest = 0.0;
  for (const ArmJointLimit& joint : r.arm_joints) {
    const double h = 1e-6;
    auto plus = details->arm_joints, minus = details->arm_joints;
    plus[joint.name] += h;
    minus[joint.name] -= h;
    const Eigen::Isometry3d Xp = hand_pose(plus), Xm = hand_pose(minus);
    const Vec3 dp = (Xp * details->hand_point - Xm * details->hand_point) / (2 * h);
    const Eigen::AngleAxisd rot(Xp.linear() * Xm.linear().transpose());
    const Vec3 omega = rot.angle() * rot.axis() / (2 * h);
    const double expected = f.dot(dp) + tau.dot(omega);
    const Vec3 c = joint.axis_B.cross(r.hand_offset_B - joint.origin_B);
    EXPECT_NEAR(c.dot(f) + joint.axis_B.dot(tau), expected, 1e-5 * (1.0 + std::abs(expected))) << joint.name;
    EXPECT_DOUBLE_EQ(joint.effort, joint.name == "joint2" ? 60.0 : 30.0) << joint.name;
    largest = std::max(largest, std::abs(expected));
  }
  EXPECT_GT(largest, 1.0);  // the wrench loads the arm
}

// The arm's own weight in the same rows: a_j . (s_j x g) is gravity's generalized force on joint j,
// M g . dc/dq_j with c the arm's CoM (the URDF's lumped arm at perturbed angles) and M its mass: only
// the links beyond the joint move with it. At the nominal pose it loads the elbow (joint3) by about
// 4 N m (scripts/arm_loads.py).
TEST(RobotPresets, ArmJointGravityLoadsAreTheVirtualWorkOfTheArmsWeight) {
  std::string error;
  const auto details = LoadRobotPresetDetails("laikago", &error);
  ASSERT_TRUE(details) << error;
  const RobotDescription& r = details->robot;
  ASSERT_EQ(r.arm_joints.size(), 6u);
  const Vec3 g(0.0, 0.0, -9.81);
  const auto arm_com = [&](const std::map<std::string, double>& q, double* mass) {
    const auto arm = LumpUrdf(details->arm_urdf, q, nullptr);
    EXPECT_TRUE(arm);
    *mass = arm->total_mass;
    return Vec3(details->arm_mount * arm->com_R);
  };
  for (const ArmJointLimit& joint : r.arm_joints) {
    const double h = 1e-6;
    auto plus = details->arm_joints, minus = details->arm_joints;
    plus[joint.name] += h;
    minus[joint.name] -= h;
    double mass = 0.0;
    const Vec3 dc = (arm_com(plus, &mass) - arm_com(minus, &mass)) / (2 * h);
    const double expected = mass * g.dot(dc);
    EXPECT_NEAR(joint.axis_B.dot(joint.mass_moment_B.cross(g)), expected, 1e-6 * (1.0 + std::abs(expected))) << joint.name;
    if (joint.name == "joint3") {
      EXPECT_GT(std::abs(expected), 3.0);
      EXPECT_LT(std::abs(expected), 6.0);
    }
  }
}

}  // namespace
}  // namespace caravan
