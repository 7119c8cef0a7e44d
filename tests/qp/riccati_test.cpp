// The Riccati back-end against the sparse KKT reference, on QPs with and without a known optimum,
// and its status values (regularization, non-finite data, size mismatch).
#include "caravan/qp/riccati.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "caravan/qp/sparse_kkt.hpp"
#include "testing/qp_fixtures.hpp"

namespace caravan {
namespace {

using testing::ImposeOptimum;
using testing::RandomSolution;
using testing::VaryingDims;

// Stacked |a - b|_inf / max(1, |b|_inf) over x, u and lam.
double RelativeDifference(const OcpQpSolution& a, const OcpQpSolution& b) {
  double diff = 0.0, ref = 1.0;
  auto add = [&](const std::vector<VectorXd>& va, const std::vector<VectorXd>& vb) {
    for (std::size_t k = 0; k < va.size(); ++k) {
      if (va[k].size() == 0) continue;
      diff = std::max(diff, (va[k] - vb[k]).lpNorm<Eigen::Infinity>());
      ref = std::max(ref, vb[k].lpNorm<Eigen::Infinity>());
    }
  };
  add(a.x, b.x);
  add(a.u, b.u);
  add(a.lam, b.lam);
  return diff / ref;
}

// KKT residual divided by the size of the terms it sums: (1 + |data|_max)(1 + |sol|_max).
double ScaledKktResidual(const OcpQp& qp, const OcpQpSolution& sol) {
  double data = 0.0, z = 0.0;
  auto max_abs = [](const auto& blocks, double& m) {
    for (const auto& b : blocks) {
      if (b.size() > 0) m = std::max(m, b.cwiseAbs().maxCoeff());
    }
  };
  max_abs(qp.A, data);
  max_abs(qp.B, data);
  max_abs(qp.Q, data);
  max_abs(qp.R, data);
  max_abs(qp.S, data);
  max_abs(qp.q, data);
  max_abs(qp.r, data);
  max_abs(qp.b, data);
  max_abs(sol.x, z);
  max_abs(sol.u, z);
  max_abs(sol.lam, z);
  const KktResidual res = ComputeKktResidual(qp, sol);
  return std::max(res.stationarity, res.equality) / ((1.0 + data) * (1.0 + z));
}

struct Case {
  const char* name;
  OcpQpDims dims;
};

std::vector<Case> RandomCases() {
  std::vector<Case> cases;
  cases.push_back({"small uniform", UniformDims(5, 4, 3)});
  cases.push_back({"no stages", UniformDims(0, 3, 0)});
  cases.push_back({"one stage", UniformDims(1, 3, 2)});
  cases.push_back({"no inputs", UniformDims(6, 5, 0)});
  cases.push_back({"more inputs than states", UniformDims(7, 3, 8)});
  OcpQpDims varying;
  varying.nx = {3, 5, 2, 6, 6, 4, 1, 7, 3};
  varying.nu = {2, 0, 4, 3, 0, 5, 2, 1};
  cases.push_back({"varying nx and nu with nu = 0 stages", varying});
  cases.push_back({"two robots, N = 15", UniformDims(15, 52, 52)});
  return cases;
}

TEST(RiccatiTest, RiccatiMatchesSparseKktOnRandomStagewiseQp) {
  std::uint64_t seed = 1;
  for (const Case& c : RandomCases()) {
    for (int trial = 0; trial < 3; ++trial) {
      SCOPED_TRACE(std::string(c.name) + ", trial " + std::to_string(trial));
      OcpQp qp;
      MakeRandomOcpQp(c.dims, seed++, qp);
      RiccatiSolver riccati;
      SparseKktSolver sparse;
      riccati.Setup(c.dims);
      sparse.Setup(c.dims);
      OcpQpSolution a, b;
      ASSERT_EQ(riccati.Solve(qp, a), QpStatus::kSuccess);
      ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
      EXPECT_LE(RelativeDifference(a, b), 1e-8);
      EXPECT_EQ(riccati.last_regularization(), 0.0);
    }
  }
}

TEST(RiccatiTest, BothSolversHaveSmallKktResidualOnRandomStagewiseQp) {
  std::uint64_t seed = 100;
  for (const Case& c : RandomCases()) {
    SCOPED_TRACE(c.name);
    OcpQp qp;
    MakeRandomOcpQp(c.dims, seed++, qp);
    RiccatiSolver riccati;
    SparseKktSolver sparse;
    for (OcpQpSolver* solver : std::vector<OcpQpSolver*>{&riccati, &sparse}) {
      SCOPED_TRACE(solver->Name());
      solver->Setup(c.dims);
      OcpQpSolution sol;
      ASSERT_TRUE(Succeeded(solver->Solve(qp, sol)));
      EXPECT_LT(ScaledKktResidual(qp, sol), 1e-9);
      // The residual is not trivially small: a perturbed candidate fails it.
      sol.x.back()[0] += 1e-3;
      EXPECT_GT(ScaledKktResidual(qp, sol), 1e-7);
    }
  }
}

TEST(RiccatiTest, BothSolversFindOptimumKnownByConstruction) {
  std::uint64_t seed = 200;
  for (const Case& c : RandomCases()) {
    SCOPED_TRACE(c.name);
    OcpQp qp;
    MakeRandomOcpQp(c.dims, seed, qp);
    const OcpQpSolution star = RandomSolution(c.dims, static_cast<unsigned>(seed));
    ++seed;
    ImposeOptimum(star, qp);
    RiccatiSolver riccati;
    SparseKktSolver sparse;
    for (OcpQpSolver* solver : std::vector<OcpQpSolver*>{&riccati, &sparse}) {
      SCOPED_TRACE(solver->Name());
      solver->Setup(c.dims);
      OcpQpSolution sol;
      ASSERT_EQ(solver->Solve(qp, sol), QpStatus::kSuccess);
      EXPECT_LE(RelativeDifference(sol, star), 1e-8);
    }
  }
}

TEST(RiccatiTest, RiccatiMatchesSparseKktWithSingularStateCost) {
  // Q = 0 and S = 0 everywhere: the Hessian is only positive semidefinite, the reduced Hessian
  // (the R blocks) is positive definite, and P_k stays singular.
  for (const OcpQpDims& dims : {UniformDims(8, 6, 3), UniformDims(15, 52, 52)}) {
    OcpQp qp;
    MakeRandomOcpQp(dims, 150, qp);
    for (MatrixXd& Q : qp.Q) Q.setZero();
    for (MatrixXd& S : qp.S) S.setZero();
    RiccatiSolver riccati;
    SparseKktSolver sparse;
    riccati.Setup(dims);
    sparse.Setup(dims);
    OcpQpSolution a, b;
    ASSERT_EQ(riccati.Solve(qp, a), QpStatus::kSuccess);
    ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
    EXPECT_LE(RelativeDifference(a, b), 1e-8);
    EXPECT_LT(ScaledKktResidual(qp, a), 1e-9);
    EXPECT_LT(ScaledKktResidual(qp, b), 1e-9);
  }
}

TEST(RiccatiTest, RiccatiSolvesTheQpOfAnySymmetricQFromItsLowerTriangle) {
  OcpQp qp;
  MakeRandomOcpQp(UniformDims(4, 5, 3), 7, qp);
  RiccatiSolver riccati;
  riccati.Setup(qp.dims);
  OcpQpSolution reference, sol;
  ASSERT_EQ(riccati.Solve(qp, reference), QpStatus::kSuccess);
  for (MatrixXd& Q : qp.Q) Q.triangularView<Eigen::StrictlyUpper>().setConstant(1e3);
  for (MatrixXd& R : qp.R) R.triangularView<Eigen::StrictlyUpper>().setConstant(-1e3);
  ASSERT_EQ(riccati.Solve(qp, sol), QpStatus::kSuccess);
  EXPECT_LE(RelativeDifference(sol, reference), 1e-12);
}

// A QP whose stage-2 input Hessian is strongly indefinite and whose B_2 is tiny, so that
// G_2 = R_2 + B_2'P B_2 is not positive definite.
OcpQp IndefiniteQp() {
  OcpQp qp;
  MakeRandomOcpQp(UniformDims(5, 4, 3), 300, qp);
  qp.R[2] = -50.0 * MatrixXd::Identity(3, 3);
  qp.S[2].setZero();
  qp.B[2] *= 1e-3;
  return qp;
}

TEST(RiccatiTest, RiccatiRegularizesIndefiniteInputHessian) {
  const OcpQp qp = IndefiniteQp();
  RiccatiSolver riccati;
  riccati.Setup(qp.dims);
  OcpQpSolution sol;
  ASSERT_EQ(riccati.Solve(qp, sol), QpStatus::kRegularized);
  // The first multiple of 1e-9 * 10^j that makes -50 I + B'PB positive definite is 100.
  EXPECT_NEAR(riccati.last_regularization(), 100.0, 1e-6);
  // The regularized solution is the exact solution of the QP with R_2 + delta I.
  OcpQp shifted = qp;
  shifted.R[2].diagonal().array() += riccati.last_regularization();
  SparseKktSolver sparse;
  sparse.Setup(qp.dims);
  OcpQpSolution reference;
  ASSERT_EQ(sparse.Solve(shifted, reference), QpStatus::kSuccess);
  EXPECT_LE(RelativeDifference(sol, reference), 1e-8);
  // The sparse back-end recognizes that the original QP is not convex.
  EXPECT_EQ(sparse.Solve(qp, reference), QpStatus::kNotPositiveDefinite);
  // A later convex QP solves without regularization again.
  OcpQp convex;
  MakeRandomOcpQp(qp.dims, 301, convex);
  EXPECT_EQ(riccati.Solve(convex, sol), QpStatus::kSuccess);
  EXPECT_EQ(riccati.last_regularization(), 0.0);
}

TEST(RiccatiTest, RiccatiReportsNotPositiveDefiniteBeyondMaxRegularization) {
  const OcpQp qp = IndefiniteQp();
  RiccatiSettings settings;
  settings.max_regularization = 10.0;
  RiccatiSolver riccati(settings);
  riccati.Setup(qp.dims);
  OcpQpSolution sol;
  EXPECT_EQ(riccati.Solve(qp, sol), QpStatus::kNotPositiveDefinite);
}

TEST(RiccatiTest, NonFiniteDataGivesNonFiniteStatus) {
  const OcpQpDims dims = UniformDims(4, 4, 3);
  OcpQp clean;
  MakeRandomOcpQp(dims, 400, clean);
  const double values[] = {std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()};
  using Poison = void (*)(OcpQp&, double);
  const std::vector<std::pair<const char*, Poison>> poisons = {
      {"A", [](OcpQp& qp, double v) { qp.A[1](2, 3) = v; }},
      {"B", [](OcpQp& qp, double v) { qp.B[0](1, 2) = v; }},
      {"b", [](OcpQp& qp, double v) { qp.b[3](0) = v; }},
      {"Q", [](OcpQp& qp, double v) { qp.Q[2](1, 1) = v; }},
      {"Q_N", [](OcpQp& qp, double v) { qp.Q[4](3, 0) = v; }},
      {"S", [](OcpQp& qp, double v) { qp.S[1](0, 0) = v; }},
      {"R", [](OcpQp& qp, double v) { qp.R[3](2, 1) = v; }},
      {"q", [](OcpQp& qp, double v) { qp.q[0](2) = v; }},
      {"q_N", [](OcpQp& qp, double v) { qp.q[4](1) = v; }},
      {"r", [](OcpQp& qp, double v) { qp.r[2](0) = v; }},
      {"x0", [](OcpQp& qp, double v) { qp.x0(3) = v; }},
  };
  RiccatiSolver riccati;
  SparseKktSolver sparse;
  riccati.Setup(dims);
  sparse.Setup(dims);
  OcpQpSolution sol;
  ASSERT_EQ(riccati.Solve(clean, sol), QpStatus::kSuccess);
  for (const auto& [name, poison] : poisons) {
    for (double v : values) {
      SCOPED_TRACE(std::string(name) + " = " + std::to_string(v));
      OcpQp qp = clean;
      poison(qp, v);
      EXPECT_EQ(riccati.Solve(qp, sol), QpStatus::kNonFinite);
      EXPECT_EQ(sparse.Solve(qp, sol), QpStatus::kNonFinite);
    }
  }
  // Finite data whose solution overflows.
  OcpQp huge = clean;
  huge.x0.setConstant(1e300);
  huge.A[0] *= 1e300;
  EXPECT_EQ(riccati.Solve(huge, sol), QpStatus::kNonFinite);
}

TEST(RiccatiTest, MismatchedSizesGiveSizeMismatchStatus) {
  const OcpQpDims dims = UniformDims(4, 4, 3);
  OcpQp clean;
  MakeRandomOcpQp(dims, 500, clean);
  RiccatiSolver riccati;
  SparseKktSolver sparse;
  OcpQpSolution sol;
  // Before Setup.
  EXPECT_EQ(riccati.Solve(clean, sol), QpStatus::kSizeMismatch);
  riccati.Setup(dims);
  sparse.Setup(dims);
  ASSERT_EQ(riccati.Solve(clean, sol), QpStatus::kSuccess);
  using Break = void (*)(OcpQp&);
  const std::vector<std::pair<const char*, Break>> breaks = {
      {"A", [](OcpQp& qp) { qp.A[1].resize(4, 5); }},
      {"B", [](OcpQp& qp) { qp.B[2].resize(3, 3); }},
      {"R", [](OcpQp& qp) { qp.R[0].resize(2, 2); }},
      {"q", [](OcpQp& qp) { qp.q[4].resize(2); }},
      {"x0", [](OcpQp& qp) { qp.x0.resize(5); }},
      {"missing stage", [](OcpQp& qp) { qp.A.pop_back(); }},
      {"other dims", [](OcpQp& qp) { MakeRandomOcpQp(UniformDims(4, 4, 2), 1, qp); }},
  };
  for (const auto& [name, brk] : breaks) {
    SCOPED_TRACE(name);
    OcpQp qp = clean;
    brk(qp);
    EXPECT_EQ(riccati.Solve(qp, sol), QpStatus::kSizeMismatch);
    EXPECT_EQ(sparse.Solve(qp, sol), QpStatus::kSizeMismatch);
  }
  // A solution of the wrong size is resized, not rejected.
  OcpQpSolution wrong;
  wrong.Resize(UniformDims(2, 1, 1));
  EXPECT_EQ(riccati.Solve(clean, wrong), QpStatus::kSuccess);
  EXPECT_TRUE(wrong.HasDims(dims));
}

// A Caravan-like block-sparse QP (see MakeRandomTeamLikeOcpQp).
OcpQp StructuredQp(int robots, int horizon, std::uint64_t seed) {
  OcpQp qp;
  MakeRandomTeamLikeOcpQp(robots, horizon, seed, qp);
  return qp;
}

TEST(RiccatiTest, SparsityPatternCoversStructureAndGivesTheDenseSolution) {
  const OcpQp qp = StructuredQp(2, 6, 600);
  const StageSparsity pattern = AnalyzeStageSparsity(qp.B[0], qp.A[0]);
  EXPECT_TRUE(SparsityCovers(pattern, qp.B[0], qp.A[0]));
  EXPECT_GT(pattern.blocks.size(), 2u);  // more than the dense B|A split
  // A dense A is not covered.
  OcpQp dense_qp;
  MakeRandomOcpQp(qp.dims, 601, dense_qp);
  EXPECT_FALSE(SparsityCovers(pattern, dense_qp.B[0], dense_qp.A[0]));

  RiccatiSolver dense, sparse;
  dense.Setup(qp.dims);
  sparse.Setup(qp.dims);
  ASSERT_TRUE(sparse.SetSparsity(qp));
  OcpQpSolution a, b;
  ASSERT_EQ(dense.Solve(qp, a), QpStatus::kSuccess);
  ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
  EXPECT_EQ(sparse.last_dense_fallbacks(), 0);
  EXPECT_LE(RelativeDifference(b, a), 1e-11);
  EXPECT_LT(ScaledKktResidual(qp, b), 1e-9);

  // Data outside the pattern: that stage falls back to the dense products, still exact.
  OcpQp outside = qp;
  outside.A[3](0, 40) = 0.3;
  outside.B[1](45, 0) = -0.2;
  ASSERT_EQ(dense.Solve(outside, a), QpStatus::kSuccess);
  ASSERT_EQ(sparse.Solve(outside, b), QpStatus::kSuccess);
  EXPECT_EQ(sparse.last_dense_fallbacks(), 2);
  EXPECT_LE(RelativeDifference(b, a), 1e-11);
  // NaN outside the pattern is still found.
  outside.A[2](0, 40) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(sparse.Solve(outside, b), QpStatus::kNonFinite);

  sparse.ClearSparsity();
  EXPECT_EQ(sparse.sparsity()[0], DenseStageSparsity(qp.dims.nx[1], qp.dims.nu[0], qp.dims.nx[0]));
  // A QP of other dims is refused.
  EXPECT_FALSE(sparse.SetSparsity(StructuredQp(1, 6, 602)));
}

TEST(RiccatiTest, SparsityPatternOfVaryingStagesWithZeroColumns) {
  const OcpQpDims dims = VaryingDims();
  OcpQp qp;
  MakeRandomOcpQp(dims, 700, qp);
  qp.B[2].col(1).setZero();   // an input that acts on nothing
  qp.A[0].col(2).setZero();   // a state that acts on nothing
  qp.B[3].topRows(3).setZero();
  RiccatiSolver dense, sparse;
  dense.Setup(dims);
  sparse.Setup(dims);
  ASSERT_TRUE(sparse.SetSparsity(qp));
  OcpQpSolution a, b;
  ASSERT_EQ(dense.Solve(qp, a), QpStatus::kSuccess);
  ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
  EXPECT_EQ(sparse.last_dense_fallbacks(), 0);
  EXPECT_LE(RelativeDifference(b, a), 1e-12);
}

// ---- Decoupled-input elimination ----------------------------------------------------------------

// Makes input j of stage k decoupled: zero column of B_k, zero row of S_k, zero row and column of
// R_k off the diagonal (both triangles), R_jj = rjj.
void Decouple(OcpQp& qp, int k, int j, double rjj) {
  qp.B[k].col(j).setZero();
  qp.S[k].row(j).setZero();
  qp.R[k].row(j).setZero();
  qp.R[k].col(j).setZero();
  qp.R[k](j, j) = rjj;
}

// Decouples a different set of inputs at every stage (seeded): none at one stage, all at another,
// the first and the last input, and random ones elsewhere. Returns how many.
int DecoupleVaryingInputs(OcpQp& qp, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  int count = 0;
  for (int k = 0; k < qp.dims.horizon(); ++k) {
    const int m = qp.dims.nu[k];
    for (int j = 0; j < m; ++j) {
      bool pick = false;
      switch (k % 4) {
        case 0: pick = false; break;                    // none
        case 1: pick = true; break;                     // all
        case 2: pick = j == 0 || j == m - 1; break;     // the ends
        default: pick = uniform(rng) < 0.5; break;      // random
      }
      if (!pick) continue;
      Decouple(qp, k, j, 0.5 + uniform(rng));
      ++count;
    }
  }
  return count;
}

RiccatiSettings AllCoupled() {
  RiccatiSettings s;
  s.eliminate_decoupled_inputs = false;
  return s;
}

TEST(RiccatiTest, RiccatiWithDecoupledInputsMatchesSparseKktAndTheAllCoupledRecursion) {
  std::uint64_t seed = 800;
  std::vector<Case> cases = RandomCases();
  cases.push_back({"four robots, N = 6", UniformDims(6, 92, 104)});
  for (const Case& c : cases) {
    for (int trial = 0; trial < 2; ++trial) {
      SCOPED_TRACE(std::string(c.name) + ", trial " + std::to_string(trial));
      OcpQp qp;
      MakeRandomOcpQp(c.dims, seed, qp);
      const int decoupled = DecoupleVaryingInputs(qp, seed++);
      RiccatiSolver riccati, reference(AllCoupled());
      SparseKktSolver sparse;
      riccati.Setup(c.dims);
      reference.Setup(c.dims);
      sparse.Setup(c.dims);
      OcpQpSolution a, ref, b;
      ASSERT_EQ(riccati.Solve(qp, a), QpStatus::kSuccess);
      ASSERT_EQ(reference.Solve(qp, ref), QpStatus::kSuccess);
      ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
      EXPECT_EQ(riccati.last_decoupled_inputs(), decoupled);
      EXPECT_EQ(reference.last_decoupled_inputs(), 0);
      EXPECT_LE(RelativeDifference(a, b), 1e-8);
      EXPECT_LE(RelativeDifference(a, ref), 1e-10);
      EXPECT_LT(ScaledKktResidual(qp, a), 1e-9);
    }
  }
}

// Caravan's block pattern (set from the structure, before the inputs are decoupled, as the SQP
// does): the decoupled columns stay inside the pattern and the set changes from stage to stage.
TEST(RiccatiTest, RiccatiWithDecoupledInputsInsideTheSparsityPatternMatchesSparseKkt) {
  for (int robots : {1, 3}) {
    SCOPED_TRACE(robots);
    const OcpQp structure = StructuredQp(robots, 8, 900 + robots);
    OcpQp qp = structure;
    // Swing feet: the forces of one foot per robot (3 inputs) and its landing inputs (2), a
    // different foot at every stage; and at stage 5 an input that is not a force at all.
    int decoupled = 0;
    for (int k = 0; k < qp.dims.horizon(); ++k) {
      for (int i = 0; i < robots; ++i) {
        const int grf = 6 * robots + 20 * i, foot = (k + i) % 4;
        for (int a = 0; a < 3; ++a) Decouple(qp, k, grf + 3 * foot + a, 1e-3 + 0.1 * a);
        for (int a = 0; a < 2; ++a) Decouple(qp, k, grf + 12 + 2 * foot + a, 2.0);
        decoupled += 5;
      }
    }
    Decouple(qp, 5, 0, 3.0);
    ++decoupled;
    RiccatiSolver riccati, reference(AllCoupled());
    SparseKktSolver sparse;
    riccati.Setup(qp.dims);
    reference.Setup(qp.dims);
    sparse.Setup(qp.dims);
    ASSERT_TRUE(riccati.SetSparsity(structure));
    ASSERT_TRUE(reference.SetSparsity(structure));
    OcpQpSolution a, ref, b;
    ASSERT_EQ(riccati.Solve(qp, a), QpStatus::kSuccess);
    ASSERT_EQ(reference.Solve(qp, ref), QpStatus::kSuccess);
    ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
    EXPECT_EQ(riccati.last_dense_fallbacks(), 0);
    EXPECT_EQ(riccati.last_decoupled_inputs(), decoupled);
    EXPECT_LE(RelativeDifference(a, b), 1e-8);
    EXPECT_LE(RelativeDifference(a, ref), 1e-10);
    // Data outside the pattern at a stage with decoupled inputs: dense fallback, still exact.
    qp.A[3](0, qp.dims.nx[0] - 1) += 0.3;
    ASSERT_EQ(riccati.Solve(qp, a), QpStatus::kSuccess);
    ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
    EXPECT_EQ(riccati.last_dense_fallbacks(), 1);
    EXPECT_EQ(riccati.last_decoupled_inputs(), decoupled);
    EXPECT_LE(RelativeDifference(a, b), 1e-8);
  }
}

// An input is decoupled only when all of B column, S row and R off-diagonals are zero: one nonzero
// (in either triangle of R) keeps it in the factorization, and the solution stays exact.
TEST(RiccatiTest, OneNonzeroCouplingKeepsAnInputInTheFactorization) {
  OcpQp base;
  MakeRandomOcpQp(UniformDims(3, 4, 3), 950, base);
  for (int k = 0; k < 3; ++k) Decouple(base, k, 1, 2.0);
  using Couple = void (*)(OcpQp&);
  const std::vector<std::pair<const char*, Couple>> couplings = {
      {"none", [](OcpQp&) {}},
      {"B", [](OcpQp& qp) { qp.B[1](3, 1) = 1e-300; }},
      {"S", [](OcpQp& qp) { qp.S[1](1, 2) = -0.3; }},
      {"R below the diagonal", [](OcpQp& qp) { qp.R[1](2, 1) = qp.R[1](1, 2) = 0.2; }},
      {"R left of the diagonal (lower triangle only)", [](OcpQp& qp) { qp.R[1](1, 0) = 0.2; }},
      {"R above the diagonal (upper triangle only)", [](OcpQp& qp) { qp.R[1](0, 1) = 0.2; }},
      {"R_jj not positive", [](OcpQp& qp) { qp.R[1](1, 1) = 0.0; }},
  };
  for (const auto& [name, couple] : couplings) {
    SCOPED_TRACE(name);
    OcpQp qp = base;
    couple(qp);
    RiccatiSolver riccati;
    SparseKktSolver sparse;
    riccati.Setup(qp.dims);
    sparse.Setup(qp.dims);
    OcpQpSolution a, b;
    const QpStatus status = riccati.Solve(qp, a);
    const bool none = std::string(name) == "none";
    EXPECT_EQ(riccati.last_decoupled_inputs(), none ? 3 : 2);
    if (std::string(name).rfind("R_jj", 0) == 0) continue;  // semidefinite: not compared
    ASSERT_EQ(status, QpStatus::kSuccess);
    ASSERT_EQ(sparse.Solve(qp, b), QpStatus::kSuccess);
    EXPECT_LE(RelativeDifference(a, b), 1e-8);
  }
}

// Regularization with decoupled inputs: the solution is that of R + delta I at the regularized
// stage, the decoupled inputs included (u_j = -r_j / (R_jj + delta)), with the same delta as the
// all-coupled recursion.
TEST(RiccatiTest, RegularizedStageWithDecoupledInputsSolvesTheShiftedQp) {
  OcpQp qp = IndefiniteQp();
  Decouple(qp, 2, 0, 2.0);
  Decouple(qp, 2, 2, 0.7);
  Decouple(qp, 1, 1, 0.4);
  RiccatiSolver riccati, reference(AllCoupled());
  riccati.Setup(qp.dims);
  reference.Setup(qp.dims);
  OcpQpSolution sol, ref;
  ASSERT_EQ(riccati.Solve(qp, sol), QpStatus::kRegularized);
  ASSERT_EQ(reference.Solve(qp, ref), QpStatus::kRegularized);
  EXPECT_EQ(riccati.last_decoupled_inputs(), 3);
  EXPECT_EQ(riccati.last_regularization(), reference.last_regularization());
  OcpQp shifted = qp;
  shifted.R[2].diagonal().array() += riccati.last_regularization();
  SparseKktSolver sparse;
  sparse.Setup(qp.dims);
  OcpQpSolution b;
  ASSERT_EQ(sparse.Solve(shifted, b), QpStatus::kSuccess);
  EXPECT_LE(RelativeDifference(sol, b), 1e-8);
  EXPECT_LE(RelativeDifference(sol, ref), 1e-10);
}

// A NaN or Inf anywhere in a decoupled input's data (or in what would have decoupled it) still
// gives kNonFinite: the closed form never turns it into a plan.
TEST(RiccatiTest, NonFiniteDataOfDecoupledInputsGivesNonFiniteStatus) {
  OcpQp clean;
  MakeRandomOcpQp(UniformDims(4, 5, 4), 960, clean);
  for (int k = 0; k < 4; ++k) Decouple(clean, k, 2, 1.5);
  const double values[] = {std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  using Poison = void (*)(OcpQp&, double);
  const std::vector<std::pair<const char*, Poison>> poisons = {
      {"r_j", [](OcpQp& qp, double v) { qp.r[1](2) = v; }},
      {"R_jj", [](OcpQp& qp, double v) { qp.R[1](2, 2) = v; }},
      {"R_jj at stage 0", [](OcpQp& qp, double v) { qp.R[0](2, 2) = v; }},
      {"R below", [](OcpQp& qp, double v) { qp.R[2](3, 2) = v; }},
      {"R left", [](OcpQp& qp, double v) { qp.R[2](2, 0) = v; }},
      {"B column", [](OcpQp& qp, double v) { qp.B[3](4, 2) = v; }},
      {"S row", [](OcpQp& qp, double v) { qp.S[1](2, 4) = v; }},
  };
  RiccatiSolver riccati;
  riccati.Setup(clean.dims);
  OcpQpSolution sol;
  ASSERT_EQ(riccati.Solve(clean, sol), QpStatus::kSuccess);
  ASSERT_EQ(riccati.last_decoupled_inputs(), 4);
  for (const auto& [name, poison] : poisons) {
    for (double v : values) {
      SCOPED_TRACE(std::string(name) + " = " + std::to_string(v));
      OcpQp qp = clean;
      poison(qp, v);
      EXPECT_EQ(riccati.Solve(qp, sol), QpStatus::kNonFinite);
    }
  }
}

}  // namespace
}  // namespace caravan
