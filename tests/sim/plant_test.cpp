// The plant without a controller: free fall at the fine step, stance feet that stay put, landings
// at the planned foothold (or the recorded fallback), the exact friction cone, disturbances that
// change momentum by force times duration, the swing spline, and an allocation-free step.
#include "caravan/sim/plant.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "caravan/sim/failures.hpp"

#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

TeamDescription TwoRobotTeam() {
  TeamDescription team;
  for (int i = 0; i < 2; ++i) {
    RobotDescription r;
    r.hip_B = {Vec3(0.2, 0.09, -0.04), Vec3(0.2, -0.09, -0.04), Vec3(-0.2, 0.09, -0.04), Vec3(-0.2, -0.09, -0.04)};
    r.nominal_height = 0.42;
    team.robots.push_back(r);
    HandAttachment h;
    h.p_B0 = Vec3(i == 0 ? 1.2 : -1.2, 0.0, 0.0);
    team.payload.handles.push_back(h);
  }
  return team;
}

// Payload at 0.77 m, robots standing at their nominal height with the feet under the hips.
void Standing(const TeamDescription& team, TeamState& x, std::vector<std::array<Vec3, kNumFeet>>& feet, TeamInput& u) {
  NominalStandingState(team, Vec3(0.0, 0.0, 0.77), 0.0, x, u);
  feet.assign(static_cast<size_t>(team.num_robots()), ZeroVec3s());
  for (int i = 0; i < team.num_robots(); ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      feet[static_cast<size_t>(i)][static_cast<size_t>(f)] =
          x[static_cast<size_t>(i + 1)].p + u[static_cast<size_t>(i)].r_W[static_cast<size_t>(f)];
    }
  }
}

TeamInput ZeroInput(int num_robots) { return TeamInput(static_cast<size_t>(num_robots), RobotInput{}); }

TEST(Plant, BodiesWithoutContactForcesFallFreelyAtTheFineStep) {
  const TeamDescription team = TwoRobotTeam();
  // Robot 1 pronks and starts in its flight phase (its planned foot forces must be ignored);
  // robot 2 stands but gets no force; the payload gets no hand force.
  const Gait pronk = Gait::Pronk(0.4, 0.5);
  PlantSettings settings;
  settings.rate = 1000.0;
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(pronk, 0.5), GaitSchedule(Gait::Stand())}, settings);
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u_nominal;
  Standing(team, x, feet, u_nominal);
  plant.Reset(x, feet);
  TeamInput u = ZeroInput(2);
  for (int f = 0; f < kNumFeet; ++f) u[0].f_W[static_cast<size_t>(f)] = Vec3(5.0, 0.0, 300.0);
  const int n = 150;  // inside the 0.2 s flight phase
  for (int k = 0; k < n; ++k) {
    ASSERT_FALSE(plant.contacts()[0][0]) << "robot 1 should be in flight at step " << k;
    plant.Step(u);
  }
  const double h = 1e-3, g = 9.81;
  const double dz = -g * h * h * n * (n + 1) / 2.0;  // semi-implicit Euler: v first, then p
  for (int b = 0; b <= 2; ++b) {
    const BodyState& xb = plant.state()[static_cast<size_t>(b)];
    EXPECT_NEAR(xb.v.z(), -g * h * n, 1e-12) << "body " << b;
    EXPECT_NEAR(xb.p.z(), x[static_cast<size_t>(b)].p.z() + dz, 1e-12) << "body " << b;
    EXPECT_NEAR((xb.p.head<2>() - x[static_cast<size_t>(b)].p.head<2>()).norm(), 0.0, 1e-12) << "body " << b;
    EXPECT_NEAR(xb.w.norm(), 0.0, 1e-12);
  }
  EXPECT_NEAR(plant.time(), n * h, 1e-12);
  EXPECT_GT(plant.swing_force_impulse(), 0.0);  // the ignored planned forces are accounted for
}

TEST(Plant, StanceFeetDoNotMoveWhileInStance) {
  const TeamDescription team = TwoRobotTeam();
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(Gait::Trot(0.5, 0.6)), GaitSchedule(Gait::Trot(0.5, 0.6), 0.25)});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  // Forces that push the bodies around a little so that feet and bodies would drift if they could.
  for (auto& ui : u) ui.f_W[0] += Vec3(3.0, -2.0, 10.0);
  auto last = plant.feet_W();
  auto was_stance = plant.contacts();
  int stance_steps_checked = 0, swings_seen = 0;
  for (int k = 0; k < 1500; ++k) {
    plant.Step(u);
    for (int i = 0; i < 2; ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        const auto i_ = static_cast<size_t>(i), f_ = static_cast<size_t>(f);
        if (was_stance[i_][f_] && plant.contacts()[i_][f_]) {
          EXPECT_EQ(plant.feet_W()[i_][f_], last[i_][f_]) << "robot " << i + 1 << " foot " << f << " step " << k;
          ++stance_steps_checked;
        }
        if (!plant.contacts()[i_][f_]) {
          ++swings_seen;
          EXPECT_GE(plant.feet_W()[i_][f_].z(), -1e-12);  // a swing foot stays above the ground
        }
      }
    }
    last = plant.feet_W();
    was_stance = plant.contacts();
  }
  EXPECT_GT(stance_steps_checked, 1000);
  EXPECT_GT(swings_seen, 100);
}

TEST(Plant, LandsAtThePlannedFootholdOrRecordsTheFallback) {
  const TeamDescription team = TwoRobotTeam();
  const Gait trot = Gait::Trot(0.5, 0.6);
  Terrain terrain;
  terrain.height = std::make_shared<RampTerrain>(1.0, 0.3, 5.0);  // not flat: landings snap to it
  GaitSchedule gait(trot);
  SrbdPlant plant(team, terrain, {gait, gait});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  const TeamInput zero = ZeroInput(2);
  // Find a foot of robot 1 that will touch down, and plan its landing.
  const int foot = 1;  // RF: offset 0.5 in a trot, so it swings first
  const double t_td = gait.NextTouchdown(foot, gait.NextLiftoff(foot, 0.0));
  const Vec3 target(1.3, -0.2, 0.5);
  plant.SetTouchdownTarget(1, foot, target, t_td + 0.01);  // on the MPC grid, a little later
  while (plant.time() < t_td - 1e-9) plant.Step(zero);
  ASSERT_TRUE(plant.contacts()[0][foot]);
  const Vec3 landed = plant.feet_W()[0][foot];
  EXPECT_DOUBLE_EQ(landed.x(), target.x());
  EXPECT_DOUBLE_EQ(landed.y(), target.y());
  EXPECT_DOUBLE_EQ(landed.z(), terrain.height->Height(target.x(), target.y()));
  EXPECT_FALSE(plant.feet()[0][foot].last_landing_fallback);
  // Robot 2's RF had no target: it landed at its hip projected onto the terrain, and that was recorded.
  ASSERT_TRUE(plant.contacts()[1][foot]);
  EXPECT_TRUE(plant.feet()[1][foot].last_landing_fallback);
  EXPECT_GE(plant.fallback_landings(), 1);
  const BodyState& r2 = plant.state()[2];
  const Vec3 hip = r2.p + r2.q * team.robots[1].hip_B[foot];
  EXPECT_NEAR(plant.feet_W()[1][foot].x(), hip.x(), 1e-12);
  EXPECT_NEAR(plant.feet_W()[1][foot].z(), terrain.height->Height(hip.x(), hip.y()), 1e-12);
}

TEST(Plant, TargetForADifferentTouchdownIsNotUsed) {
  const TeamDescription team = TwoRobotTeam();
  const GaitSchedule gait(Gait::Trot(0.5, 0.6));
  SrbdPlant plant(team, Terrain{}, {gait, gait});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  const int foot = 1;
  const double t_td = gait.NextTouchdown(foot, gait.NextLiftoff(foot, 0.0));
  plant.SetTouchdownTarget(1, foot, Vec3(3.0, 3.0, 0.0), t_td + 0.5);  // meant for a later touchdown
  while (plant.time() < t_td - 1e-9) plant.Step(ZeroInput(2));
  EXPECT_TRUE(plant.feet()[0][foot].last_landing_fallback);
  EXPECT_GT((plant.feet_W()[0][foot] - Vec3(3.0, 3.0, 0.0)).norm(), 1.0);
  EXPECT_EQ(plant.fallback_landings(), 4);  // RF and LH of both robots landed without a target
}

TEST(FrictionCone, ProjectionKeepsForcesInsideTheConeAndIsTheNearestPoint) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int changed = 0, unchanged = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Vec3 n = Vec3(0.3 * n01(rng), 0.3 * n01(rng), 1.0).normalized();
    const double mu = 0.2 + u01(rng);
    const Vec3 f = 100.0 * Vec3(n01(rng), n01(rng), n01(rng));
    const Vec3 p = ProjectOntoFrictionCone(f, n, mu);
    const double pn = p.dot(n);
    EXPECT_LE((p - pn * n).norm(), mu * pn + 1e-9);
    EXPECT_GE(pn, -1e-12);
    // Idempotent, and unchanged inside.
    EXPECT_LT((ProjectOntoFrictionCone(p, n, mu) - p).norm(), 1e-9);
    const double fn = f.dot(n);
    if ((f - fn * n).norm() <= mu * fn) {
      EXPECT_EQ(p, f);
      ++unchanged;
    } else {
      ++changed;
    }
    // Nearest: no sampled point of the cone is closer to f.
    for (int s = 0; s < 20; ++s) {
      const Vec3 t = Vec3(n01(rng), n01(rng), n01(rng));
      const Vec3 tangent = (t - t.dot(n) * n).normalized();
      const double c_n = 200.0 * u01(rng);
      const Vec3 c = c_n * n + mu * c_n * u01(rng) * tangent;
      EXPECT_LE((f - p).norm(), (f - c).norm() + 1e-9);
    }
  }
  EXPECT_GT(changed, 100);
  EXPECT_GT(unchanged, 100);
}

TEST(Plant, ReportsTheForceTheConeCutOff) {
  const TeamDescription team = TwoRobotTeam();
  PlantSettings settings;
  settings.mu = 0.5;
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(Gait::Stand()), GaitSchedule(Gait::Stand())}, settings);
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  TeamInput planned = u;
  planned[0].f_W[0] = Vec3(100.0, 0.0, 100.0);  // |f_t| = 100 > 0.5 * 100
  const Vec3 expected = ProjectOntoFrictionCone(planned[0].f_W[0], Vec3::UnitZ(), 0.5);
  EXPECT_NEAR(expected.z(), (100.0 + 0.5 * 100.0) / 1.25, 1e-12);
  const int n = 20;
  for (int k = 0; k < n; ++k) {
    plant.ApplyInputs(planned);
    EXPECT_EQ(plant.applied()[0].f_W[0], expected);
    EXPECT_EQ(plant.applied()[1].f_W[0], planned[1].f_W[0]);  // inside: untouched
    plant.Advance();
  }
  EXPECT_NEAR(plant.friction_removed_impulse(), n * 1e-3 * (planned[0].f_W[0] - expected).norm(), 1e-12);
  EXPECT_EQ(plant.friction_clipped_steps(), n);
}

TEST(Plant, DisturbanceChangesMomentumByForceTimesDuration) {
  const TeamDescription team = TwoRobotTeam();
  const Vec3 force(10.0, -20.0, 30.0), push(0.0, 164.0, 0.0);
  std::vector<Disturbance> disturbances = {{0, 0.1, 0.25, force, Vec3::Zero()},
                                           {1, 0.2, 0.2, push, Vec3::Zero()}};
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(), GaitSchedule()}, PlantSettings{}, disturbances);
  EXPECT_TRUE(plant.HasDisturbance(0));
  EXPECT_TRUE(plant.HasDisturbance(1));
  EXPECT_FALSE(plant.HasDisturbance(2));
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  const TeamInput zero = ZeroInput(2);  // no ground or hand forces: gravity and the pushes only
  const double T = 0.5;
  int active_steps = 0;
  while (plant.time() < T - 1e-9) {
    plant.ApplyInputs(zero);
    if (plant.disturbance_force_W()[1].norm() > 0.0) ++active_steps;
    plant.Advance();
  }
  EXPECT_EQ(active_steps, 200);
  const Vec3 g = team.gravity;
  const Vec3 dP0 = team.payload.mass * plant.state()[0].v;
  const Vec3 dP1 = team.robots[0].mass * plant.state()[1].v;
  const Vec3 dP2 = team.robots[1].mass * plant.state()[2].v;
  EXPECT_LT((dP0 - (force * 0.25 + team.payload.mass * g * T)).norm(), 1e-9);
  EXPECT_LT((dP1 - (push * 0.2 + team.robots[0].mass * g * T)).norm(), 1e-9);
  EXPECT_LT((dP2 - team.robots[1].mass * g * T).norm(), 1e-9);
}

TEST(Plant, TorqueDisturbanceChangesAngularMomentum) {
  TeamDescription team = TwoRobotTeam();
  team.payload.inertia = Vec3(2.0, 2.0, 2.0).asDiagonal();  // isotropic: no gyroscopic term
  const Vec3 torque(0.0, 0.0, 4.0);
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(), GaitSchedule()}, PlantSettings{},
              {Disturbance{0, 0.0, 0.3, Vec3::Zero(), torque}});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  while (plant.time() < 0.5 - 1e-9) plant.Step(ZeroInput(2));
  const BodyState& p = plant.state()[0];
  const Vec3 L_W = p.q * (team.payload.inertia * p.w);
  EXPECT_LT((L_W - torque * 0.3).norm(), 1e-9);
}

TEST(SwingSpline, StartsAndEndsAtItsPointsWithTheClearanceAtTheApex) {
  const Vec3 a(0.0, 0.0, 0.1), b(0.3, 0.1, 0.0);
  EXPECT_EQ(SwingFootPosition(a, b, 0.0, 0.08), a);
  EXPECT_LT((SwingFootPosition(a, b, 1.0, 0.08) - b).norm(), 1e-15);
  EXPECT_NEAR(SwingFootPosition(a, b, 0.5, 0.08).z(), 0.18, 1e-15);
  EXPECT_LT((SwingFootPosition(a, b, 0.5, 0.08).head<2>() - 0.5 * (a + b).head<2>()).norm(), 1e-15);
  double prev_x = -1.0;
  for (int k = 0; k <= 100; ++k) {
    const Vec3 p = SwingFootPosition(a, b, k / 100.0, 0.08);
    EXPECT_GE(p.z(), 0.0);
    EXPECT_GE(p.x(), prev_x);  // monotone along the step
    prev_x = p.x();
  }
}

// The budgeted measure is the impulse over the last budget_window only: a plan that pulls on the
// ground has all of its stance force cut, window after window, and the window empties once the plan
// is sensible again.
TEST(Plant, FrictionCutWindowHoldsTheLastWindowsImpulseOfAPlanThatPullsOnTheGround) {
  const TeamDescription team = TwoRobotTeam();
  PlantSettings settings;
  settings.budget_window = 0.05;  // 50 steps at 1 kHz
  SrbdPlant plant(team, Terrain{}, {GaitSchedule(Gait::Stand()), GaitSchedule(Gait::Stand())}, settings);
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput good;
  Standing(team, x, feet, good);
  plant.Reset(x, feet);
  TeamInput pulling = good;
  for (auto& f : pulling[1].f_W) f = Vec3(0.0, 0.0, -40.0);  // robot 2 pulls on the ground: polar cone, all cut
  const double h = plant.dt();
  const double per_step = 4 * 40.0 * h;  // [N s]
  for (int k = 0; k < 30; ++k) plant.Step(good);
  EXPECT_EQ(plant.friction_removed_window(), 0.0);
  for (int k = 1; k <= 80; ++k) {
    plant.Step(pulling);
    EXPECT_NEAR(plant.friction_removed_window(), std::min(k, 50) * per_step, 1e-9) << "step " << k;
  }
  EXPECT_NEAR(plant.friction_removed_window_peak(), 50 * per_step, 1e-9);
  EXPECT_NEAR(plant.friction_removed_window_peak_time(), (30 + 50) * h, 1e-12);  // first full window
  for (int k = 1; k <= 50; ++k) plant.Step(good);
  EXPECT_NEAR(plant.friction_removed_window(), 0.0, 1e-12);
  EXPECT_NEAR(plant.friction_removed_impulse(), 80 * per_step, 1e-9);  // the run total keeps it all
  EXPECT_NEAR(plant.friction_removed_window_peak(), 50 * per_step, 1e-9);
  EXPECT_DOUBLE_EQ(plant.swing_force_window_peak(), 0.0);
  // Through the check: 8 N s over 0.05 s is 160 N, 19 % of this team's 852 N weight.
  FailureThresholds th;
  th.budget_window = settings.budget_window;
  FailureReport report;
  report.fired.fill(false);
  const double weight = TeamWeight(team);
  CheckBudgets(th, weight, plant.time(), plant.friction_removed_window_peak(), 0.0, report);
  ASSERT_TRUE(report.fired[static_cast<size_t>(FailureCheck::kFrictionCutoff)]);
  const FailureEvent& e = report.event[static_cast<size_t>(FailureCheck::kFrictionCutoff)];
  EXPECT_NEAR(e.value, 50 * per_step, 1e-9);
  EXPECT_NEAR(e.limit, th.friction_cutoff_budget * weight * th.budget_window, 1e-12);
  EXPECT_FALSE(report.fired[static_cast<size_t>(FailureCheck::kSwingForceDropped)]);
}

// A plan that leans on a swinging foot: its force is dropped and counted in the swing window; the
// same plan with nothing on swing feet drops nothing.
TEST(Plant, SwingForceWindowCountsOnlyForceOnFeetInSwing) {
  const TeamDescription team = TwoRobotTeam();
  const GaitSchedule trot(Gait::Trot(0.5, 0.6));
  SrbdPlant plant(team, Terrain{}, {trot, trot});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  double expected_total = 0.0;
  for (int k = 0; k < 600; ++k) {
    TeamInput plan = u;
    for (size_t i = 0; i < 2; ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) {
        if (!plant.contacts()[i][f]) plan[i].f_W[f].setZero();  // a sensible plan
      }
    }
    plant.Step(plan);
    EXPECT_EQ(plant.swing_force_window(), 0.0);
  }
  EXPECT_EQ(plant.swing_force_window_peak(), 0.0);
  // Now lean on every foot whatever the gait says: over any full window 40 % of the time each foot
  // is in swing (duty 0.6), so the window holds about 0.4 * 8 feet * |f| * window.
  TeamInput leaning = u;
  for (auto& ui : leaning) ui.f_W.fill(Vec3(0.0, 0.0, 100.0));
  for (int k = 0; k < 500; ++k) {
    for (size_t i = 0; i < 2; ++i) {
      for (size_t f = 0; f < kNumFeet; ++f) expected_total += plant.contacts()[i][f] ? 0.0 : 100.0 * plant.dt();
    }
    plant.Step(leaning);
  }
  EXPECT_NEAR(plant.swing_force_impulse(), expected_total, 1e-9);
  EXPECT_GT(plant.swing_force_window_peak(), 0.3 * 8 * 100.0 * 0.1);
  EXPECT_LE(plant.swing_force_window_peak(), 8 * 100.0 * 0.1 + 1e-9);
  FailureThresholds th;
  FailureReport report;
  report.fired.fill(false);
  CheckBudgets(th, TeamWeight(team), plant.time(), 0.0, plant.swing_force_window(), report);
  EXPECT_TRUE(report.fired[static_cast<size_t>(FailureCheck::kSwingForceDropped)]);
  EXPECT_EQ(report.event[static_cast<size_t>(FailureCheck::kSwingForceDropped)].body, -1);  // the team
}

// Re-aimed mid-swing: the foot continues from where it is, at the speed it has, and lands on the
// last target; it never jumps to the new spline.
TEST(SwingTrajectory, ReaimKeepsPositionAndVelocityAndLandsOnTheTarget) {
  SwingTrajectory s;
  const Vec3 a(0.0, 0.0, 0.0), b(0.3, 0.1, 0.0), c(-0.2, 0.4, 0.1);
  s.Start(a, 1.0, b, 1.2, 0.08);
  EXPECT_EQ(s.Position(1.0), a);
  EXPECT_LT(s.Velocity(1.0).norm(), 1e-12);
  EXPECT_LT((s.Position(1.1) - SwingFootPosition(a, b, 0.5, 0.08)).norm(), 1e-15);  // the plain spline
  // Velocity is the derivative of Position (central differences).
  for (double t : {1.03, 1.1, 1.17}) {
    const Vec3 fd = (s.Position(t + 1e-6) - s.Position(t - 1e-6)) / 2e-6;
    EXPECT_LT((s.Velocity(t) - fd).norm(), 1e-6) << t;
  }
  const Vec3 p = s.Position(1.08), v = s.Velocity(1.08);
  s.Reaim(1.08, c, 1.25);
  EXPECT_LT((s.Position(1.08) - p).norm(), 1e-15);
  EXPECT_LT((s.Velocity(1.08) - v).norm(), 1e-12);
  for (double t : {1.09, 1.15, 1.22}) {
    const Vec3 fd = (s.Position(t + 1e-6) - s.Position(t - 1e-6)) / 2e-6;
    EXPECT_LT((s.Velocity(t) - fd).norm(), 1e-6) << t;
  }
  EXPECT_LT((s.Position(1.25) - c).norm(), 1e-12);
  EXPECT_LT(s.Velocity(1.25).norm(), 1e-12);
  EXPECT_LT((s.Position(1.5) - c).norm(), 1e-12);  // late: stays on the target
}

// The plant's swing foot, re-aimed several times by 30 cm mid-swing (as a new plan can), moves less
// per step than v_max h, v_max bounding the speed of any of the splines involved: the nominal spline's
// horizontal speed is at most 1.5 D / T_s and its vertical 3 (clearance + dz) / T_s (SmoothStep's
// slope is at most 1.5), and a re-aim's offset, at most the distance D between two targets (and the
// nominal's velocity), decays over the remaining time T_r at most at 1.5 D / T_r + 1.5 D / T_s.
// Twice their sum leaves room for the offsets of earlier re-aims. The old plant jumped by
// SmoothStep(progress) times the change of target in one step.
TEST(Plant, SwingFootMovesContinuouslyWhenItsTargetIsReaimedMidSwing) {
  const TeamDescription team = TwoRobotTeam();
  const GaitSchedule trot(Gait::Trot(0.5, 0.6));
  PlantSettings settings;
  SrbdPlant plant(team, Terrain{}, {trot, trot}, settings);
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  const int foot = 1;  // RF swings first
  const double t_lo = trot.NextLiftoff(foot, 0.0);
  const double t_td = trot.NextTouchdown(foot, t_lo);
  const double T_s = t_td - t_lo;
  const Vec3 start = plant.feet_W()[0][foot];
  const std::array<Vec3, 4> targets = {start + Vec3(0.15, 0.0, 0.0), start + Vec3(-0.15, 0.0, 0.0),
                                       start + Vec3(0.05, 0.28, 0.0), start + Vec3(0.15, -0.1, 0.0)};
  const std::array<double, 4> at_progress = {0.0, 0.3, 0.5, 0.65};
  double D = 0.0;
  for (const Vec3& p : targets) {
    D = std::max(D, (p - start).norm());
    for (const Vec3& q : targets) D = std::max(D, (p - q).norm());
  }
  const double T_r = (1.0 - at_progress.back()) * T_s;  // the shortest remaining time at a re-aim
  const double clearance = settings.swing_clearance;
  const double v_max = 2.0 * (1.5 * D / T_s + 3.0 * clearance / T_s + 1.5 * D / T_r + 1.5 * D / T_s);
  const double h = plant.dt();
  while (plant.time() < t_lo - 1e-9) plant.Step(u);
  ASSERT_FALSE(plant.contacts()[0][foot]);
  size_t next = 0;
  Vec3 last = plant.feet_W()[0][foot];
  double largest_step = 0.0;
  while (plant.time() < t_td - 1e-9) {
    const double progress = (plant.time() - t_lo) / T_s;
    if (next < targets.size() && progress >= at_progress[next] - 1e-9) {
      plant.SetTouchdownTarget(1, foot, targets[next++], t_td);
    }
    plant.Step(u);
    largest_step = std::max(largest_step, (plant.feet_W()[0][foot] - last).norm());
    last = plant.feet_W()[0][foot];
  }
  ASSERT_EQ(next, targets.size());
  ASSERT_TRUE(plant.contacts()[0][foot]);
  EXPECT_LT(largest_step, v_max * h) << "v_max " << v_max << " m/s";
  EXPECT_LT((plant.feet_W()[0][foot] - targets.back()).norm(), 1e-12);
  EXPECT_FALSE(plant.feet()[0][foot].last_landing_fallback);
}

TEST(Plant, StepAndChecksDoNotAllocate) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  const TeamDescription team = TwoRobotTeam();
  Terrain terrain;
  terrain.ditches.push_back(Ditch{1.0, 0.0, -5.0, 0.2});
  SrbdPlant plant(team, terrain, {GaitSchedule(Gait::Trot()), GaitSchedule(Gait::Crawl())}, PlantSettings{},
              {Disturbance{1, 0.1, 0.2, Vec3(0, 50, 0), Vec3::Zero()}});
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  Standing(team, x, feet, u);
  plant.Reset(x, feet);
  FailureReport report;
  const FailureThresholds thresholds;
  plant.Step(u);
  const long before = caravan::testing::AllocationCount();
  for (int k = 0; k < 1000; ++k) {
    CheckFailures(plant.team(), plant.terrain(), thresholds, plant.time(), plant.state(), plant.feet_W(),
                  plant.contacts(), report);
    CheckBudgets(thresholds, 1000.0, plant.time(), plant.friction_removed_window(), plant.swing_force_window(),
                 report);
    plant.SetTouchdownTarget(1, 1, Vec3(0.5 + 0.01 * (k % 7), 0.1, 0.0), plant.gaits()[0].NextTouchdown(1, plant.time()));
    plant.SetTouchdownTarget(1, 0, Vec3(0.5, 0.1, 0.0), plant.time() + 0.1);
    plant.Step(u);
  }
  EXPECT_EQ(caravan::testing::AllocationCount() - before, 0);
}

TEST(Plant, RejectsInconsistentSetups) {
  const TeamDescription team = TwoRobotTeam();
  EXPECT_THROW(SrbdPlant(team, Terrain{}, {GaitSchedule()}), std::invalid_argument);
  PlantSettings bad;
  bad.rate = -1.0;
  EXPECT_THROW(SrbdPlant(team, Terrain{}, {GaitSchedule(), GaitSchedule()}, bad), std::invalid_argument);
  EXPECT_THROW(SrbdPlant(team, Terrain{}, {GaitSchedule(), GaitSchedule()}, PlantSettings{}, {Disturbance{3, 0, 1}}),
               std::invalid_argument);
  SrbdPlant ok(team, Terrain{}, {GaitSchedule(), GaitSchedule()});
  EXPECT_THROW(ok.Advance(), std::logic_error);
}

}  // namespace
}  // namespace caravan
