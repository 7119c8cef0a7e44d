// Failure checks fire on constructed states, on the right body, and only then.
#include "caravan/sim/failures.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>

namespace caravan {
namespace {

struct Scene {
  TeamDescription team;
  Terrain terrain;
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamContacts contacts;
  FailureThresholds thresholds;
  FailureReport report;

  Scene() {
    for (int i = 0; i < 2; ++i) {
      RobotDescription r;
      r.hip_B = {Vec3(0.2, 0.09, -0.04), Vec3(0.2, -0.09, -0.04), Vec3(-0.2, 0.09, -0.04), Vec3(-0.2, -0.09, -0.04)};
      team.robots.push_back(r);
      HandAttachment h;
      h.p_B0 = Vec3(i == 0 ? 1.2 : -1.2, 0.0, 0.0);
      team.payload.handles.push_back(h);
    }
    TeamInput u;
    NominalStandingState(team, Vec3(0.0, 0.0, 0.77), 0.0, x, u);
    feet.assign(2, ZeroVec3s());
    for (size_t i = 0; i < 2; ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) feet[i][f] = x[i + 1].p + u[i].r_W[f];
    }
    contacts.assign(2, ContactFlags{true, true, true, true});
  }
  const FailureReport& Check(double time = 1.5) {
    CheckFailures(team, terrain, thresholds, time, x, feet, contacts, report);
    return report;
  }
  bool Fired(FailureCheck c) { return Check().fired[static_cast<size_t>(c)]; }
  const FailureEvent& Event(FailureCheck c) const { return report.event[static_cast<size_t>(c)]; }
};

TEST(FailureChecks, NominalStandingStateIsHealthy) {
  Scene s;
  EXPECT_FALSE(s.Check().Any());
  EXPECT_EQ(s.report.FirstFatal(s.thresholds), nullptr);
}

TEST(FailureChecks, GripLostWhenTheHandleLeavesTheArmsReach) {
  Scene s;
  const RobotDescription& r = s.team.robots[1];
  const Vec3 handle = s.x[0].p + s.team.payload.handles[1].p_B0;
  const Vec3 away = (s.x[2].p + r.shoulder_B - handle).normalized();
  s.x[2].p = handle + (r.arm_reach + 0.005) * away - r.shoulder_B;  // within the 1 cm margin
  EXPECT_FALSE(s.Fired(FailureCheck::kGripLost));
  s.x[2].p += 0.01 * away;
  ASSERT_TRUE(s.Fired(FailureCheck::kGripLost));
  EXPECT_EQ(s.Event(FailureCheck::kGripLost).body, 2);
  EXPECT_NEAR(s.Event(FailureCheck::kGripLost).limit, r.arm_reach + 0.01, 1e-15);
  const std::string msg = Describe(s.Event(FailureCheck::kGripLost));
  EXPECT_NE(msg.find("grip_lost"), std::string::npos) << msg;
  EXPECT_NE(msg.find("robot2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("t = 1.500 s"), std::string::npos) << msg;
}

TEST(FailureChecks, LegOverextensionOnStanceFeetOnly) {
  Scene s;
  const RobotDescription& r = s.team.robots[0];
  s.feet[0][2] = s.x[1].p + r.hip_B[2] + Vec3(0.0, 0.0, -(r.leg_reach + 0.02));
  ASSERT_TRUE(s.Fired(FailureCheck::kLegOverextension));
  EXPECT_EQ(s.Event(FailureCheck::kLegOverextension).body, 1);
  EXPECT_EQ(s.Event(FailureCheck::kLegOverextension).foot, 2);
  EXPECT_NE(Describe(s.Event(FailureCheck::kLegOverextension)).find("robot1.LH"), std::string::npos);
  s.contacts[0][2] = false;  // the same foot in swing is not a failure
  EXPECT_FALSE(s.Fired(FailureCheck::kLegOverextension));
}

TEST(FailureChecks, StanceFootInADitch) {
  Scene s;
  const Vec3 foot = s.feet[1][0];
  s.terrain.ditches.push_back(Ditch{1.0, 0.0, -(foot.x() + 0.05), 0.2});  // x in [foot - 0.05, foot + 0.15]
  ASSERT_TRUE(s.Fired(FailureCheck::kFootInDitch));
  EXPECT_EQ(s.Event(FailureCheck::kFootInDitch).body, 2);
  EXPECT_EQ(s.Event(FailureCheck::kFootInDitch).foot, 0);
  EXPECT_EQ(s.Event(FailureCheck::kFootInDitch).detail, 0);
  s.contacts[1][0] = false;  // the front feet in swing: not a failure
  s.contacts[1][1] = false;
  EXPECT_FALSE(s.Fired(FailureCheck::kFootInDitch));
}

TEST(FailureChecks, StanceFootOutsideEveryAllowedRegion) {
  Scene s;
  ConvexRegion everywhere_but_robot1_front;
  // x <= 0.9: robot 1's front feet (x ~ 1.2) are outside.
  everywhere_but_robot1_front.faces.push_back(HalfSpace{Vec3::UnitX(), -0.9});
  s.terrain.allowed_regions.push_back(everywhere_but_robot1_front);
  ASSERT_TRUE(s.Fired(FailureCheck::kFootOutsideRegions));
  EXPECT_EQ(s.Event(FailureCheck::kFootOutsideRegions).body, 1);
  ConvexRegion front;
  front.faces.push_back(HalfSpace{-Vec3::UnitX(), 0.9});  // x >= 0.9
  s.terrain.allowed_regions.push_back(front);
  EXPECT_FALSE(s.Fired(FailureCheck::kFootOutsideRegions));
}

TEST(FailureChecks, FallenWhenTooLowOrTiltedTooFar) {
  Scene s;
  const double h = s.team.robots[0].nominal_height;
  s.x[1].p.z() = 0.45 * h;
  ASSERT_TRUE(s.Fired(FailureCheck::kFallen));
  EXPECT_EQ(s.Event(FailureCheck::kFallen).body, 1);
  EXPECT_EQ(s.Event(FailureCheck::kFallen).detail, 0);
  s.x[1].p.z() = 0.55 * h;
  EXPECT_FALSE(s.Fired(FailureCheck::kFallen));
  s.x[1].p.z() = h;
  s.x[1].q = Quat(Eigen::AngleAxisd(50.0 * M_PI / 180.0, Vec3::UnitX()));
  EXPECT_FALSE(s.Fired(FailureCheck::kFallen));
  s.x[1].q = Quat(Eigen::AngleAxisd(65.0 * M_PI / 180.0, Vec3(1.0, 1.0, 0.0).normalized()));
  ASSERT_TRUE(s.Fired(FailureCheck::kFallen));
  EXPECT_EQ(s.Event(FailureCheck::kFallen).detail, 1);
  EXPECT_NEAR(s.Event(FailureCheck::kFallen).value, 65.0 * M_PI / 180.0, 1e-9);
  // Height is measured over the terrain under the CoM.
  Scene ramp;
  ramp.terrain.height = std::make_shared<FlatTerrain>(0.3);
  EXPECT_TRUE(ramp.Fired(FailureCheck::kFallen));
}

TEST(FailureChecks, NonFiniteState) {
  Scene s;
  s.x[2].w.y() = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(s.Fired(FailureCheck::kNonFinite));
  EXPECT_EQ(s.Event(FailureCheck::kNonFinite).body, 2);
  Scene p;
  p.x[0].p.x() = std::numeric_limits<double>::infinity();
  ASSERT_TRUE(p.Fired(FailureCheck::kNonFinite));
  EXPECT_EQ(p.Event(FailureCheck::kNonFinite).body, 0);
  EXPECT_FALSE(p.report.fired[static_cast<size_t>(FailureCheck::kGripLost)]);  // no grip verdict on NaN
}

TEST(FailureChecks, OnlyChecksMarkedFatalEndARun) {
  Scene s;
  for (auto& body : s.x) body.p.z() -= 0.7 * s.team.robots[0].nominal_height;  // grip and legs intact
  s.Check();
  EXPECT_FALSE(s.report.fired[static_cast<size_t>(FailureCheck::kGripLost)]);
  ASSERT_NE(s.report.FirstFatal(s.thresholds), nullptr);
  EXPECT_EQ(s.report.FirstFatal(s.thresholds)->check, FailureCheck::kFallen);
  s.thresholds.fatal[static_cast<size_t>(FailureCheck::kFallen)] = false;
  EXPECT_EQ(s.report.FirstFatal(s.thresholds), nullptr);
}

// The budgets are fractions of the team's weight over the window; value and limit come out in N s,
// and the message gives both and the mean force over the window in N.
TEST(FailureChecks, CutBudgetsFireAboveTheirFractionOfTheTeamWeightOverTheWindow) {
  Scene s;
  const double weight = TeamWeight(s.team);
  EXPECT_NEAR(weight, (16.0 + 2 * 25.2) * 9.81, 1e-9);
  s.thresholds.budget_window = 0.1;
  s.thresholds.friction_cutoff_budget = 0.05;
  s.thresholds.swing_force_budget = 0.2;
  const double friction_limit = 0.05 * weight * 0.1, swing_limit = 0.2 * weight * 0.1;  // [N s]
  s.Check();
  CheckBudgets(s.thresholds, weight, 1.5, 0.99 * friction_limit, 0.99 * swing_limit, s.report);
  EXPECT_FALSE(s.report.Any());  // a sensible plan: some cut, within the budgets
  s.Check();
  CheckBudgets(s.thresholds, weight, 1.5, 1.01 * friction_limit, 0.99 * swing_limit, s.report);
  ASSERT_TRUE(s.report.fired[static_cast<size_t>(FailureCheck::kFrictionCutoff)]);
  EXPECT_FALSE(s.report.fired[static_cast<size_t>(FailureCheck::kSwingForceDropped)]);
  const FailureEvent& f = s.Event(FailureCheck::kFrictionCutoff);
  EXPECT_EQ(f.body, -1);
  EXPECT_DOUBLE_EQ(f.value, 1.01 * friction_limit);
  EXPECT_DOUBLE_EQ(f.limit, friction_limit);
  EXPECT_DOUBLE_EQ(f.window, 0.1);
  ASSERT_EQ(s.report.FirstFatal(s.thresholds), &f);
  const std::string msg = Describe(f);
  char expected[256];
  std::snprintf(expected, sizeof expected, "friction_cutoff: team friction cut-off removed %.3f N s (mean %.1f N) "
                "over the 0.100 s window, beyond the budget %.3f N s (mean %.1f N) at t = 1.500 s",
                f.value, f.value / 0.1, f.limit, f.limit / 0.1);
  EXPECT_EQ(msg, expected);
  s.Check();
  CheckBudgets(s.thresholds, weight, 2.0, 0.0, 1.5 * swing_limit, s.report);
  ASSERT_TRUE(s.report.fired[static_cast<size_t>(FailureCheck::kSwingForceDropped)]);
  const FailureEvent& w = s.Event(FailureCheck::kSwingForceDropped);
  EXPECT_DOUBLE_EQ(w.value, 1.5 * swing_limit);
  EXPECT_DOUBLE_EQ(w.limit, swing_limit);
  EXPECT_NE(Describe(w).find("swing_force_dropped: team planned force on swing feet dropped"), std::string::npos)
      << Describe(w);
  // Counted only when not fatal; a NaN measure fires rather than passing silently.
  s.thresholds.fatal[static_cast<size_t>(FailureCheck::kSwingForceDropped)] = false;
  EXPECT_EQ(s.report.FirstFatal(s.thresholds), nullptr);
  s.Check();
  CheckBudgets(s.thresholds, weight, 2.0, std::numeric_limits<double>::quiet_NaN(), 0.0, s.report);
  EXPECT_TRUE(s.report.fired[static_cast<size_t>(FailureCheck::kFrictionCutoff)]);
}

TEST(FailureChecks, RejectsBadBudgets) {
  FailureThresholds th;
  EXPECT_EQ(th.Validate(), "");
  th.budget_window = 0.0;
  EXPECT_NE(th.Validate().find("failures.budget_window"), std::string::npos);
  th = FailureThresholds{};
  th.friction_cutoff_budget = -0.1;
  EXPECT_NE(th.Validate().find("failures.friction_cutoff_budget"), std::string::npos);
  th = FailureThresholds{};
  th.swing_force_budget = std::numeric_limits<double>::infinity();
  EXPECT_NE(th.Validate().find("failures.swing_force_budget"), std::string::npos);
}

TEST(FailureChecks, NamesRoundTrip) {
  for (int c = 0; c < kNumFailureChecks; ++c) {
    const auto check = static_cast<FailureCheck>(c);
    EXPECT_EQ(FailureCheckFromString(ToString(check)), check);
  }
  EXPECT_FALSE(FailureCheckFromString("grip").has_value());
  EXPECT_EQ(BodyName(0), "payload");
  EXPECT_EQ(BodyName(3), "robot3");
  EXPECT_EQ(BodyName(-1), "team");
  EXPECT_EQ(FailureCheckFromString("friction_cutoff"), FailureCheck::kFrictionCutoff);
  EXPECT_EQ(FailureCheckFromString("swing_force_dropped"), FailureCheck::kSwingForceDropped);
}

}  // namespace
}  // namespace caravan
