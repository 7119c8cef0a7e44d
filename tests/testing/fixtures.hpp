#pragma once
/// A Table-I team around a beam, standing on flat ground: the fixture of the controller tests.
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/team.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan::testing {

/// Table I robot (25.2 kg, diag(0.4, 1, 1), reaches 0.4 m) with Laikago-like hips.
inline RobotDescription TableOneRobot() {
  RobotDescription r;
  r.name = "table1";
  r.hip_B = {Vec3(0.22, 0.09, 0.0), Vec3(0.22, -0.09, 0.0), Vec3(-0.22, 0.09, 0.0), Vec3(-0.22, -0.09, 0.0)};
  r.nominal_height = 0.34;
  r.shoulder_B = Vec3(0.15, 0.0, 0.1);
  r.hand_offset_B = Vec3(0.2, 0.0, 0.35);
  return r;
}

/// R robots on handles along the beam (x axis), spaced `spacing` apart, facing +x.
inline TeamDescription BeamTeam(int num_robots, double spacing = 2.4) {
  TeamDescription team;
  for (int i = 0; i < num_robots; ++i) {
    team.robots.push_back(TableOneRobot());
    HandAttachment h;
    h.p_B0 = Vec3(num_robots == 1 ? 0.0 : spacing * (i / double(num_robots - 1) - 0.5), 0.0, 0.0);
    team.payload.handles.push_back(h);
  }
  return team;
}

/// Measured state of the team standing at rest: payload centre at (x, y) above flat ground.
inline void StandingMeasurement(const TeamDescription& team, double x, double y, TeamState& state,
                                std::vector<std::array<Vec3, kNumFeet>>& feet) {
  TeamInput u;
  const RobotDescription& r0 = team.robots[0];
  const double z0 = r0.nominal_height + r0.hand_offset_B.z();
  NominalStandingState(team, Vec3(x, y, z0), 0.0, state, u);
  feet.assign(team.robots.size(), {});
  for (size_t i = 0; i < team.robots.size(); ++i) {
    for (int f = 0; f < kNumFeet; ++f) feet[i][static_cast<size_t>(f)] = state[i + 1].p + u[i].r_W[static_cast<size_t>(f)];
  }
}

}  // namespace caravan::testing
