// The Riccati back-end on QPs that `caravan run SCENARIO --export-qp K` wrote, the files the HPIPM
// anchor (../shared/anchors/hpipm/run PREFIX) reads, so that both solvers time the same problem:
//
//   build/bench/qp_file_bench PREFIX... [--benchmark_* flags]
//
// Per prefix and back-end variant, every solve is timed with this thread's CPU clock
// (CLOCK_THREAD_CPUTIME_ID, like the anchor) and the counters report the median and the minimum in
// microseconds (`us_median`, `us_min`), next to Google Benchmark's own mean. The sparsity pattern is
// the union of the nonzeros of [B_k A_k] over the QP's stages, standing in for the structural
// pattern the SQP gives the solver (OcpProblem::FillStructure): every foot is in stance somewhere in
// the horizon, so a swing foot's zero force columns stay inside the pattern, as in the controller.
// Variants: "riccati" (the default settings) and "riccati_all_coupled" (decoupled-input elimination
// off: every input goes through the factorization).
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The union of the nonzeros of every stage's [B A] (stages of equal dims only; others keep their own).
OcpQp UnionStructure(const OcpQp& qp) {
  OcpQp s = qp;
  const int N = qp.dims.horizon();
  for (int k = 0; k < N; ++k) {
    s.A[k] = qp.A[k].cwiseAbs();
    s.B[k] = qp.B[k].cwiseAbs();
    for (int j = 0; j < N; ++j) {
      if (j == k || qp.A[j].rows() != s.A[k].rows() || qp.A[j].cols() != s.A[k].cols() ||
          qp.B[j].cols() != s.B[k].cols()) {
        continue;
      }
      s.A[k] += qp.A[j].cwiseAbs();
      s.B[k] += qp.B[j].cwiseAbs();
    }
  }
  return s;
}

void SolveFile(benchmark::State& state, const OcpQp& qp, bool eliminate) {
  RiccatiSettings settings;
  settings.eliminate_decoupled_inputs = eliminate;
  RiccatiSolver solver(settings);
  solver.Setup(qp.dims);
  if (!solver.SetSparsity(UnionStructure(qp))) {
    state.SkipWithError("SetSparsity failed");
    return;
  }
  OcpQpSolution sol;
  QpStatus status = solver.Solve(qp, sol);  // warm-up: sizes the solution
  std::vector<double> times;
  times.reserve(1 << 16);
  for (auto _ : state) {
    const double t0 = ThreadCpuSeconds();
    status = solver.Solve(qp, sol);
    const double t1 = ThreadCpuSeconds();
    if (times.size() < times.capacity()) times.push_back(t1 - t0);
    benchmark::DoNotOptimize(sol.x.back().data());
    benchmark::ClobberMemory();
  }
  if (!Succeeded(status)) {
    state.SkipWithError(ToString(status));
    return;
  }
  std::sort(times.begin(), times.end());
  if (!times.empty()) {
    state.counters["us_median"] = 1e6 * times[times.size() / 2];
    state.counters["us_min"] = 1e6 * times.front();
  }
  const KktResidual res = ComputeKktResidual(qp, sol);
  state.counters["kkt_inf"] = std::max(res.stationarity, res.equality);
  state.counters["decoupled"] = solver.last_decoupled_inputs();
  state.counters["nx"] = qp.dims.nx.empty() ? 0 : qp.dims.nx[0];
  state.counters["nu"] = qp.dims.nu.empty() ? 0 : qp.dims.nu[0];
  state.counters["N"] = qp.dims.horizon();
}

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
  benchmark::Initialize(&argc, argv);  // removes the --benchmark_* flags; the rest are prefixes
  benchmark::AddCustomContext("build_type", CARAVAN_BUILD_TYPE);
  benchmark::AddCustomContext("cpu", caravan::CpuName());
  if (argc < 2) {
    std::cerr << "usage: qp_file_bench PREFIX... [--benchmark_* flags]  (PREFIX as written by "
                 "caravan run --export-qp K, e.g. build/qp_step30)\n";
    return 64;
  }
  // The QPs live as long as the benchmarks that read them.
  static std::vector<caravan::OcpQp> qps(static_cast<std::size_t>(argc - 1));
  for (int a = 1; a < argc; ++a) {
    const std::string prefix = argv[a];
    caravan::OcpQp& qp = qps[static_cast<std::size_t>(a - 1)];
    const std::string error = caravan::ImportQpMatrixMarket(prefix, qp);
    if (!error.empty()) {
      std::cerr << "qp_file_bench: " << error << '\n';
      return 1;
    }
    for (const bool eliminate : {true, false}) {
      std::string name = prefix;
      name.append(eliminate ? "/riccati" : "/riccati_all_coupled");
      benchmark::RegisterBenchmark(name.c_str(), [&qp, eliminate](benchmark::State& s) {
        caravan::SolveFile(s, qp, eliminate);
      })->Unit(benchmark::kMicrosecond);
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
