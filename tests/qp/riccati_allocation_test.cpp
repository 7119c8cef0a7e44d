// RiccatiSolver::Solve allocates nothing after Setup() and one warm-up solve: global operator
// new/delete are replaced by counting versions, and so (with glibc) are malloc and friends, which
// Eigen's own allocations go through.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>

#include "caravan/qp/riccati.hpp"

#if defined(__GNUC__) && !defined(__clang__)
// The replacement operator delete frees what the replacement operator new got from malloc.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
void Count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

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

namespace caravan {
namespace {

// Allocations while `f` runs.
template <typename F>
long CountAllocations(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

TEST(RiccatiAllocationTest, CounterSeesAllocations) {
  // The counter can fail: it sees a vector's allocation and Eigen's.
  EXPECT_GE(CountAllocations([] { std::vector<double> v(100, 1.0); }), 1);
  EXPECT_GE(CountAllocations([] {
              MatrixXd m = MatrixXd::Random(30, 30);
              m(0, 0) += 1.0;
            }),
            1);
  EXPECT_GE(CountAllocations([] {
              void* p = Eigen::internal::aligned_malloc(1024);
              Eigen::internal::aligned_free(p);
            }),
            1);
}

struct Case {
  const char* name;
  OcpQpDims dims;
};

TEST(RiccatiAllocationTest, RiccatiSolveAllocatesNothingAfterWarmUp) {
  OcpQpDims varying;
  varying.nx = {3, 5, 2, 6, 6, 4, 1, 7, 3};
  varying.nu = {2, 0, 4, 3, 0, 5, 2, 1};
  const std::vector<Case> cases = {
      {"varying nx and nu", varying},
      {"two robots, N = 15", UniformDims(15, 52, 52)},
      {"four robots, N = 30", UniformDims(30, 92, 104)},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    OcpQp qp, other;
    MakeRandomOcpQp(c.dims, 1, qp);
    MakeRandomOcpQp(c.dims, 2, other);
    RiccatiSolver solver;
    solver.Setup(c.dims);
    OcpQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, sol), QpStatus::kSuccess);  // warm-up (sizes sol)
    QpStatus status = QpStatus::kSizeMismatch;
    EXPECT_EQ(CountAllocations([&] { status = solver.Solve(other, sol); }), 0);
    EXPECT_EQ(status, QpStatus::kSuccess);

    // With a sparsity pattern, and with data that violates it (dense fallback).
    for (MatrixXd& B : qp.B) B.topRows(B.rows() / 2).setZero();
    ASSERT_TRUE(solver.SetSparsity(qp));
    ASSERT_EQ(solver.Solve(qp, sol), QpStatus::kSuccess);
    EXPECT_EQ(CountAllocations([&] { status = solver.Solve(qp, sol); }), 0);
    EXPECT_EQ(status, QpStatus::kSuccess);
    EXPECT_EQ(CountAllocations([&] { status = solver.Solve(other, sol); }), 0);
    EXPECT_EQ(status, QpStatus::kSuccess);
    EXPECT_GT(solver.last_dense_fallbacks(), 0);

    // The failure paths allocate nothing either.
    OcpQp bad = other;
    bad.q.back()(0) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(CountAllocations([&] { status = solver.Solve(bad, sol); }), 0);
    EXPECT_EQ(status, QpStatus::kNonFinite);
    bad = other;
    const int k = c.dims.horizon() / 2;
    if (c.dims.nu[k] > 0) {
      bad.R[k] = -50.0 * MatrixXd::Identity(c.dims.nu[k], c.dims.nu[k]);
      bad.B[k] *= 1e-3;
      EXPECT_EQ(CountAllocations([&] { status = solver.Solve(bad, sol); }), 0);
      EXPECT_EQ(status, QpStatus::kRegularized);
    }
  }
}

}  // namespace
}  // namespace caravan
