// MPC step benchmarks: the closed loop (a perfect plant stepping the model along the plan, the team
// trotting at 0.3 m/s) is run to a warm-started state; then each timed iteration is one MPC step of
// the running loop (the plant's interval between steps is not timed). The QP back-ends are timed
// alone on the QP of that state. Robots x horizon.
#include <benchmark/benchmark.h>

#include <fstream>
#include <string>
#include <type_traits>

#include "caravan/model/dynamics.hpp"
#include "caravan/mpc/mpc.hpp"
#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {

TeamDescription BenchTeam(int robots) {
  TeamDescription team;
  for (int i = 0; i < robots; ++i) {
    RobotDescription r;
    r.hip_B = {Vec3(0.22, 0.09, 0.0), Vec3(0.22, -0.09, 0.0), Vec3(-0.22, 0.09, 0.0), Vec3(-0.22, -0.09, 0.0)};
    r.nominal_height = 0.34;
    r.shoulder_B = Vec3(0.15, 0.0, 0.1);
    r.hand_offset_B = Vec3(0.2, 0.0, 0.35);
    team.robots.push_back(r);
    HandAttachment h;
    h.p_B0 = Vec3(robots == 1 ? 0.0 : 2.4 * (i / double(robots - 1) - 0.5), 0.0, 0.0);
    team.payload.handles.push_back(h);
  }
  return team;
}

struct WarmLoop {
  std::unique_ptr<Mpc> mpc;
  TeamState x;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  double t = 0.0;
};

WarmLoop MakeWarmLoop(int robots, int horizon, int threads = 1) {
  WarmLoop w;
  const TeamDescription team = BenchTeam(robots);
  std::vector<GaitSchedule> gaits;
  for (int i = 0; i < robots; ++i) gaits.emplace_back(Gait::Trot(), 0.5 * i);
  MpcSettings settings;
  settings.ocp.horizon = horizon;
  settings.ocp.threads = threads;
  w.mpc = std::make_unique<Mpc>(team, Terrain{}, gaits, CommandSchedule{{0.0, {0.3, 0.0, 0.0}}}, settings);
  TeamInput u;
  NominalStandingState(team, Vec3(0, 0, 0.69), 0.0, w.x, u);
  w.feet.assign(static_cast<size_t>(robots), {});
  for (int i = 0; i < robots; ++i) {
    for (int f = 0; f < kNumFeet; ++f) w.feet[static_cast<size_t>(i)][static_cast<size_t>(f)] = w.x[static_cast<size_t>(i + 1)].p + u[static_cast<size_t>(i)].r_W[static_cast<size_t>(f)];
  }
  TeamState xn(w.x.size());
  for (int step = 0; step < 60; ++step) {
    const MpcPlan& plan = w.mpc->Step(w.t, w.x, w.feet);
    DiscreteStep(team, plan.dt, w.x, plan.u[0], plan.contacts[0], xn);
    w.x = xn;
    for (size_t i = 0; i < w.feet.size(); ++i) w.feet[i] = plan.feet_W[1][i];
    w.t += plan.dt;
  }
  return w;
}

// One MPC step with OcpSettings::threads = `threads`.
void MpcStepWith(benchmark::State& state, int threads) {
  const int robots = static_cast<int>(state.range(0)), horizon = static_cast<int>(state.range(1));
  WarmLoop w = MakeWarmLoop(robots, horizon, threads);
  const TeamDescription& team = w.mpc->team();
  TeamState xn(w.x.size());
  double deriv = 0.0, qp = 0.0, ls = 0.0, extra = 0.0, over = 0.0, refinements = 0.0;
  for (auto _ : state) {
    const MpcPlan& plan = w.mpc->Step(w.t, w.x, w.feet);
    state.PauseTiming();
    // How much of the step the globalization took (extra iterations, refinements) and how often it
    // ended over a tolerance: the step time depends on them.
    extra += w.mpc->stats().extra_iterations;
    refinements += w.mpc->stats().refinements;
    over += w.mpc->stats().over_tolerance != ConstraintKind::kCount ? 1.0 : 0.0;
    // The closed loop goes on: a perfect plant follows the plan for one interval.
    deriv += w.mpc->stats().time_derivatives_ms;
    qp += w.mpc->stats().time_qp_ms;
    ls += w.mpc->stats().time_line_search_ms;
    DiscreteStep(team, plan.dt, w.x, plan.u[0], plan.contacts[0], xn);
    w.x = xn;
    for (size_t i = 0; i < w.feet.size(); ++i) w.feet[i] = plan.feet_W[1][i];
    w.t += plan.dt;
    state.ResumeTiming();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["derivatives_ms"] = deriv / n;
  state.counters["qp_ms"] = qp / n;
  state.counters["line_search_ms"] = ls / n;
  state.counters["extra_iterations"] = extra / n;
  state.counters["refinements"] = refinements / n;
  state.counters["over_tolerance"] = over / n;  // fraction of the steps
}

void MpcStep(benchmark::State& state) { MpcStepWith(state, 1); }
void MpcStepThreads(benchmark::State& state) { MpcStepWith(state, static_cast<int>(state.range(2))); }

template <class Solver>
void QpOnly(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0)), horizon = static_cast<int>(state.range(1));
  WarmLoop w = MakeWarmLoop(robots, horizon);
  w.mpc->Step(w.t, w.x, w.feet);
  const OcpQp& qp = w.mpc->last_qp();
  Solver solver;
  solver.Setup(qp.dims);
  if constexpr (std::is_same_v<Solver, RiccatiSolver>) solver.SetSparsity(qp);  // this QP's block pattern
  OcpQpSolution sol;
  sol.Resize(qp.dims);
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver.Solve(qp, sol));
  }
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"robots", "horizon"})->Unit(benchmark::kMillisecond);
  for (int r : {1, 2, 3, 4, 6, 8}) {
    for (int n : {15, 20, 30}) b->Args({r, n});
  }
}

// The sparse LDL' reference takes seconds per solve past four robots.
void SmallTeamArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"robots", "horizon"})->Unit(benchmark::kMillisecond);
  for (int r : {1, 2, 3, 4}) {
    for (int n : {15, 20, 30}) b->Args({r, n});
  }
}

BENCHMARK(MpcStep)->Apply(Args);
// The derivatives' stages over 1 and 2 threads (OcpSettings::threads), wall time (the workers' CPU
// time is not the benchmark thread's).
void ThreadArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"robots", "horizon", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
  for (int r : {1, 2, 3, 4, 6, 8}) {
    for (int n : {15, 30}) {
      for (int t : {1, 2}) b->Args({r, n, t});
    }
  }
}
BENCHMARK(MpcStepThreads)->Apply(ThreadArgs);
BENCHMARK(QpOnly<RiccatiSolver>)->Name("QpRiccati")->Apply(Args);
BENCHMARK(QpOnly<SparseKktSolver>)->Name("QpSparseKkt")->Apply(SmallTeamArgs);

}  // namespace
}  // namespace caravan

int main(int argc, char** argv) {
  std::string cpu = "unknown";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  benchmark::AddCustomContext("build_type", CARAVAN_BUILD_TYPE);
  benchmark::AddCustomContext("cpu_model", cpu);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
