// The stage-wise QP type: sizes, status names, and the KKT residual and objective that the
// back-end tests rely on.
#include "caravan/qp/ocp_qp.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <limits>
#include <set>

#include "testing/qp_fixtures.hpp"

namespace caravan {
namespace {

using testing::ImposeOptimum;
using testing::RandomSolution;
using testing::VaryingDims;

TEST(OcpQpTest, ResizeGivesZeroBlocksOfTheStageSizes) {
  const OcpQpDims dims = VaryingDims();
  OcpQp qp;
  qp.Resize(dims);
  EXPECT_TRUE(CheckSizes(qp));
  EXPECT_EQ(qp.B[2].rows(), 6);
  EXPECT_EQ(qp.B[2].cols(), 4);
  EXPECT_EQ(qp.S[3].rows(), 3);
  EXPECT_EQ(qp.S[3].cols(), 6);
  EXPECT_EQ(qp.B[1].cols(), 0);
  EXPECT_EQ(qp.Q.size(), 5u);
  EXPECT_EQ(qp.x0.size(), 3);
  EXPECT_EQ(qp.A[3].norm(), 0.0);
  MakeRandomOcpQp(dims, 1, qp);
  EXPECT_GT(qp.A[3].norm(), 0.0);
  qp.SetZero();
  EXPECT_EQ(qp.A[3].norm() + qp.q[4].norm() + qp.x0.norm(), 0.0);
  EXPECT_TRUE(CheckSizes(qp));
}

TEST(OcpQpTest, DimsCountVariablesAndConstraints) {
  const OcpQpDims dims = VaryingDims();
  EXPECT_EQ(dims.horizon(), 4);
  EXPECT_EQ(dims.num_variables(), 3 + 5 + 2 + 6 + 4 + 2 + 0 + 4 + 3);
  EXPECT_EQ(dims.num_constraints(), 3 + 5 + 2 + 6 + 4);
  EXPECT_TRUE(dims.IsValid());
  OcpQpDims bad = dims;
  bad.nx.pop_back();
  EXPECT_FALSE(bad.IsValid());
  EXPECT_EQ(UniformDims(15, 52, 52).num_variables(), 16 * 52 + 15 * 52);
}

TEST(OcpQpTest, CheckSizesNamesTheOffendingBlock) {
  OcpQp qp;
  qp.Resize(VaryingDims());
  qp.B[2].resize(6, 3);
  std::string message;
  EXPECT_FALSE(CheckSizes(qp, &message));
  EXPECT_EQ(message, "B[2] is 6x3, expected 6x4");
  qp.Resize(VaryingDims());
  qp.x0.resize(7);
  EXPECT_FALSE(CheckSizes(qp, &message));
  EXPECT_EQ(message, "x0 is 7x1, expected 3x1");
  qp.Resize(VaryingDims());
  qp.q.pop_back();
  EXPECT_FALSE(CheckSizes(qp, &message));
  EXPECT_NE(message.find("block counts"), std::string::npos);
}

TEST(OcpQpTest, ToStringNamesEveryStatus) {
  std::set<std::string> names;
  for (QpStatus s : {QpStatus::kSuccess, QpStatus::kRegularized, QpStatus::kNotPositiveDefinite,
                     QpStatus::kNonFinite, QpStatus::kSizeMismatch}) {
    names.insert(ToString(s));
  }
  EXPECT_EQ(names.size(), 5u);
  EXPECT_EQ(names.count("unknown"), 0u);
  EXPECT_STREQ(ToString(QpStatus::kNonFinite), "non_finite");
  EXPECT_TRUE(Succeeded(QpStatus::kRegularized));
  EXPECT_FALSE(Succeeded(QpStatus::kNotPositiveDefinite));
}

TEST(OcpQpTest, SolutionResizeMatchesDims) {
  const OcpQpDims dims = VaryingDims();
  OcpQpSolution sol;
  EXPECT_FALSE(sol.HasDims(dims));
  sol.Resize(dims);
  EXPECT_TRUE(sol.HasDims(dims));
  EXPECT_EQ(sol.lam[3].size(), 6);
  EXPECT_EQ(sol.u[1].size(), 0);
  sol.u[2].resize(1);
  EXPECT_FALSE(sol.HasDims(dims));
}

TEST(OcpQpTest, KktResidualVanishesAtConstructedOptimumOnly) {
  const OcpQpDims dims = VaryingDims();
  OcpQp qp;
  MakeRandomOcpQp(dims, 2, qp);
  const OcpQpSolution star = RandomSolution(dims, 3);
  ImposeOptimum(star, qp);
  const KktResidual at_star = ComputeKktResidual(qp, star);
  EXPECT_LT(at_star.stationarity, 1e-12);
  EXPECT_LT(at_star.equality, 1e-12);

  // Each perturbation shows up in the part of the residual it belongs to.
  OcpQpSolution other = star;
  other.lam[2][1] += 1e-3;  // stationarity in x_1 and x_2
  EXPECT_GE(ComputeKktResidual(qp, other).stationarity, 0.999e-3);
  EXPECT_LT(ComputeKktResidual(qp, other).equality, 1e-12);
  other = star;
  other.x[0][0] += 1e-3;  // x_0 = x0 and the dynamics of stage 0
  EXPECT_GT(ComputeKktResidual(qp, other).equality, 0.9e-3);
  other = star;
  other.u[3][2] += 1e-3;
  EXPECT_GT(ComputeKktResidual(qp, other).stationarity, 1e-5);
  EXPECT_GT(ComputeKktResidual(qp, other).equality, 1e-6);
  // Inconsistent sizes are reported as infinite residuals.
  other = star;
  other.x.pop_back();
  EXPECT_EQ(ComputeKktResidual(qp, other).equality, std::numeric_limits<double>::infinity());
}

TEST(OcpQpTest, ObjectiveGrowsQuadraticallyAlongFeasibleDirectionsFromOptimum) {
  const OcpQpDims dims = VaryingDims();
  OcpQp qp;
  MakeRandomOcpQp(dims, 4, qp);
  const OcpQpSolution star = RandomSolution(dims, 5);
  ImposeOptimum(star, qp);
  const int N = dims.horizon();
  // A feasible direction: change the inputs and roll the homogeneous dynamics (dx_0 = 0).
  OcpQpSolution d = RandomSolution(dims, 6);
  d.x[0].setZero();
  for (int k = 0; k < N; ++k) d.x[k + 1] = qp.A[k] * d.x[k] + qp.B[k] * d.u[k];
  auto along = [&](double t) {
    OcpQpSolution s = star;
    for (int k = 0; k <= N; ++k) s.x[k] += t * d.x[k];
    for (int k = 0; k < N; ++k) s.u[k] += t * d.u[k];
    return s;
  };
  const double f0 = QpObjective(qp, star);
  const double f1 = QpObjective(qp, along(1.0)) - f0;
  const double fm = QpObjective(qp, along(-1.0)) - f0;
  const double f2 = QpObjective(qp, along(2.0)) - f0;
  EXPECT_GT(f1, 0.0);
  EXPECT_NEAR(fm, f1, 1e-9 * (1.0 + f1));  // no linear term at the optimum
  EXPECT_NEAR(f2, 4.0 * f1, 1e-9 * (1.0 + f1));
  // Only the lower triangles of Q and R count.
  OcpQp upper = qp;
  for (MatrixXd& Q : upper.Q) Q.triangularView<Eigen::StrictlyUpper>().setConstant(7.0);
  for (MatrixXd& R : upper.R) R.triangularView<Eigen::StrictlyUpper>().setConstant(-7.0);
  EXPECT_NEAR(QpObjective(upper, star), f0, 1e-12 * (1.0 + std::abs(f0)));
  EXPECT_LT(ComputeKktResidual(upper, star).stationarity, 1e-12);
}

TEST(OcpQpTest, RandomQpIsStrictlyConvexAndSeeded) {
  const OcpQpDims dims = UniformDims(3, 4, 3);
  OcpQp a, b, c;
  MakeRandomOcpQp(dims, 9, a);
  MakeRandomOcpQp(dims, 9, b);
  MakeRandomOcpQp(dims, 10, c);
  EXPECT_EQ(a.A[1], b.A[1]);
  EXPECT_NE(a.A[1], c.A[1]);
  for (int k = 0; k < 3; ++k) {
    MatrixXd H(7, 7);
    H << a.Q[k], a.S[k].transpose(), a.S[k], a.R[k];
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(H).eigenvalues().minCoeff(), 0.0);
  }
}

}  // namespace
}  // namespace caravan
