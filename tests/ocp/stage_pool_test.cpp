// The stage workers: every index runs exactly once per call, on a worker id in range, over many
// calls (the workers park and wake each time), and a pool without workers runs on the caller.
#include "caravan/ocp/stage_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace caravan {
namespace {

TEST(StagePool, EveryIndexRunsOnceOnAWorkerInRangeInEveryCall) {
  for (int workers : {0, 1, 3}) {
    SCOPED_TRACE(workers);
    StagePool pool(workers);
    EXPECT_EQ(pool.threads(), workers + 1);
    std::vector<std::atomic<int>> hits(61);
    std::atomic<int> bad_worker{0};
    std::vector<std::atomic<int>> by_worker(static_cast<size_t>(workers + 1));
    for (int call = 0; call < 200; ++call) {
      const int n = 1 + call % 61;
      auto task = [&](int i, int worker) {
        if (worker < 0 || worker > workers) ++bad_worker;
        hits[static_cast<size_t>(i)].fetch_add(1);
        if (worker >= 0 && worker <= workers) by_worker[static_cast<size_t>(worker)].fetch_add(1);
      };
      for (auto& h : hits) h = 0;
      pool.Run(n, task);
      for (int i = 0; i < 61; ++i) ASSERT_EQ(hits[static_cast<size_t>(i)].load(), i < n ? 1 : 0) << "call " << call;
    }
    EXPECT_EQ(bad_worker.load(), 0);
    int total = 0, calls = 0;
    for (auto& w : by_worker) total += w.load();
    for (int call = 0; call < 200; ++call) calls += 1 + call % 61;
    EXPECT_EQ(total, calls);
  }
}

TEST(StagePool, TheCallerSeesEveryWorkersWrites) {
  StagePool pool(1);
  std::vector<double> out(1000, 0.0);
  for (int call = 1; call <= 50; ++call) {
    auto task = [&](int i, int) { out[static_cast<size_t>(i)] = call * 1000.0 + i; };
    pool.Run(1000, task);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(out[static_cast<size_t>(i)], call * 1000.0 + i);
  }
}

}  // namespace
}  // namespace caravan
