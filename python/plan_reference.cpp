// The C++ side of the Python bindings' plan test (python/tests/test_mpc.py): loads a scenario,
// steps the controller three times from states it makes itself, steering it in between, and writes
// every call's arguments and the plan it returned as JSON (numbers round-trip exactly; NaN as null).
// The test makes the same calls through the bindings, from the arguments read here, and compares.
// The arrays are written field by field in the layout the bindings document, so a binding that put
// a field in the wrong place (a quaternion as x, y, z, w, a foot's force and position swapped) fails.
//
//   caravan_plan_reference SCENARIO.yaml OUT.json
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "caravan/io/scenario.hpp"
#include "caravan/mpc/mpc.hpp"
#include "caravan/sim/simulation.hpp"

namespace {

using caravan::Vec3;
using nlohmann::json;

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// [p, q (w, x, y, z), v, w]
json State(const caravan::BodyState& s) {
  json row = json::array();
  for (int j = 0; j < 3; ++j) row.push_back(s.p[j]);
  row.push_back(s.q.w());
  row.push_back(s.q.x());
  row.push_back(s.q.y());
  row.push_back(s.q.z());
  for (int j = 0; j < 3; ++j) row.push_back(s.v[j]);
  for (int j = 0; j < 3; ++j) row.push_back(s.w[j]);
  return row;
}

json Team(const caravan::TeamState& x) {
  json out = json::array();
  for (const auto& b : x) out.push_back(State(b));
  return out;
}

json Feet(const std::vector<std::array<Vec3, caravan::kNumFeet>>& feet) {
  json out = json::array();
  for (const auto& robot : feet) {
    json r = json::array();
    for (const Vec3& p : robot) r.push_back(Vec(p));
    out.push_back(r);
  }
  return out;
}

// Per foot [f_f, r_f], then f_h, tau_h: 30 numbers.
json Input(const caravan::RobotInput& u) {
  json row = json::array();
  for (int f = 0; f < caravan::kNumFeet; ++f) {
    for (int j = 0; j < 3; ++j) row.push_back(u.f_W[f][j]);
    for (int j = 0; j < 3; ++j) row.push_back(u.r_W[f][j]);
  }
  for (int j = 0; j < 3; ++j) row.push_back(u.f_h[j]);
  for (int j = 0; j < 3; ++j) row.push_back(u.tau_h[j]);
  return row;
}

json Plan(const caravan::MpcPlan& plan) {
  json p;
  p["t0"] = plan.t0;
  p["dt"] = plan.dt;
  p["x"] = json::array();
  for (const auto& xk : plan.x) p["x"].push_back(Team(xk));
  p["u"] = json::array();
  for (const auto& uk : plan.u) {
    json k = json::array();
    for (const auto& ur : uk) k.push_back(Input(ur));
    p["u"].push_back(k);
  }
  p["contacts"] = json::array();
  for (const auto& ck : plan.contacts) {
    json k = json::array();
    for (const auto& cr : ck) k.push_back(json::array({cr[0], cr[1], cr[2], cr[3]}));
    p["contacts"].push_back(k);
  }
  p["feet_W"] = json::array();
  for (const auto& fk : plan.feet_W) p["feet_W"].push_back(Feet(fk));
  p["next_touchdown_valid"] = json::array();
  p["next_touchdown_time"] = json::array();
  p["next_touchdown_p_W"] = json::array();
  for (const auto& robot : plan.next_touchdown) {
    json valid = json::array(), time = json::array(), pos = json::array();
    for (const auto& h : robot) {
      valid.push_back(h.valid);
      time.push_back(h.time);
      pos.push_back(Vec(h.p_W));
    }
    p["next_touchdown_valid"].push_back(valid);
    p["next_touchdown_time"].push_back(time);
    p["next_touchdown_p_W"].push_back(pos);
  }
  p["payload_reference"] = Team(plan.payload_reference);
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: caravan_plan_reference SCENARIO.yaml OUT.json\n";
    return 2;
  }
  try {
    const caravan::Scenario scenario = caravan::LoadScenarioFile(argv[1]);
    const caravan::SimulationConfig& c = scenario.config;
    caravan::Mpc mpc(c.team, c.terrain, c.gaits, c.commands, c.mpc);
    caravan::TeamState x;
    std::vector<std::array<Vec3, caravan::kNumFeet>> feet;
    caravan::TeamInput u;
    caravan::InitialTeamState(c, x, feet, u);
    const double dt = 1.0 / c.mpc_rate;

    json steps = json::array();
    for (int i = 0; i < 3; ++i) {
      json step;
      if (i > 0) {
        // The next measurement: the plan's prediction, robot 1 pushed sideways (a velocity error
        // the warm start did not predict) and the payload slightly yawed.
        const caravan::MpcPlan& plan = mpc.plan();
        x = plan.x[1];
        x[1].v.y() += 0.3 * i;
        x[0].q = (x[0].q * caravan::Quat(Eigen::AngleAxisd(0.02 * i, Vec3::UnitZ()))).normalized();
        feet = plan.feet_W[1];
      }
      if (i == 2) {
        const caravan::VelocityCommand command{0.1, -0.05, 0.02};
        mpc.SetCommand(command);
        step["set_command"] = json::array({command.vx, command.vy, command.yaw_rate});
        const int robot = c.team.num_robots();
        const double at = 0.3;
        mpc.ChangeGait(robot, caravan::Gait::Stand(), at);
        step["change_gait"] = {{"robot", robot}, {"gait", "stand"}, {"time", at}};
      }
      const double time = i * dt;
      step["time"] = time;
      step["x"] = Team(x);
      step["feet_W"] = Feet(feet);
      const caravan::MpcPlan& plan = mpc.Step(time, x, feet);
      step["plan"] = Plan(plan);
      step["status"] = caravan::ToString(mpc.stats().status);
      step["iterations"] = mpc.stats().iterations;
      steps.push_back(step);
    }
    std::ofstream out(argv[2]);
    out << json{{"scenario", argv[1]}, {"steps", steps}}.dump() << "\n";
    if (!out) {
      std::cerr << "caravan_plan_reference: cannot write " << argv[2] << "\n";
      return 3;
    }
  } catch (const std::exception& e) {
    std::cerr << "caravan_plan_reference: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
