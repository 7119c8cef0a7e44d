// The full-body plant's speed (issue 9): MuJoCo at 1 kHz with one whole-body controller per robot plus
// the MPC at 30 Hz, closed loop, for teams of 2, 3 and 4 robots trotting at 0.3 m/s. The counter
// `rtf` is simulated seconds per wall second (the real-time factor); `plant_us` the mean wall time of
// one plant step (MuJoCo plus every robot's whole-body control), `mpc_ms` of one MPC step.
#include <benchmark/benchmark.h>

#include <chrono>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"

namespace {

using namespace caravan;

std::string TeamYaml(int robots) {
  std::string y = R"(name: bench
duration: 2.0
plant_rate: 1000
plant: mujoco
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
commands: [{at: 0.0, vx: 0.3}]
robots:
)";
  for (int i = 0; i < robots; ++i) {
    const double x = 1.2 - 2.4 * i / (robots - 1);
    y += "  - {preset: laikago, handle: [" + std::to_string(x) + ", 0.0, 0.0], gait: trot}\n";
  }
  return y;
}

class Timing final : public RunObserver {
 public:
  void OnMpcStep(const MpcStepView& v) override {
    mpc_ms += v.wall_ms;
    ++mpc_steps;
  }
  double mpc_ms = 0.0;
  long mpc_steps = 0;
};

void FullBodyLoop(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0));
  const Scenario scenario = LoadScenarioText(TeamYaml(robots), "<bench>");
  double simulated = 0.0, wall = 0.0, mpc_ms = 0.0;
  long plant_steps = 0, mpc_steps = 0;
  for (auto _ : state) {
    state.PauseTiming();
    ClosedLoop loop(scenario.config);  // model building and compiling are setup, not the loop
    Timing timing;
    state.ResumeTiming();
    const RunSummary s = loop.Run(&timing);
    if (s.outcome != RunOutcome::kCompleted) state.SkipWithError("the run did not complete");
    simulated += s.simulated_time;
    wall += s.wall_time;
    plant_steps += s.plant_steps;
    mpc_ms += timing.mpc_ms;
    mpc_steps += timing.mpc_steps;
  }
  state.counters["rtf"] = simulated / wall;
  state.counters["plant_us"] = 1e6 * (wall - 1e-3 * mpc_ms) / static_cast<double>(plant_steps);
  state.counters["mpc_ms"] = mpc_ms / static_cast<double>(mpc_steps);
}
BENCHMARK(FullBodyLoop)->ArgName("robots")->Arg(2)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
