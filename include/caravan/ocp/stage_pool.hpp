#pragma once
/// @file
/// A fixed set of worker threads that evaluate the stages of a problem in parallel (OcpSettings::threads).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace caravan {

/// `workers` threads besides the caller, started once and parked between calls. Run() hands out the
/// indices 0..n-1 one at a time to the caller and the workers and returns when all are done; nothing
/// is allocated per call. Which thread evaluates an index is not fixed, so a task must write only
/// its own outputs (and use the scratch of the worker id it is given) for results that do not depend
/// on the thread count.
class StagePool {
 public:
  /// Starts `workers` >= 0 threads (0: Run() runs everything on the caller).
  explicit StagePool(int workers);
  ~StagePool();
  StagePool(const StagePool&) = delete;
  StagePool& operator=(const StagePool&) = delete;

  /// Threads in all, the caller included.
  int threads() const { return static_cast<int>(threads_.size()) + 1; }

  /// Calls task(i, worker) for every i in [0, n), worker in [0, threads()) naming the calling thread
  /// (0: the caller). Not reentrant; one caller at a time.
  template <typename Task>
  void Run(int n, Task& task) {
    RunErased(n, [](void* ctx, int i, int worker) { (*static_cast<Task*>(ctx))(i, worker); }, &task);
  }

 private:
  using Fn = void (*)(void*, int, int);
  void RunErased(int n, Fn fn, void* ctx);
  void Work(int worker);
  void Drain(int worker);

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  std::uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  std::atomic<int> next_{0};
  int n_ = 0;
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
};

}  // namespace caravan
