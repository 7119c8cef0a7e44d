#pragma once
/// A global operator new that counts allocations while armed. Include in exactly one .cpp of a test
/// executable (it defines the replaceable global allocation functions).
#include <atomic>
#include <cstdlib>
#include <new>

namespace caravan::testing {
inline std::atomic<bool> g_count_allocations{false};
inline std::atomic<long> g_allocations{0};

/// Counts the allocations made while alive.
class AllocationCounter {
 public:
  AllocationCounter() {
    g_allocations = 0;
    g_count_allocations = true;
  }
  ~AllocationCounter() { g_count_allocations = false; }
  long count() const { return g_allocations.load(); }
};
}  // namespace caravan::testing

// noinline: GCC 12 otherwise pairs the inlined malloc and free and warns (-Wmismatched-new-delete).
[[gnu::noinline]] void* operator new(std::size_t size) {
  if (caravan::testing::g_count_allocations.load()) caravan::testing::g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
