// A robot derived from the user's own URDF (issue 13, item 5): a small hand-written quadruped with
// ANYmal-style names and masses and lengths unlike the shipped robots, lumped and checked against
// mass properties computed here independently (closed-form leg kinematics, parallel-axis theorem).
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "caravan/model/leg_kinematics.hpp"
#include "caravan/model/presets.hpp"
#include "caravan/model/urdf.hpp"
#include "testing/small_quadruped_urdf.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;

using namespace caravan::testing;  // NOLINT: the test robot's constants

const fs::path& ScratchDir() {
  struct Scratch {
    fs::path path = fs::path(::testing::TempDir()) / ("caravan_urdf_robot_test_" + std::to_string(getpid()));
    ~Scratch() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  };
  static const Scratch scratch;
  return scratch.path;
}

std::string WriteDog(const std::string& name, const DogOptions& o = {}) {
  fs::create_directories(ScratchDir());
  const fs::path p = ScratchDir() / name;
  std::ofstream(p) << DogUrdf(o);
  return p.string();
}

Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }

struct PointBody {
  double m;
  Vec3 c;  // CoM, trunk frame
  Mat3 I;  // about c, trunk axes
};

// The dog's links at stance (0, q2, q3) by hand: the leg is a planar 2R chain below a lateral offset.
std::vector<PointBody> DogBodies(double q2, double q3) {
  std::vector<PointBody> b;
  b.push_back({kTrunkMass, kTrunkCom, kTrunkInertia.asDiagonal()});
  for (size_t f = 0; f < kNumFeet; ++f) {
    const Vec3 hip(kFront[f] * kHipX, kSide[f] * kHipY, 0.0);
    const Vec3 thigh_joint = hip + Vec3(0.0, kSide[f] * kD, 0.0);
    const Vec3 knee = thigh_joint + Ry(q2) * Vec3(0.0, 0.0, -kL1);
    const Vec3 foot = knee + Ry(q2 + q3) * Vec3(0.0, 0.0, -kL2);
    b.push_back({kHipMass, hip + Vec3(0.0, kSide[f] * 0.03, 0.0), kHipInertia.asDiagonal()});
    b.push_back({kThighMass, thigh_joint + Ry(q2) * Vec3(0.0, 0.0, -kThighCom),
                 Ry(q2) * Mat3(kThighInertia.asDiagonal()) * Ry(q2).transpose()});
    b.push_back({kShankMass, knee + Ry(q2 + q3) * Vec3(0.0, 0.0, -kShankCom),
                 Ry(q2 + q3) * Mat3(kShankInertia.asDiagonal()) * Ry(q2 + q3).transpose()});
    b.push_back({kFootMass, foot, Mat3(Vec3::Constant(1e-5).asDiagonal())});
  }
  return b;
}

UrdfRobotSpec DogSpec(const std::string& path, const std::string& arm = "none") {
  UrdfRobotSpec spec;
  spec.urdf = path;
  spec.arm = arm;
  spec.stance = Vec3(0.0, 0.5, -1.1);
  return spec;
}

TEST(UrdfRobot, LumpedMassComAndInertiaMatchTheLinksByTheParallelAxisTheorem) {
  std::string error, key;
  const auto d = LoadRobotFromUrdf(DogSpec(WriteDog("dog.urdf")), &error, &key);
  ASSERT_TRUE(d) << key << ": " << error;
  double m = 0.0;
  Vec3 first = Vec3::Zero();
  for (const PointBody& b : DogBodies(0.5, -1.1)) m += b.m, first += b.m * b.c;
  const Vec3 com = first / m;
  Mat3 I = Mat3::Zero();
  for (const PointBody& b : DogBodies(0.5, -1.1)) {
    const Vec3 r = b.c - com;
    I += b.I + b.m * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());  // parallel-axis theorem
  }
  EXPECT_NEAR(d->lumped_mass, m, 1e-12);
  EXPECT_NEAR(d->robot.mass, m, 1e-12);
  EXPECT_LT((d->com_T - com).norm(), 1e-12);
  EXPECT_LT((d->robot.inertia - I).cwiseAbs().maxCoeff(), 1e-12) << d->robot.inertia << "\n\n" << I;
  // Positions relative to the CoM; the leg geometry as written in the file.
  for (size_t f = 0; f < kNumFeet; ++f) {
    const Vec3 hip(kFront[f] * kHipX, kSide[f] * kHipY, 0.0);
    EXPECT_LT((d->robot.hip_B[f] - (hip - com)).norm(), 1e-12) << kLegs[f];
  }
  EXPECT_NEAR(d->robot.hip_offset, kD, 1e-12);
  EXPECT_NEAR(d->robot.thigh_length, kL1, 1e-12);
  EXPECT_NEAR(d->robot.calf_length, kL2, 1e-12);
  EXPECT_NEAR(d->robot.leg_reach, 0.9 * (kL1 + kL2), 1e-12);
  EXPECT_EQ(d->robot.leg_torque_limit, Vec3(kHaaEffort, kHfeEffort, kKfeEffort));
  EXPECT_EQ(d->robot.name, "my_dog");
  EXPECT_EQ(d->robot.body_size, Vec3(0.6, 0.2, 0.12));
  EXPECT_TRUE(d->robot.arm_joints.empty());
  EXPECT_FALSE(std::isfinite(d->robot.hand_torque_limit));
  // Nominal height: CoM over the foot centres at the stance.
  const Vec3 foot_lf = Vec3(kHipX, kHipY + kD, 0.0) + Ry(0.5) * Vec3(0, 0, -kL1) + Ry(0.5 - 1.1) * Vec3(0, 0, -kL2);
  EXPECT_NEAR(d->robot.nominal_height, com.z() - foot_lf.z(), 1e-12);
}

TEST(UrdfRobot, LegsAreFoundByTheNamingConventionPastTheDecoys) {
  std::string error;
  const auto tree = ReadUrdf(WriteDog("dog_names.urdf"), &error);
  ASSERT_TRUE(tree) << error;
  const auto legs = FindQuadrupedLegs(*tree, {}, &error);
  ASSERT_TRUE(legs) << error;
  for (size_t f = 0; f < kNumFeet; ++f) {
    const std::string L = kLegs[f];
    EXPECT_EQ((*legs)[f].hip_joint, L + "_HAA");
    EXPECT_EQ((*legs)[f].thigh_joint, L + "_HFE");
    EXPECT_EQ((*legs)[f].calf_joint, L + "_KFE");
    EXPECT_EQ((*legs)[f].foot_link, L + "_FOOT");
  }
  // The shipped Unitree files by the same convention give their own names.
  const auto laikago = ReadUrdf(std::string(CARAVAN_SOURCE_DIR) + "/data/robots/laikago.urdf", &error);
  ASSERT_TRUE(laikago) << error;
  const auto unitree = FindQuadrupedLegs(*laikago, {}, &error);
  ASSERT_TRUE(unitree) << error;
  for (size_t f = 0; f < kNumFeet; ++f) {
    EXPECT_EQ((*unitree)[f].hip_joint, UnitreeLegNames()[f].hip_joint);
    EXPECT_EQ((*unitree)[f].calf_joint, UnitreeLegNames()[f].calf_joint);
    EXPECT_EQ((*unitree)[f].foot_link, UnitreeLegNames()[f].foot_link);
  }
}

TEST(UrdfRobot, MissingFootLinkGivesAnErrorNamingTheLegAndTheKey) {
  std::string error, key;
  DogOptions o;
  o.rh_foot = false;
  UrdfRobotSpec spec = DogSpec(WriteDog("dog_no_foot.urdf", o));
  spec.legs[3].foot_link = "RH_FOOT";  // named, but not in the file
  EXPECT_FALSE(LoadRobotFromUrdf(spec, &error, &key));
  EXPECT_EQ(key, "legs.RH.foot_link");
  EXPECT_NE(error.find("RH_FOOT"), std::string::npos) << error;
  EXPECT_NE(error.find("leg RH"), std::string::npos) << error;

  // A link that exists but hangs elsewhere.
  spec.legs[3].foot_link = "LF_FOOT";
  EXPECT_FALSE(LoadRobotFromUrdf(spec, &error, &key));
  EXPECT_EQ(key, "legs.RH.foot_link");
  EXPECT_NE(error.find("not attached below the calf joint 'RH_KFE'"), std::string::npos) << error;

  // A joint name that is not in the file.
  spec.legs[3].foot_link.clear();
  spec.legs[0].thigh_joint = "LF_pitch";
  EXPECT_FALSE(LoadRobotFromUrdf(spec, &error, &key));
  EXPECT_EQ(key, "legs.LF.thigh_joint");
  EXPECT_NE(error.find("LF_pitch"), std::string::npos) << error;
}

TEST(UrdfRobot, WithoutAFootNamedLinkTheOnlyLeafBelowTheKneeIsTriedAndChecked) {
  // No RH foot: the convention falls back to the shank's only leaf (its cover, 5 cm down and 1 cm
  // aside), which the closed-form check then rejects, naming it.
  std::string error, key;
  DogOptions o;
  o.rh_foot = false;
  EXPECT_FALSE(LoadRobotFromUrdf(DogSpec(WriteDog("dog_no_foot2.urdf", o)), &error, &key));
  EXPECT_EQ(key, "urdf");
  EXPECT_NE(error.find("leg RH"), std::string::npos) << error;
  EXPECT_NE(error.find("RH_shank_cover"), std::string::npos) << error;
  // Two leaves below the knee and none named foot: the convention gives up and asks for the name.
  const std::string two = WriteDog("dog_two_leaves.urdf", o);
  std::string text = DogUrdf(o);
  text.replace(text.find("</robot>"), 8,
               "<link name=\"RH_shank_guard\"/><joint name=\"RH_guard_joint\" type=\"fixed\"><parent "
               "link=\"RH_shank\"/><child link=\"RH_shank_guard\"/></joint></robot>");
  std::ofstream(two) << text;
  EXPECT_FALSE(LoadRobotFromUrdf(DogSpec(two), &error, &key));
  EXPECT_EQ(key, "legs.RH.foot_link");
  EXPECT_NE(error.find("no foot link below the calf joint 'RH_KFE'"), std::string::npos) << error;
}

TEST(UrdfRobot, LegsThatTheClosedFormModelCannotDescribeAreRejected) {
  std::string error, key;
  DogOptions flipped;
  flipped.lh_thigh_axis = -Vec3::UnitY();
  EXPECT_FALSE(LoadRobotFromUrdf(DogSpec(WriteDog("dog_flipped.urdf", flipped)), &error, &key));
  EXPECT_EQ(key, "urdf");
  EXPECT_NE(error.find("LH_HFE"), std::string::npos) << error;
  EXPECT_NE(error.find("leg_kinematics"), std::string::npos) << error;

  DogOptions uneven;
  uneven.rf_calf_length = kL2 + 0.03;
  EXPECT_FALSE(LoadRobotFromUrdf(DogSpec(WriteDog("dog_uneven.urdf", uneven)), &error, &key));
  EXPECT_NE(error.find("leg RF"), std::string::npos) << error;
  EXPECT_NE(error.find("one leg geometry"), std::string::npos) << error;
}

TEST(UrdfRobot, DefaultStancePutsTheFeetUnderTheThighJointsAtEightyPercentOfTheLeg) {
  std::string error, key;
  UrdfRobotSpec spec = DogSpec(WriteDog("dog_stance.urdf"));
  spec.stance.reset();
  const auto d = LoadRobotFromUrdf(spec, &error, &key);
  ASSERT_TRUE(d) << key << ": " << error;
  for (size_t f = 0; f < kNumFeet; ++f) {
    const Vec3 thigh_joint = d->robot.hip_B[f] + Vec3(0.0, kSide[f] * kD, 0.0);
    const Vec3 r = d->foot_B[f] - thigh_joint;
    EXPECT_NEAR(r.x(), 0.0, 1e-12) << kLegs[f];
    EXPECT_NEAR(r.y(), 0.0, 1e-12) << kLegs[f];
    EXPECT_NEAR(-r.z(), kDefaultStanceExtension * (kL1 + kL2), 1e-12) << kLegs[f];
  }
}

TEST(UrdfRobot, Z1ArmAddsItsOwnMassAndGivesTheArmJoints) {
  std::string error, key;
  const std::string path = WriteDog("dog_z1.urdf");
  const auto bare = LoadRobotFromUrdf(DogSpec(path, "none"), &error, &key);
  ASSERT_TRUE(bare) << error;
  const auto armed = LoadRobotFromUrdf(DogSpec(path, "z1"), &error, &key);
  ASSERT_TRUE(armed) << key << ": " << error;
  const auto z1 = LumpUrdf(std::string(CARAVAN_SOURCE_DIR) + "/data/robots/z1_arm.urdf", {}, &error);
  ASSERT_TRUE(z1) << error;
  EXPECT_NEAR(armed->lumped_mass, bare->lumped_mass + z1->total_mass, 1e-9);
  EXPECT_FALSE(armed->robot.arm_joints.empty());
  EXPECT_TRUE(std::isfinite(armed->robot.hand_torque_limit));
  // Mounted on top of the trunk box (centre z 0.01, 0.12 high): the arm's root 0.07 m above the trunk origin.
  EXPECT_LT((armed->arm_mount.translation() - Vec3(0.0, 0.0, 0.07)).norm(), 1e-12);
  EXPECT_LE((armed->robot.hand_offset_B - armed->robot.shoulder_B).norm(), armed->robot.arm_reach);
}

// The shipped Laikago through `urdf:` (same stance and Z1 mount as data/presets/laikago.yaml) is the
// laikago preset except for the preset's overrides of mass and inertia (the paper's Table I values).
TEST(UrdfRobot, ShippedLaikagoGivesTheLaikagoPresetUpToItsTableIOverrides) {
  std::string error, key;
  UrdfRobotSpec spec;
  spec.urdf = std::string(CARAVAN_SOURCE_DIR) + "/data/robots/laikago.urdf";
  spec.stance = Vec3(0.0, 0.6, -1.2);
  spec.arm_mount = Vec3(0.10, 0.0, 0.1105);
  const auto u = LoadRobotFromUrdf(spec, &error, &key);
  ASSERT_TRUE(u) << key << ": " << error;
  const auto p = LoadRobotPresetDetails("laikago", &error);
  ASSERT_TRUE(p) << error;
  const RobotDescription &a = u->robot, &b = p->robot;
  EXPECT_EQ(u->lumped_mass, p->lumped_mass);
  EXPECT_EQ(u->lumped_inertia, p->lumped_inertia);
  EXPECT_EQ(a.mass, u->lumped_mass);
  EXPECT_EQ(b.mass, 25.2);  // the override
  for (size_t f = 0; f < kNumFeet; ++f) EXPECT_EQ(a.hip_B[f], b.hip_B[f]) << f;
  EXPECT_EQ(a.leg_reach, b.leg_reach);
  EXPECT_EQ(a.shoulder_B, b.shoulder_B);
  EXPECT_EQ(a.hand_offset_B, b.hand_offset_B);
  EXPECT_EQ(a.arm_reach, b.arm_reach);
  EXPECT_EQ(a.nominal_height, b.nominal_height);
  EXPECT_EQ(a.leg_torque_limit, b.leg_torque_limit);
  EXPECT_EQ(a.hand_torque_limit, b.hand_torque_limit);
  EXPECT_EQ(a.hip_offset, b.hip_offset);
  EXPECT_EQ(a.thigh_length, b.thigh_length);
  EXPECT_EQ(a.calf_length, b.calf_length);
  EXPECT_EQ(a.body_size, b.body_size);
  ASSERT_EQ(a.arm_joints.size(), b.arm_joints.size());
  for (size_t j = 0; j < a.arm_joints.size(); ++j) EXPECT_EQ(a.arm_joints[j].origin_B, b.arm_joints[j].origin_B);
  for (size_t f = 0; f < kNumFeet; ++f) EXPECT_EQ(u->legs[f].foot_link, p->legs[f].foot_link);
}

TEST(UrdfRobot, EveryShippedQuadrupedPassesTheClosedFormLegCheck) {
  for (const char* robot : {"laikago", "a1", "aliengo"}) {
    std::string error;
    const auto tree = ReadUrdf(std::string(CARAVAN_SOURCE_DIR) + "/data/robots/" + robot + ".urdf", &error);
    ASSERT_TRUE(tree) << error;
    const auto g = CheckClosedFormLegs(*tree, UnitreeLegNames(), &error);
    ASSERT_TRUE(g) << robot << ": " << error;
    const auto p = LoadRobotPresetDetails(robot, &error);
    ASSERT_TRUE(p) << error;
    EXPECT_NEAR(g->thigh_length, p->robot.thigh_length, 1e-12) << robot;
    EXPECT_NEAR(g->calf_length, p->robot.calf_length, 1e-12) << robot;
    EXPECT_NEAR(g->hip_offset, p->robot.hip_offset, 1e-12) << robot;
  }
}

}  // namespace
}  // namespace caravan
