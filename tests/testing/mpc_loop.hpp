#pragma once
/// A standing pair of Table-I robots and a perfect plant for the controller tests: the state advanced
/// along the plan's first input for one interval.
#include <array>
#include <utility>
#include <vector>

#include "caravan/model/dynamics.hpp"
#include "caravan/mpc/mpc.hpp"
#include "testing/fixtures.hpp"

namespace caravan::testing {

/// Two robots on the beam, standing at rest on flat ground, with their gaits (robot 2 half a cycle on).
struct StandingPair {
  TeamDescription team = BeamTeam(2);
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  StandingPair() { StandingMeasurement(team, 0.0, 0.0, x, feet); }
  std::vector<GaitSchedule> Gaits(const Gait& gait) const { return {GaitSchedule(gait), GaitSchedule(gait, 0.5)}; }
};

/// A perfect plant: the plan's first input for one interval; feet where the plan puts them at stage 1.
/// Allocation-free after the first call (the scratch is reused).
inline void AdvanceAlongPlan(const TeamDescription& team, const MpcPlan& plan, TeamState& x,
                             std::vector<std::array<Vec3, kNumFeet>>& feet) {
  static thread_local TeamState next;
  next.resize(x.size());
  DiscreteStep(team, plan.dt, x, plan.u[0], plan.contacts[0], next);
  std::swap(x, next);
  for (size_t i = 0; i < feet.size(); ++i) {
    for (size_t f = 0; f < kNumFeet; ++f) feet[i][f] = plan.feet_W[1][i][f];
  }
}

}  // namespace caravan::testing
