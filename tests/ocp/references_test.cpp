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

// Reference stages of a two-robot beam team standing on a ramp (so that a moved foothold also moves
// in height), and the team state that moves exactly as the reference does.
struct CapturePointCase {
  TeamDescription team = testing::BeamTeam(2);
  Terrain terrain;
  OcpSettings settings;
  std::vector<StageReference> refs;
  CapturePointCase() {
    terrain.height = std::make_shared<RampTerrain>(1.6, 0.8, 0.0);
    settings.horizon = 3;
    refs.resize(4);
    for (auto& r : refs) {
      r.x.resize(3);
      r.foothold.resize(2);
    }
    ComputeReferences(team, terrain, settings, {{0.0, {0.3, 0.1, 0.2}}}, 0.0, PlanarPose{}, refs);
  }
};

// Raibert / capture point: the footholds move by gain sqrt(h / g) times the horizontal velocity
// error, in its direction, onto the terrain; nothing moves when the team tracks its reference.
TEST(References, CapturePointShiftMovesFootholdsAlongTheVelocityError) {
  CapturePointCase c;
  CapturePointSettings cp;
  cp.gain = 0.8;
  cp.max_shift = 1.0;
  const StageReference nominal = c.refs[1];
  TeamState x = nominal.x;  // on reference
  StageReference on_ref = nominal;
  ShiftFootholdsToCapturePoint(c.team, c.terrain, cp, x, on_ref);
  for (int i = 0; i < 2; ++i) {
    for (int f = 0; f < kNumFeet; ++f) EXPECT_EQ(on_ref.foothold[i][f], nominal.foothold[i][f]) << i << f;
  }
  // Robot 1 pushed: its feet step towards the push by the capture point offset; robot 2's stay.
  const Vec3 e(0.3, -0.4, 0.7);  // the vertical part plays no role
  x[1].v += e;
  StageReference pushed = nominal;
  ShiftFootholdsToCapturePoint(c.team, c.terrain, cp, x, pushed);
  const double h = c.team.robots[0].nominal_height;
  const Vec2 expected = cp.gain * std::sqrt(h / 9.81) * e.head<2>();
  for (int f = 0; f < kNumFeet; ++f) {
    const Vec3& p = pushed.foothold[0][f];
    EXPECT_LT((p.head<2>() - nominal.foothold[0][f].head<2>() - expected).norm(), 1e-12) << f;
    EXPECT_NEAR(p.z(), c.terrain.height->Height(p.x(), p.y()), 1e-12) << f;
    EXPECT_GT(std::abs(p.z() - nominal.foothold[0][f].z()), 1e-4) << "the ramp should change the height";
    EXPECT_EQ(pushed.foothold[1][f], nominal.foothold[1][f]) << f;
  }
  // The shift function agrees, and the cap holds the length at max_shift in the same direction.
  EXPECT_LT((CapturePointShift(c.team, cp, 1, x, nominal).head<2>() - expected).norm(), 1e-12);
  cp.max_shift = 0.5 * expected.norm();
  const Vec3 capped = CapturePointShift(c.team, cp, 1, x, nominal);
  EXPECT_NEAR(capped.norm(), cp.max_shift, 1e-12);
  EXPECT_LT((capped.head<2>() - 0.5 * expected).norm(), 1e-12);
  // Off (gain 0): nothing moves.
  cp.gain = 0.0;
  StageReference off = nominal;
  ShiftFootholdsToCapturePoint(c.team, c.terrain, cp, x, off);
  for (int f = 0; f < kNumFeet; ++f) EXPECT_EQ(off.foothold[0][f], nominal.foothold[0][f]);
}

// With payload_weight w the error is (1 - w) of the robot's own plus w of the payload's: a payload
// moving off its reference moves every robot's footholds, by w of the payload's offset.
TEST(References, CapturePointShiftBlendsInThePayloadVelocityError) {
  CapturePointCase c;
  CapturePointSettings cp;
  cp.gain = 1.0;
  cp.max_shift = 1.0;
  cp.payload_weight = 0.25;
  const StageReference& nominal = c.refs[2];
  TeamState x = nominal.x;
  const Vec3 e_payload(-0.2, 0.5, 0.0), e_robot2(0.4, 0.0, 0.0);
  x[0].v += e_payload;
  x[2].v += e_robot2;
  for (int i = 1; i <= 2; ++i) {
    const double s = std::sqrt(c.team.robots[static_cast<size_t>(i - 1)].nominal_height / 9.81);
    const Vec3 e = 0.25 * e_payload + 0.75 * (i == 2 ? e_robot2 : Vec3::Zero());
    EXPECT_LT((CapturePointShift(c.team, cp, i, x, nominal).head<2>() - s * e.head<2>()).norm(), 1e-12) << i;
  }
}

}  // namespace
}  // namespace caravan
