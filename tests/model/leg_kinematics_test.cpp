#include "caravan/model/leg_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "caravan/model/presets.hpp"
#include "testing/finite_difference.hpp"

namespace caravan {
namespace {

using testing::CentralDifference;
using testing::RelativeError;

// Joint angles on the stance branch (foot below the thigh joint, knee bent backwards).
Vec3 RandomStanceAngles(std::mt19937& rng) {
  std::uniform_real_distribution<double> q1(-0.6, 0.6), q2(-0.4, 1.4), q3(-2.4, -0.3);
  return Vec3(q1(rng), q2(rng), q3(rng));
}

std::vector<LegGeometry> Legs() {
  std::vector<LegGeometry> legs;
  for (const double side : {1.0, -1.0}) {
    legs.push_back({0.037, 0.25, 0.25, side});  // Laikago-like
    legs.push_back({0.0838, 0.2, 0.2, side});   // A1-like
    legs.push_back({0.05, 0.3, 0.22, side});    // unequal segments
  }
  return legs;
}

TEST(LegKinematics, InverseRoundTripsForward) {
  std::mt19937 rng(7);
  for (const LegGeometry& leg : Legs()) {
    for (int n = 0; n < 200; ++n) {
      const Vec3 q = RandomStanceAngles(rng);
      // The branch: the foot below the thigh joint in the abducted plane.
      if (-leg.thigh_length * std::cos(q(1)) - leg.calf_length * std::cos(q(1) + q(2)) >= -1e-3) continue;
      const Vec3 p = LegForward(leg, q);
      Vec3 q_ik = Vec3::Constant(99.0);
      ASSERT_EQ(LegInverse(leg, p, &q_ik), LegIkStatus::kOk) << p.transpose();
      EXPECT_LT((q_ik - q).norm(), 1e-9) << "q " << q.transpose() << " ik " << q_ik.transpose();
      EXPECT_LT((LegForward(leg, q_ik) - p).norm(), 1e-12);
    }
  }
}

TEST(LegKinematics, ForwardMatchesTheUrdfChainOfEveryPreset) {
  // The URDF's own joint frames (LumpQuadrupedUrdf walks them) put the feet where LegForward does.
  const Vec3 angles(0.25, 0.8, -1.4);
  for (const std::string& name : RobotPresetNames()) {
    std::string error;
    const auto details = LoadRobotPresetDetails(name, &error);
    ASSERT_TRUE(details) << error;
    const auto lumped = LumpQuadrupedUrdf(details->urdf, angles(0), angles(1), angles(2), &error);
    ASSERT_TRUE(lumped) << error;
    for (int f = 0; f < kNumFeet; ++f) {
      const LegGeometry leg = LegOf(details->robot, f);
      // LumpQuadrupedUrdf mirrors the hip angle on the right legs.
      const Vec3 q(leg.side * angles(0), angles(1), angles(2));
      const Vec3 p_urdf = lumped->foot_T[static_cast<size_t>(f)] - lumped->hip_T[static_cast<size_t>(f)];
      EXPECT_LT((LegForward(leg, q) - p_urdf).norm(), 1e-9) << name << " foot " << kFootNames[f];
    }
  }
}

TEST(LegKinematics, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(11);
  for (const LegGeometry& leg : Legs()) {
    for (int n = 0; n < 20; ++n) {
      const Vec3 q = RandomStanceAngles(rng);
      const Eigen::MatrixXd fd = CentralDifference(3, 3, [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        return LegForward(leg, q + Vec3(d));
      });
      EXPECT_LT(RelativeError(LegJacobian(leg, q), fd), 1e-8);
    }
  }
}

TEST(LegKinematics, TorquesDoTheVirtualWorkOfTheGroundForce) {
  // tau . dq = -f . dp for every small joint motion dq, computed from LegForward alone.
  std::mt19937 rng(13);
  std::normal_distribution<double> force(0.0, 80.0);
  for (const LegGeometry& leg : Legs()) {
    const Vec3 q = RandomStanceAngles(rng);
    const Vec3 f(force(rng), force(rng), force(rng));
    const Vec3 tau = LegTorques(leg, q, f);
    for (int j = 0; j < 3; ++j) {
      const double h = 1e-6;
      const Vec3 dp = LegForward(leg, q + h * Vec3::Unit(j)) - LegForward(leg, q - h * Vec3::Unit(j));
      EXPECT_NEAR(tau(j) * 2.0 * h, -f.dot(dp), 1e-6 * (1.0 + tau.norm()) * 2.0 * h) << "joint " << j;
    }
  }
}

TEST(LegKinematics, TorqueJacobianMatchesCentralDifferences) {
  std::mt19937 rng(17);
  std::normal_distribution<double> force(0.0, 80.0);
  for (const LegGeometry& leg : Legs()) {
    for (int n = 0; n < 20; ++n) {
      const Vec3 q = RandomStanceAngles(rng);
      const Vec3 f(force(rng), force(rng), force(rng));
      const Eigen::MatrixXd fd = CentralDifference(3, 3, [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        return LegTorques(leg, q + Vec3(d), f);
      });
      EXPECT_LT(RelativeError(LegTorquesJacobian(leg, q, f), fd), 1e-7);
    }
  }
}

TEST(LegKinematics, WeightOnAStraightLegUnderTheHipNeedsNoFlexionTorque) {
  // The foot straight under the thigh joint and a vertical load: the load passes through the hip
  // flexion and knee axes, only the abduction joint holds the moment f_z * s d.
  const LegGeometry leg{0.05, 0.25, 0.25, 1.0};
  const Vec3 q(0.0, 0.3, -0.6);  // calf = -2 thigh: foot under the thigh joint
  const Vec3 tau = LegTorques(leg, q, Vec3(0.0, 0.0, 100.0));
  EXPECT_NEAR(tau(1), 0.0, 1e-12);
  EXPECT_NEAR(tau(0), -100.0 * leg.side * leg.hip_offset, 1e-12);
  // The bent knee carries the load: its motor pushes to straighten (q3 towards 0).
  EXPECT_GT(tau(2), 0.0);
}

TEST(LegKinematics, UnreachableFootIsReportedNotNaN) {
  const LegGeometry leg{0.05, 0.25, 0.25, -1.0};
  const Vec3 q0(0.1, 0.2, -0.3);
  Vec3 q = q0;
  EXPECT_EQ(LegInverse(leg, Vec3(0.0, -0.05, -0.6), &q), LegIkStatus::kTooFar);
  EXPECT_EQ(q, q0);
  EXPECT_EQ(LegInverse(leg, Vec3(0.0, 0.0, 0.0), &q), LegIkStatus::kTooClose);
  EXPECT_EQ(LegInverse(leg, Vec3(0.3, 0.01, 0.0), &q), LegIkStatus::kTooClose);
  EXPECT_EQ(LegInverse(leg, Vec3(std::nan(""), 0.0, -0.3), &q), LegIkStatus::kNonFinite);
  EXPECT_EQ(q, q0);
  const LegGeometry unequal{0.05, 0.3, 0.1, 1.0};
  EXPECT_EQ(LegInverse(unequal, Vec3(0.0, 0.05, -0.1), &q), LegIkStatus::kTooClose);  // inside |l1 - l2|
  EXPECT_STREQ(ToString(LegIkStatus::kTooFar), "too far");
}

}  // namespace
}  // namespace caravan
