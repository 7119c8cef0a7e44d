#pragma once
/// Counting replacements of the global allocation functions -- operator new/delete and, with glibc,
/// malloc and friends (Eigen's own allocations go through them) -- for the tests that prove a hot
/// path allocates nothing. Include in exactly one .cpp of a test executable: it defines them.
#include <atomic>
#include <cstdlib>
#include <new>

// AddressSanitizer replaces malloc and operator new itself: under it, nothing here is defined and the
// tests that count allocations skip (CARAVAN_REQUIRE_ALLOCATION_COUNTING).
#if defined(__SANITIZE_ADDRESS__)
#define CARAVAN_COUNTING_ALLOCATOR 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CARAVAN_COUNTING_ALLOCATOR 0
#endif
#endif
#ifndef CARAVAN_COUNTING_ALLOCATOR
#define CARAVAN_COUNTING_ALLOCATOR 1
#endif

/// First in a test that counts allocations: skips it where they cannot be counted.
#define CARAVAN_REQUIRE_ALLOCATION_COUNTING()                                                  \
  do {                                                                                         \
    if (!CARAVAN_COUNTING_ALLOCATOR) GTEST_SKIP() << "allocations are not counted under AddressSanitizer"; \
  } while (0)

namespace caravan::testing {
inline std::atomic<long> g_allocations{0};

/// Allocations (operator new and C allocator calls) made by this process so far.
inline long AllocationCount() { return g_allocations.load(std::memory_order_relaxed); }

/// Counts the allocations made while alive.
class AllocationCounter {
 public:
  AllocationCounter() : start_(AllocationCount()) {}
  long count() const { return AllocationCount() - start_; }

 private:
  long start_;
};

/// Allocations while `f` runs.
template <typename F>
long CountAllocations(F&& f) {
  const AllocationCounter counter;
  f();
  return counter.count();
}
}  // namespace caravan::testing

#if CARAVAN_COUNTING_ALLOCATOR
namespace {
inline void Count() { caravan::testing::g_allocations.fetch_add(1, std::memory_order_relaxed); }
}  // namespace

#if defined(__GNUC__) && !defined(__clang__)
// The replacement operator delete frees what the replacement operator new got from malloc.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t size) {
  Count();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  Count();
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return operator new(size, std::nothrow);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#if defined(__GLIBC__)
// Interpose the C allocator; operator new above counts itself, so malloc counts only when called
// directly (Eigen's aligned_malloc) -- the counter cannot tell the two apart, which is fine.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  Count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  Count();
  return __libc_realloc(p, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  Count();
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  Count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  Count();
  *out = __libc_memalign(alignment, size);
  return *out == nullptr ? 12 /* ENOMEM */ : 0;
}
}
#endif
#endif  // CARAVAN_COUNTING_ALLOCATOR
