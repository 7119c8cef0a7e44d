// DisturbanceObserver (issue 10 item 4): the external force on each body that the model's (2a), (3a)
// leave unexplained, low-passed with its time constant, from the commanded inputs and the measured
// contacts; bounded; non-finite samples skipped; allocation-free.
#include "caravan/mpc/disturbance_observer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "caravan/model/dynamics.hpp"
#include "testing/counting_allocator.hpp"
#include "testing/random_team.hpp"

namespace caravan {
namespace {

constexpr double kH = 1e-3;

// A team of two with random commanded inputs and contacts; the truth is the model's step with
// `push` (R+1 forces) added, the commanded forces on feet out of contact applying nothing.
struct Loop {
  std::mt19937 rng{3};
  TeamDescription team = testing::MakeTeam(2, rng);
  TeamDescription truth = team;
  TeamState x, next;
  TeamInput u;
  TeamContacts s;
  explicit Loop(const std::vector<Vec3>& push) {
    truth.external_force_W = push;
    x.assign(3, BodyState{});
    for (BodyState& b : x) b.v = testing::RandomVec3(rng, 0.5);
    next = x;
    u.assign(2, RobotInput{});
    s.assign(2, ContactFlags{});
  }
  // New random commands and contacts, then one step of the truth.
  void Step() {
    std::bernoulli_distribution contact(0.6);
    for (size_t i = 0; i < u.size(); ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        u[i].f_W[static_cast<size_t>(f)] = testing::RandomVec3(rng, 150.0);  // also on swing feet
        u[i].r_W[static_cast<size_t>(f)] = testing::RandomVec3(rng, 0.3);
        s[i][static_cast<size_t>(f)] = contact(rng);
      }
      u[i].f_h = testing::RandomVec3(rng, 80.0);
      u[i].tau_h = testing::RandomVec3(rng, 10.0);
    }
    DiscreteStep(truth, kH, x, u, s, next);
    std::swap(x, next);
  }
};

std::vector<Vec3> Pushes() { return {Vec3(5.0, -20.0, 30.0), Vec3(0.0, 164.0, 0.0), Vec3(-40.0, 10.0, -7.0)}; }

TEST(DisturbanceObserver, FollowsAConstantPushAsAFirstOrderLagOfItsTimeConstant) {
  // Random inputs, half of them on feet out of contact: the estimate of every body is
  // push (1 - (1 - alpha)^n) after n samples, with alpha = 1 - exp(-h / tau); after tau, 63 %.
  const std::vector<Vec3> push = Pushes();
  Loop loop(push);
  DisturbanceObserverSettings settings;
  settings.enabled = true;
  settings.time_constant = 0.02;
  DisturbanceObserver obs(loop.team, kH, settings);
  obs.Reset(loop.x);
  const double alpha = 1.0 - std::exp(-kH / settings.time_constant);
  for (int n = 1; n <= 200; ++n) {
    loop.Step();
    obs.Update(loop.x, loop.u, loop.s);
    const double share = 1.0 - std::pow(1.0 - alpha, n);
    for (size_t b = 0; b < push.size(); ++b) {
      ASSERT_LT((obs.estimate()[b] - share * push[b]).norm(), 1e-8 * push[b].norm()) << "body " << b << ", sample " << n;
    }
    if (n == 20) {
      EXPECT_NEAR(share, 1.0 - std::exp(-1.0), 1e-12);
    }
  }
}

TEST(DisturbanceObserver, WithoutAPushTheEstimateStaysZero) {
  Loop loop(std::vector<Vec3>(3, Vec3::Zero()));
  DisturbanceObserverSettings settings;
  DisturbanceObserver obs(loop.team, kH, settings);
  obs.Reset(loop.x);
  for (int n = 0; n < 100; ++n) {
    loop.Step();
    obs.Update(loop.x, loop.u, loop.s);
  }
  // Rounding of m (dv / h) only, with commanded forces of a few hundred newtons.
  for (const Vec3& d : obs.estimate()) EXPECT_LT(d.norm(), 1e-8);
}

TEST(DisturbanceObserver, ThePayloadsEstimateCanBeSwitchedOffAndEveryEstimateIsBounded) {
  const std::vector<Vec3> push = Pushes();
  Loop loop(push);
  DisturbanceObserverSettings settings;
  settings.payload = false;
  settings.max_force = 0.1;  // of each body's weight
  DisturbanceObserver obs(loop.team, kH, settings);
  obs.Reset(loop.x);
  for (int n = 0; n < 500; ++n) {
    loop.Step();
    obs.Update(loop.x, loop.u, loop.s);
  }
  EXPECT_EQ(obs.estimate()[0], Vec3::Zero());
  const double g = loop.team.gravity.norm();
  for (size_t b = 1; b < push.size(); ++b) {
    const double limit = 0.1 * loop.team.robots[b - 1].mass * g;
    const Vec3 expected = push[b].norm() > limit ? (push[b] * (limit / push[b].norm())).eval() : push[b];
    EXPECT_LT((obs.estimate()[b] - expected).norm(), 1e-6 * push[b].norm()) << "body " << b;
  }
  EXPECT_GT(push[2].norm(), 0.1 * loop.team.robots[1].mass * g) << "the test needs one push over the bound";
}

TEST(DisturbanceObserver, SkipsANonFiniteSampleAndResumesFromTheNextState) {
  const std::vector<Vec3> push = Pushes();
  Loop loop(push);
  DisturbanceObserver obs(loop.team, kH, DisturbanceObserverSettings{});
  obs.Reset(loop.x);
  for (int n = 0; n < 30; ++n) {
    loop.Step();
    obs.Update(loop.x, loop.u, loop.s);
  }
  const std::vector<Vec3> before = obs.estimate();
  TeamState bad = loop.x;
  bad[1].v.x() = std::nan("");
  obs.Update(bad, loop.u, loop.s);
  EXPECT_EQ(obs.estimate(), before);
  // The next finite state is not differenced against the bad one (nor against the stale one).
  loop.Step();
  loop.Step();
  obs.Update(loop.x, loop.u, loop.s);
  EXPECT_EQ(obs.estimate(), before);
  loop.Step();
  obs.Update(loop.x, loop.u, loop.s);
  for (size_t b = 0; b < push.size(); ++b) EXPECT_TRUE(obs.estimate()[b].allFinite());
  EXPECT_LT((obs.estimate()[1] - push[1]).norm(), (before[1] - push[1]).norm());
}

TEST(DisturbanceObserver, UsesThePayloadMassTheModelIsGiven) {
  // A payload twice the modelled mass: with the model's mass the observer explains the difference
  // as a force (m_true - m_model)(a - g) on the payload; told the true mass (what the closed loop does
  // with a PayloadEstimator's estimate), only the push is left.
  const std::vector<Vec3> push = Pushes();
  Loop loop(push);
  loop.truth.payload.mass = 2.0 * loop.team.payload.mass;
  DisturbanceObserver told(loop.team, kH, DisturbanceObserverSettings{});
  DisturbanceObserver untold(loop.team, kH, DisturbanceObserverSettings{});
  told.SetPayloadMass(loop.truth.payload.mass);
  told.Reset(loop.x);
  untold.Reset(loop.x);
  for (int n = 0; n < 500; ++n) {
    loop.Step();
    told.Update(loop.x, loop.u, loop.s);
    untold.Update(loop.x, loop.u, loop.s);
  }
  // After 500 samples the filter's lag (1 - alpha)^500 is what is left of the step response.
  const double share = 1.0 - std::pow(std::exp(-kH / DisturbanceObserverSettings{}.time_constant), 500);
  EXPECT_LT((told.estimate()[0] - share * push[0]).norm(), 1e-8 * push[0].norm());
  EXPECT_GT((untold.estimate()[0] - share * push[0]).norm(), 1.0);
  EXPECT_THROW(told.SetPayloadMass(0.0), std::invalid_argument);
  EXPECT_THROW(told.SetPayloadMass(std::nan("")), std::invalid_argument);
}

TEST(DisturbanceObserver, RejectsBadSettingsNamingTheKey) {
  std::mt19937 rng(1);
  const TeamDescription team = testing::MakeTeam(2, rng);
  DisturbanceObserverSettings s;
  s.time_constant = 0.0;
  EXPECT_NE(s.Validate().find("mpc.disturbance_observer.time_constant"), std::string::npos);
  EXPECT_THROW(DisturbanceObserver(team, kH, s), std::invalid_argument);
  s = {};
  s.max_force = std::nan("");
  EXPECT_NE(s.Validate().find("max_force"), std::string::npos);
  EXPECT_THROW(DisturbanceObserver(team, 0.0, DisturbanceObserverSettings{}), std::invalid_argument);
}

TEST(DisturbanceObserver, UpdateAllocatesNothing) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  Loop loop(Pushes());
  DisturbanceObserver obs(loop.team, kH, DisturbanceObserverSettings{});
  obs.Reset(loop.x);
  loop.Step();
  testing::AllocationCounter counter;
  for (int n = 0; n < 50; ++n) obs.Update(loop.x, loop.u, loop.s);
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace caravan
