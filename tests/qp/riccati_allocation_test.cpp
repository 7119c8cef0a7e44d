// RiccatiSolver::Solve allocates nothing after Setup() and one warm-up solve: global operator
// new/delete are replaced by counting versions, and so (with glibc) are malloc and friends, which
// Eigen's own allocations go through.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>

#include "caravan/qp/riccati.hpp"

#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

using caravan::testing::CountAllocations;

TEST(RiccatiAllocationTest, CounterSeesAllocations) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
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
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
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

// The decoupled inputs follow the contact schedule: their set changes from one QP to the next
// (here: a different swing foot per robot and stage, shifted by one stage between the QPs, as the
// MPC's horizon moves), and neither the set nor its size costs an allocation.
TEST(RiccatiAllocationTest, ChangingDecoupledInputsAllocateNothing) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  const int robots = 2, horizon = 10;
  OcpQp structure;
  MakeRandomTeamLikeOcpQp(robots, horizon, 3, structure);
  auto swing = [&](int shift, int feet_per_robot) {
    OcpQp qp = structure;
    for (int k = 0; k < horizon; ++k) {
      for (int i = 0; i < robots; ++i) {
        for (int s = 0; s < feet_per_robot; ++s) {
          const int foot = (k + i + shift + s) % 4;
          for (int j : {6 * robots + 20 * i + 3 * foot, 6 * robots + 20 * i + 12 + 2 * foot}) {
            qp.B[k].col(j).setZero();
            qp.S[k].row(j).setZero();
            qp.R[k].row(j).setZero();
            qp.R[k].col(j).setZero();
            qp.R[k](j, j) = 1.0;
          }
        }
      }
    }
    return qp;
  };
  const OcpQp first = swing(0, 1), second = swing(1, 2);
  RiccatiSolver solver;
  solver.Setup(structure.dims);
  ASSERT_TRUE(solver.SetSparsity(structure));
  OcpQpSolution sol;
  ASSERT_EQ(solver.Solve(first, sol), QpStatus::kSuccess);  // warm-up (sizes sol)
  const int decoupled_first = solver.last_decoupled_inputs();
  QpStatus status = QpStatus::kSizeMismatch;
  EXPECT_EQ(CountAllocations([&] { status = solver.Solve(second, sol); }), 0);
  EXPECT_EQ(status, QpStatus::kSuccess);
  const int decoupled_second = solver.last_decoupled_inputs();
  EXPECT_EQ(CountAllocations([&] { status = solver.Solve(first, sol); }), 0);
  EXPECT_EQ(status, QpStatus::kSuccess);
  EXPECT_EQ(decoupled_first, robots * horizon * 2);
  EXPECT_EQ(decoupled_second, 2 * decoupled_first);
}

}  // namespace
}  // namespace caravan
