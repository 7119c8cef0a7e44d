#pragma once
/// Seeded random teams, states and inputs for property tests.
#include <random>

#include "caravan/model/team.hpp"

namespace caravan::testing {

inline Vec3 RandomVec3(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return Vec3(u(rng), u(rng), u(rng));
}

inline Quat RandomQuat(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

/// A team of `num_robots` Table-I robots around a beam, with some asymmetry so that no term cancels.
inline TeamDescription MakeTeam(int num_robots, std::mt19937& rng) {
  TeamDescription team;
  std::uniform_real_distribution<double> u(0.8, 1.2);
  team.payload.inertia = Vec3(1.6 * u(rng), 24.0 * u(rng), 23.0 * u(rng)).asDiagonal();
  for (int i = 0; i < num_robots; ++i) {
    RobotDescription r;
    r.mass *= u(rng);
    r.inertia = Vec3(0.4 * u(rng), 1.0 * u(rng), 1.1 * u(rng)).asDiagonal();
    r.inertia(0, 1) = r.inertia(1, 0) = 0.02;
    r.hip_B = {Vec3(0.22, 0.09, 0), Vec3(0.22, -0.09, 0), Vec3(-0.22, 0.09, 0), Vec3(-0.22, -0.09, 0)};
    team.robots.push_back(r);
    HandAttachment h;
    h.p_B0 = Vec3(1.2 * (i - 0.5 * (num_robots - 1)), 0.05 * i, 0.02);
    h.q_B0 = RandomQuat(rng);
    team.payload.handles.push_back(h);
  }
  return team;
}

inline BodyState RandomBody(std::mt19937& rng) {
  BodyState b;
  b.p = RandomVec3(rng, 2.0);
  b.q = RandomQuat(rng);
  b.v = RandomVec3(rng, 1.0);
  b.w = RandomVec3(rng, 2.0);
  return b;
}

inline RobotInput RandomInput(std::mt19937& rng) {
  RobotInput u;
  for (int f = 0; f < kNumFeet; ++f) {
    u.f_W[static_cast<size_t>(f)] = RandomVec3(rng, 80.0) + Vec3(0, 0, 60.0);
    u.r_W[static_cast<size_t>(f)] = RandomVec3(rng, 0.4);
  }
  u.f_h = RandomVec3(rng, 50.0);
  u.tau_h = RandomVec3(rng, 10.0);
  return u;
}

}  // namespace caravan::testing
