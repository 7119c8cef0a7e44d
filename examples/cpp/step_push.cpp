// Loads a shipped scenario, builds the controller from it and runs a few control steps from the
// team's initial standing state, printing what each plan asks of the ground and the hands.
//   step_push [SCENARIO.yaml]     (default: the installed package's scenarios/push.yaml)
#include <cstdio>
#include <exception>
#include <string>

#include <caravan/io/scenario.hpp>
#include <caravan/model/presets.hpp>
#include <caravan/mpc/mpc.hpp>
#include <caravan/sim/simulation.hpp>

int main(int argc, char** argv) {
  try {
    // The data (robot URDFs, presets, scenarios) is found relative to the install: see DataDirectory().
    const std::string path = argc > 1 ? argv[1] : caravan::DataDirectory() + "/scenarios/push.yaml";
    const caravan::Scenario scenario = caravan::LoadScenarioFile(path);  // throws ScenarioError
    const caravan::SimulationConfig& config = scenario.config;
    std::printf("data: %s\nscenario: %s, %d robots\n", caravan::DataDirectory().c_str(), path.c_str(),
                config.team.num_robots());

    caravan::Mpc mpc(config.team, config.terrain, config.gaits, config.commands, config.mpc);
    caravan::TeamState x;                                     // [0] payload, [i] robot i
    std::vector<std::array<caravan::Vec3, caravan::kNumFeet>> feet_W;  // [robot-1][foot], world
    caravan::TeamInput u;
    caravan::InitialTeamState(config, x, feet_W, u);

    double weight = config.team.payload.mass;
    for (const auto& robot : config.team.robots) weight += robot.mass;
    weight *= -config.team.gravity.z();
    for (int step = 0; step < 5; ++step) {
      const double time = step / config.mpc_rate;
      const caravan::MpcPlan& plan = mpc.Step(time, x, feet_W);
      // Stage 0 of the plan is the measured state (1b).
      for (int body = 1; body <= config.team.num_robots(); ++body) {
        if ((plan.x[0][body].p - x[body].p).norm() > 1e-9) {
          std::fprintf(stderr, "step_push: the plan does not start at robot %d's measured position\n", body);
          return 1;
        }
      }
      double ground_z = 0.0;  // the feet's planned vertical forces at stage 0 [N]
      for (const caravan::RobotInput& robot : plan.u[0]) {
        for (const caravan::Vec3& f : robot.f_W) ground_z += f.z();
      }
      std::printf("t = %.3f s: %s after %d SQP iterations (%.2f ms); the ground carries %.1f N of the team's %.1f N\n",
                  time, caravan::ToString(mpc.stats().status), mpc.stats().iterations, mpc.stats().time_total_ms,
                  ground_z, weight);
      x = plan.x[1];  // as if the team moved exactly as planned
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "step_push: %s\n", e.what());
    return 2;
  }
  return 0;
}
