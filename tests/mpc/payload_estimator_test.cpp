// PayloadEstimator (issue 10 item 5) on synthetic data: a payload of known mass and CoM offset,
// held near a pose by hand wrenches that also wiggle it, integrated like the srbd plant, measured at
// its frame's origin with noise on velocities and wrenches. The estimate converges, stays in its
// bounds, and a push on the payload itself moves it little.
#include "caravan/mpc/payload_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace caravan {
namespace {

constexpr double kH = 1e-3;  // the plant's 1 kHz

struct Truth {
  double mass = 24.0;                     // 50 % above the nominal 16 kg
  Vec3 com_B = Vec3(0.3, 0.04, 0.0);       // in B0, from O
  Mat3 inertia = Vec3(1.6, 24.0, 1.6).asDiagonal();
};

PayloadDescription Nominal() {
  PayloadDescription p;  // Table I: 16 kg, diag(1.6, 24, 1.6)
  for (double x : {1.2, -1.2}) {
    HandAttachment h;
    h.p_B0 = Vec3(x, 0.0, 0.0);
    p.handles.push_back(h);
  }
  return p;
}

struct Options {
  double velocity_noise = 0.0;  // [m/s], [rad/s] per sample
  double force_noise = 0.0;     // [N], [N m] per sample
  Vec3 payload_push = Vec3::Zero();  // unmeasured force on the payload's CoM [N] ...
  double push_from = 0.0, push_to = 0.0;  // ... over [from, to) [s]
  double duration = 6.0;        // [s]
  Vec3 gravity_told = Vec3(0.0, 0.0, -9.81);  // what the estimator is told
};

// Runs the synthetic payload and returns the estimator at the end.
PayloadEstimate Simulate(const Truth& truth, const Options& o, PayloadEstimatorSettings settings = {}) {
  const Vec3 g(0.0, 0.0, -9.81);
  const PayloadDescription nominal = Nominal();
  PayloadEstimator est(nominal, o.gravity_told, kH, settings);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto noise = [&](double s) { return Vec3(s * n01(rng), s * n01(rng), s * n01(rng)); };

  BodyState C;  // the true CoM's state; O = C - R c
  C.p = Vec3(0.0, 0.0, 0.8) + truth.com_B;
  est.Reset(BodyPointState(C, -truth.com_B));
  TeamInput hands(2);
  const int steps = static_cast<int>(std::lround(o.duration / kH));
  for (int k = 0; k < steps; ++k) {
    const double t = k * kH;
    const Mat3 R = C.q.toRotationMatrix();
    // Hands: hold C near its start and level (PD), plus a wiggle; the pitch torque that the offset
    // CoM needs comes from unequal lifts, the rest from the hand torque of hand 1.
    const Vec3 p_ref = Vec3(0.0, 0.0, 0.8) + truth.com_B;
    const Vec3 wiggle(2.0 * std::sin(2.1 * t), 1.5 * std::sin(3.3 * t), 3.0 * std::sin(1.7 * t));
    const Vec3 F = truth.mass * (-g + 40.0 * (p_ref - C.p) - 12.0 * C.v) + wiggle;  // on the payload
    const Vec3 theta = QuatLog(C.q);
    const Vec3 tau_C = -60.0 * theta - 15.0 * (R * C.w) + Vec3(0.8 * std::sin(2.7 * t), 1.0 * std::sin(1.3 * t), 0.5 * std::sin(2.2 * t));
    const Vec3 r1 = R * (nominal.handles[0].p_B0 - truth.com_B), r2 = R * (nominal.handles[1].p_B0 - truth.com_B);
    const Vec3 split(0.0, 0.0, 25.0 * std::sin(1.1 * t));
    const Vec3 f1 = 0.5 * F + split, f2 = 0.5 * F - split;
    const Vec3 t1 = tau_C - r1.cross(f1) - r2.cross(f2), t2 = Vec3::Zero();
    // As TeamInput has them: on the robots.
    hands[0].f_h = -f1;
    hands[0].tau_h = -t1;
    hands[1].f_h = -f2;
    hands[1].tau_h = -t2;
    // (3a), (3b) of the true payload, with the push, then the plant's semi-implicit Euler step.
    const Vec3 push = (t >= o.push_from && t < o.push_to) ? o.payload_push : Vec3::Zero();
    const Vec3 a = (F + push) / truth.mass + g;
    const Vec3 wdot = truth.inertia.ldlt().solve(-C.w.cross(truth.inertia * C.w) + R.transpose() * tau_C);
    C.v += kH * a;
    C.w += kH * wdot;
    C.p += kH * C.v;
    C.q = C.q * QuatExp(kH * C.w);
    // Measured: O's state with noisy velocities; the wrenches with noise.
    BodyState O = BodyPointState(C, -truth.com_B);
    O.v += noise(o.velocity_noise);
    O.w += noise(o.velocity_noise);
    TeamInput measured = hands;
    for (RobotInput& h : measured) {
      h.f_h += noise(o.force_noise);
      h.tau_h += noise(o.force_noise);
    }
    est.Update(O, measured);
  }
  return est.estimate();
}

TEST(PayloadEstimator, ConvergesToTheMassAndOffsetOfNoiseFreeData) {
  const Truth truth;
  const PayloadEstimate e = Simulate(truth, Options{});
  EXPECT_NEAR(e.mass, truth.mass, 0.01 * truth.mass);
  // The horizontal offset is observed; the vertical one (along gravity) is not and stays at its prior.
  EXPECT_NEAR(e.com_B.x(), truth.com_B.x(), 0.01);
  EXPECT_NEAR(e.com_B.y(), truth.com_B.y(), 0.01);
  EXPECT_GT(e.mass_observed, 0.99);
  EXPECT_GT(e.com_observed.x(), 0.9);
  EXPECT_GT(e.com_observed.y(), 0.9);
  EXPECT_LT(e.com_observed.z(), 0.5);
}

TEST(PayloadEstimator, ConvergesWithinTwoPercentAndTwoCentimetresOnNoisyData) {
  // Noise: 5 mm/s and 5 mrad/s per velocity sample (differenced at 1 kHz: 5 m/s^2 of acceleration
  // noise before the filter), 3 N and 3 N m per wrench sample.
  const Truth truth;
  Options o;
  o.velocity_noise = 5e-3;
  o.force_noise = 3.0;
  const PayloadEstimate e = Simulate(truth, o);
  EXPECT_NEAR(e.mass, truth.mass, 0.02 * truth.mass);
  EXPECT_NEAR(e.com_B.x(), truth.com_B.x(), 0.02);
  EXPECT_NEAR(e.com_B.y(), truth.com_B.y(), 0.02);
  EXPECT_GT(e.mass_std, 0.0);  // noise shows in the confidence ...
  EXPECT_LT(e.mass_std, 0.02 * truth.mass);  // ... which still says the estimate is good
}

TEST(PayloadEstimator, ALighterPayloadAndTheOppositeOffsetAreFoundToo) {
  Truth truth;
  truth.mass = 8.0;  // 50 % below the nominal
  truth.com_B = Vec3(-0.25, 0.0, 0.0);
  truth.inertia *= 0.5;
  const PayloadEstimate e = Simulate(truth, Options{});
  EXPECT_NEAR(e.mass, truth.mass, 0.01 * truth.mass);
  EXPECT_NEAR(e.com_B.x(), truth.com_B.x(), 0.01);
}

TEST(PayloadEstimator, AShortUnmeasuredPushOnThePayloadMovesTheEstimateLittle) {
  // 80 N along y on the payload itself for 0.4 s (about a third of its weight), 1 s before the end:
  // nothing measures it, so it is a model error the estimate must not chase.
  const Truth truth;
  Options o;
  o.payload_push = Vec3(0.0, 80.0, 0.0);
  o.push_from = 5.0;
  o.push_to = 5.4;
  const PayloadEstimate pushed = Simulate(truth, o);
  EXPECT_NEAR(pushed.mass, truth.mass, 0.05 * truth.mass);
  EXPECT_NEAR(pushed.com_B.x(), truth.com_B.x(), 0.05);
}

TEST(PayloadEstimator, EstimateStaysWithinItsBounds) {
  // Told gravity points up, the data say the mass is negative: the estimate stops at mass_min; and a
  // payload far off its frame leaves the offset at max_com_offset.
  Truth truth;
  Options o;
  o.gravity_told = Vec3(0.0, 0.0, 9.81);
  PayloadEstimatorSettings s;
  const PayloadEstimate e = Simulate(truth, o, s);
  EXPECT_GE(e.mass, s.mass_min * 16.0 - 1e-12);
  EXPECT_LT(e.mass, 0.5 * truth.mass);
  truth = Truth{};
  truth.com_B = Vec3(0.9, 0.0, 0.0);
  s.max_com_offset = 0.4;
  const PayloadEstimate far = Simulate(truth, Options{}, s);
  EXPECT_LE(far.com_B.norm(), 0.4 + 1e-12);
  EXPECT_GT(far.com_B.x(), 0.39);
}

TEST(PayloadEstimator, StartsAtTheNominalPayload) {
  PayloadEstimator est(Nominal(), Vec3(0.0, 0.0, -9.81), kH, {});
  EXPECT_EQ(est.estimate().mass, 16.0);
  EXPECT_EQ(est.estimate().com_B, Vec3::Zero());
  EXPECT_EQ(est.estimate().mass_observed, 0.0);
}

TEST(PayloadEstimator, InvalidSettingsThrowNamingTheKey) {
  PayloadEstimatorSettings s;
  s.time_constant = 0.0;
  try {
    PayloadEstimator est(Nominal(), Vec3(0.0, 0.0, -9.81), kH, s);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("time_constant"), std::string::npos) << e.what();
  }
  s = PayloadEstimatorSettings{};
  s.mass_max = 0.5;
  EXPECT_THROW(PayloadEstimator(Nominal(), Vec3(0.0, 0.0, -9.81), kH, s), std::invalid_argument);
}

}  // namespace
}  // namespace caravan
