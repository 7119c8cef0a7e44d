// Quick start (docs/api.md): two Laikagos carry the beam forward with a trot, the controller at 30 Hz
// on the single-rigid-body plant at 1 kHz. Exits 1 unless every plan succeeded and the beam went
// where the command sent it.
#include <caravan/model/presets.hpp>
#include <caravan/ocp/references.hpp>
#include <caravan/sim/simulation.hpp>
#include <cmath>
#include <cstdio>
#include <string>

int main() {
  caravan::SimulationConfig config;  // Table I defaults, flat ground at z = 0
  std::string error;
  for (double x_B0 : {1.2, -1.2}) {  // one robot at each end of the beam, in the payload frame B0 [m]
    std::optional<caravan::RobotDescription> laikago = caravan::LoadRobotPreset("laikago", &error);
    if (!laikago) return std::fprintf(stderr, "%s\n", error.c_str()), 2;
    config.team.robots.push_back(*laikago);
    config.team.payload.handles.push_back({caravan::Vec3(x_B0, 0.0, 0.0), caravan::Quat::Identity()});
    config.gaits.emplace_back(caravan::Gait::Trot(), x_B0 > 0.0 ? 0.0 : 0.5);  // half a cycle apart
  }
  // The beam at the origin, yaw 0, at the height where every robot stands at its nominal height.
  config.payload_initial_position = caravan::PayloadPoseOnTerrain(config.team, config.terrain, {}).p;
  const caravan::VelocityCommand walk{0.2, 0.0, 0.0};  // vx, vy [m/s], yaw rate [rad/s], heading frame
  config.commands = {{0.5, walk}};                      // from t = 0.5 s on
  caravan::Mpc mpc(config.team, config.terrain, config.gaits, config.commands, config.mpc);  // may throw
  caravan::SrbdPlant plant(config.team, config.terrain, config.gaits, config.plant);  // stands in for robots
  caravan::TeamState x;                                              // [0] payload, [i] robot i
  std::vector<std::array<caravan::Vec3, caravan::kNumFeet>> feet_W;  // [i-1][LF RF LH RH], world [m]
  caravan::TeamInput standing;                                       // [i-1], unused here
  caravan::InitialTeamState(config, x, feet_W, standing);
  plant.Reset(x, feet_W);
  const caravan::MpcPlan* plan = nullptr;
  bool ok = true;
  for (double next_plan = 0.0; plant.time() < 3.0; plant.Step(plan->InputAt(plant.time()))) {
    if (plant.time() < next_plan - 1e-9) continue;  // between plans: zero-order hold of the last one
    next_plan += 1.0 / config.mpc_rate;
    plan = &mpc.Step(plant.time(), plant.state(), plant.feet_W());  // measured state and feet in
    ok = ok && caravan::Succeeded(mpc.stats().status);
    for (int i = 1; i <= config.team.num_robots(); ++i)  // where the plan lands each swing foot
      for (int f = 0; f < caravan::kNumFeet; ++f)
        if (const caravan::PlannedFoothold& td = plan->next_touchdown[i - 1][f]; td.valid)
          plant.SetTouchdownTarget(i, f, td.p_W, td.time);
  }
  const double moved = plant.state()[0].p.x() - x[0].p.x(), asked = walk.vx * (plant.time() - 0.5);
  std::printf("payload moved %.3f m (asked %.3f m); last solve %.2f ms; %s\n", moved, asked,
              mpc.stats().time_total_ms, ok ? "every plan succeeded" : "a plan FAILED");
  return ok && std::abs(moved - asked) < 0.25 * asked ? 0 : 1;
}
