#include "caravan/ocp/references.hpp"

#include <gtest/gtest.h>

#include <random>

#include "testing/fixtures.hpp"
#include "testing/random_team.hpp"

namespace caravan {
namespace {

// (14): every robot's reference keeps its hand on its handle with the default offset, and its
// velocities are those of a point rigidly attached to the payload: compare with finite differences
// of the reference pose along the payload's motion.
TEST(References, RobotReferenceMovesRigidlyWithThePayload) {
  std::mt19937 rng(17);
  TeamDescription team = testing::MakeTeam(3, rng);
  for (auto& r : team.robots) r.hand_offset_B = Vec3(0.2, 0.03, 0.35);
  BodyState x0 = testing::RandomBody(rng);
  const double h = 1e-6;
  BodyState x0_next = x0;
  x0_next.p += h * x0.v;
  x0_next.q = x0.q * QuatExp(h * x0.w);
  for (int i = 1; i <= 3; ++i) {
    const BodyState xi = RobotReference(team, i, x0);
    const BodyState xn = RobotReference(team, i, x0_next);
    const Vec3 hand = xi.p + xi.q * team.robots[static_cast<size_t>(i - 1)].hand_offset_B;
    EXPECT_LT((hand - (x0.p + x0.q * team.payload.handles[static_cast<size_t>(i - 1)].p_B0)).norm(), 1e-12);  // (14a)
    EXPECT_LT(((xn.p - xi.p) / h - xi.v).norm(), 1e-5);                                      // (14b)
    EXPECT_LT((BoxMinus(xn.q, xi.q) / h - xi.w).norm(), 1e-5);                              // (14c)
  }
}

TEST(References, CommandIsIntegratedAlongAnArc) {
  const VelocityCommand c{0.5, 0.0, 0.5};
  PlanarPose pose;
  for (int k = 0; k < 100; ++k) pose = IntegrateCommand(pose, c, 0.04 * M_PI);  // a full turn: 4 pi s
  // A circle of radius vx / yaw_rate = 1 m: back at the start with heading 2 pi.
  EXPECT_LT(pose.xy.norm(), 1e-9);
  EXPECT_NEAR(pose.yaw, 2.0 * M_PI, 1e-12);
}

TEST(References, PayloadFollowsTheRampAndStaysAtStandingHeight) {
  const TeamDescription team = testing::BeamTeam(2);
  Terrain terrain;
  terrain.height = std::make_shared<RampTerrain>(1.6, 0.8, 0.0);
  PlanarPose pose;  // payload centred on the ramp's centre
  const BodyState b = PayloadPoseOnTerrain(team, terrain, pose);
  // The beam's pitch follows the chord between the two robots' ground points.
  for (int i = 1; i <= 2; ++i) {
    const BodyState xi = RobotReference(team, i, b);
    const double ground = terrain.height->Height(xi.p.x(), xi.p.y());
    EXPECT_NEAR(xi.p.z() - ground, team.robots[0].nominal_height, 0.12) << i;
  }
  // The beam's pitch is the chord slope between the ground points of the two robots' references
  // (of the tilted pose, to the second pass's tolerance).
  const Vec3 axis = b.q * Vec3::UnitX();
  const Vec3 back = RobotReference(team, 1, b).p, front = RobotReference(team, 2, b).p;
  const double chord = (terrain.height->Height(front.x(), 0) - terrain.height->Height(back.x(), 0)) /
                       (front.x() - back.x());
  EXPECT_NEAR(axis.z() / axis.head<2>().norm(), chord, 0.02);
}

}  // namespace
}  // namespace caravan
