// The QP back-ends on random stage-wise QPs of Caravan's sizes: nx = 12 + 20 R states (payload and
// R robots), nu = 26 R inputs, horizon N. "Random" QPs have dense blocks; "Structured" ones have
// Caravan's block pattern (A the identity plus a block per body, B columns touching few rows),
// solved with and without the Riccati solver's sparsity pattern. Times one Solve.
#include <benchmark/benchmark.h>

#include <fstream>
#include <string>

#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {

OcpQpDims TeamDims(int robots, int horizon) { return UniformDims(horizon, 12 + 20 * robots, 26 * robots); }

// A Caravan-like block-sparse QP (see MakeRandomTeamLikeOcpQp).
OcpQp StructuredQp(int robots, int horizon, std::uint64_t seed) {
  OcpQp qp;
  MakeRandomTeamLikeOcpQp(robots, horizon, seed, qp);
  return qp;
}

void SolveLoop(benchmark::State& state, OcpQpSolver& solver, const OcpQp& qp) {
  OcpQpSolution sol;
  QpStatus status = solver.Solve(qp, sol);  // warm-up: sizes the solution
  for (auto _ : state) {
    status = solver.Solve(qp, sol);
    benchmark::DoNotOptimize(sol.x.back().data());
    benchmark::ClobberMemory();
  }
  if (!Succeeded(status)) state.SkipWithError(ToString(status));
  state.counters["nx"] = qp.dims.nx[0];
  state.counters["nu"] = qp.dims.nu[0];
}

void QpRiccatiRandom(benchmark::State& state) {
  const OcpQpDims dims = TeamDims(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  OcpQp qp;
  MakeRandomOcpQp(dims, 42, qp);
  RiccatiSolver solver;
  solver.Setup(dims);
  SolveLoop(state, solver, qp);
}

void QpSparseKktRandom(benchmark::State& state) {
  const OcpQpDims dims = TeamDims(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  OcpQp qp;
  MakeRandomOcpQp(dims, 42, qp);
  SparseKktSolver solver;
  solver.Setup(dims);
  SolveLoop(state, solver, qp);
}

void QpRiccatiStructured(benchmark::State& state) {
  const OcpQp qp = StructuredQp(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 42);
  RiccatiSolver solver;
  solver.Setup(qp.dims);
  if (!solver.SetSparsity(qp)) state.SkipWithError("SetSparsity failed");
  SolveLoop(state, solver, qp);
  state.counters["fallbacks"] = solver.last_dense_fallbacks();
}

void QpRiccatiStructuredDense(benchmark::State& state) {
  const OcpQp qp = StructuredQp(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 42);
  RiccatiSolver solver;
  solver.Setup(qp.dims);
  SolveLoop(state, solver, qp);
}

void TeamArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"robots", "horizon"});
  for (int horizon : {15, 20, 30}) {
    for (int robots = 1; robots <= 4; ++robots) b->Args({robots, horizon});
  }
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(QpRiccatiRandom)->Apply(TeamArgs);
BENCHMARK(QpSparseKktRandom)->Apply(TeamArgs);
BENCHMARK(QpRiccatiStructured)->Apply(TeamArgs);
BENCHMARK(QpRiccatiStructuredDense)->Apply(TeamArgs);

std::string CpuName() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

}  // namespace
}  // namespace caravan

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("build_type", CARAVAN_BUILD_TYPE);
  benchmark::AddCustomContext("cpu", caravan::CpuName());
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
