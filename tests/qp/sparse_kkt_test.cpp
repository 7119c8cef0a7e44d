// The flattened QP, its Matrix Market export, and the sparse KKT back-end's own properties.
#include "caravan/qp/sparse_kkt.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include <unistd.h>

#include "caravan/qp/riccati.hpp"
#include "testing/qp_fixtures.hpp"

namespace caravan {
namespace {

using testing::RandomSolution;
using testing::VaryingDims;

// z = [x_0, u_0, ..., x_N] and y = [lam_0, ..., lam_N] of a stage-wise solution.
void Flatten(const SparseQp& sp, const OcpQpSolution& sol, VectorXd& z, VectorXd& y) {
  z.setZero(sp.H.rows());
  y.setZero(sp.E.rows());
  for (std::size_t k = 0; k < sol.x.size(); ++k) {
    z.segment(sp.x_offset[k], sol.x[k].size()) = sol.x[k];
    y.segment(sp.row_offset[k], sol.lam[k].size()) = sol.lam[k];
  }
  for (std::size_t k = 0; k < sol.u.size(); ++k) z.segment(sp.u_offset[k], sol.u[k].size()) = sol.u[k];
}

TEST(SparseKktTest, FlatQpHasTheStagewiseObjectiveAndConstraints) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 1, qp);
  SparseQp sp;
  BuildSparseQp(qp, sp);
  ASSERT_EQ(sp.H.rows(), qp.dims.num_variables());
  ASSERT_EQ(sp.E.rows(), qp.dims.num_constraints());
  EXPECT_EQ(sp.x_offset, (std::vector<int>{0, 5, 10, 16, 25}));
  EXPECT_EQ(sp.u_offset, (std::vector<int>{3, 10, 12, 22}));
  EXPECT_EQ(MatrixXd(sp.H), MatrixXd(sp.H).transpose());
  const OcpQpSolution s = RandomSolution(qp.dims, 2);
  VectorXd z, y;
  Flatten(sp, s, z, y);
  EXPECT_NEAR(0.5 * z.dot(sp.H * z) + sp.g.dot(z), QpObjective(qp, s), 1e-11);
  // E z - e stacks x0 - x_0 and the dynamics defects A x + B u + b - x_{k+1}.
  const VectorXd defect = sp.E * z - sp.e;
  EXPECT_LT((defect.head(3) - (qp.x0 - s.x[0])).norm(), 1e-13);
  for (int k = 0; k < qp.dims.horizon(); ++k) {
    const VectorXd expected = qp.A[k] * s.x[k] + qp.B[k] * s.u[k] + qp.b[k] - s.x[k + 1];
    EXPECT_LT((defect.segment(sp.row_offset[k + 1], qp.dims.nx[k + 1]) - expected).norm(), 1e-12);
  }
}

TEST(SparseKktTest, RiccatiMultipliersSatisfyTheFlatKktConditions) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 3, qp);
  RiccatiSolver riccati;
  riccati.Setup(qp.dims);
  OcpQpSolution sol;
  ASSERT_EQ(riccati.Solve(qp, sol), QpStatus::kSuccess);
  SparseQp sp;
  BuildSparseQp(qp, sp);
  VectorXd z, y;
  Flatten(sp, sol, z, y);
  // H z + g + E'y = 0 with y the stacked lam: one multiplier convention for both forms.
  EXPECT_LT((sp.H * z + sp.g + sp.E.transpose() * y).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_LT((sp.E * z - sp.e).lpNorm<Eigen::Infinity>(), 1e-10);
  // The opposite sign does not.
  EXPECT_GT((sp.H * z + sp.g - sp.E.transpose() * y).lpNorm<Eigen::Infinity>(), 1e-3);
}

TEST(SparseKktTest, SparseKktRefinesToTheUnregularizedSolution) {
  OcpQp qp;
  MakeRandomOcpQp(UniformDims(10, 20, 15), 4, qp);
  SparseKktSettings loose;
  loose.primal_regularization = loose.dual_regularization = 1e-5;
  loose.max_refinement_steps = 0;
  SparseKktSettings refined = loose;
  refined.max_refinement_steps = 30;
  SparseKktSolver a(loose), b(refined);
  a.Setup(qp.dims);
  b.Setup(qp.dims);
  OcpQpSolution sa, sb;
  ASSERT_EQ(a.Solve(qp, sa), QpStatus::kSuccess);
  ASSERT_EQ(b.Solve(qp, sb), QpStatus::kSuccess);
  // Without refinement the regularization shows; with it the residual reaches the rounding level.
  EXPECT_GT(a.last_residual(), 1e-9);
  EXPECT_LT(b.last_residual(), 1e-11);
  EXPECT_GT(b.last_refinement_steps(), 0);
  const KktResidual res = ComputeKktResidual(qp, sb);
  EXPECT_LT(std::max(res.stationarity, res.equality), 1e-10);
}

TEST(SparseKktTest, SparseKktRejectsNonConvexQp) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 5, qp);
  qp.R[2] = -10.0 * MatrixXd::Identity(4, 4);
  qp.S[2].setZero();
  qp.B[2] *= 1e-3;
  SparseKktSolver solver;
  solver.Setup(qp.dims);
  OcpQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, sol), QpStatus::kNotPositiveDefinite);
  MakeRandomOcpQp(VaryingDims(), 5, qp);
  EXPECT_EQ(solver.Solve(qp, sol), QpStatus::kSuccess);
}

// --- Matrix Market round trip -------------------------------------------------------------------

struct Market {
  std::string header;
  int rows = 0, cols = 0;
  MatrixXd dense;
  long entries = 0;
};

// Reads the coordinate ("i j v", 1-based) and array (column-major values) real general formats.
bool ReadMarket(const std::string& path, Market& out) {
  std::ifstream in(path);
  if (!std::getline(in, out.header)) return false;
  std::string line;
  while (std::getline(in, line) && !line.empty() && line[0] == '%') {
  }
  std::istringstream size_line(line);
  const bool coordinate = out.header.find("coordinate") != std::string::npos;
  long nnz = 0;
  size_line >> out.rows >> out.cols;
  if (coordinate) size_line >> nnz;
  if (!size_line) return false;
  out.dense = MatrixXd::Zero(out.rows, out.cols);
  if (coordinate) {
    int i = 0, j = 0;
    double v = 0.0;
    while (in >> i >> j >> v) {
      if (i < 1 || j < 1 || i > out.rows || j > out.cols) return false;
      out.dense(i - 1, j - 1) = v;
      ++out.entries;
    }
    return out.entries == nnz;
  }
  for (int j = 0; j < out.cols; ++j) {
    for (int i = 0; i < out.rows; ++i) {
      if (!(in >> out.dense(i, j))) return false;
      ++out.entries;
    }
  }
  double extra;
  return !(in >> extra);
}

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("caravan_qp_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(SparseKktTest, ExportQpMatrixMarketWritesFilesThatParseBack) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 6, qp);
  // An exact zero in A_1 (nx[2] x nx[1] = 2 x 5), which the export does not store.
  const int zero_row = 1, zero_col = 3;
  ASSERT_LT(zero_row, qp.A[1].rows());
  ASSERT_LT(zero_col, qp.A[1].cols());
  qp.A[1](zero_row, zero_col) = 0.0;
  const auto dir = TempDir("export");
  const std::string prefix = (dir / "qp").string();
  ASSERT_EQ(ExportQpMatrixMarket(qp, prefix), "");
  SparseQp sp;
  BuildSparseQp(qp, sp);

  Market H, g, E, e;
  ASSERT_TRUE(ReadMarket(prefix + "_H.mtx", H));
  ASSERT_TRUE(ReadMarket(prefix + "_g.mtx", g));
  ASSERT_TRUE(ReadMarket(prefix + "_E.mtx", E));
  ASSERT_TRUE(ReadMarket(prefix + "_e.mtx", e));
  EXPECT_EQ(H.header, "%%MatrixMarket matrix coordinate real general");
  EXPECT_EQ(g.header, "%%MatrixMarket matrix array real general");
  // 17 significant digits: the values come back bit for bit.
  EXPECT_EQ(H.dense, MatrixXd(sp.H));
  EXPECT_EQ(H.entries, sp.H.nonZeros());
  EXPECT_EQ(E.dense, MatrixXd(sp.E));
  EXPECT_EQ(E.entries, sp.E.nonZeros());
  EXPECT_EQ(g.dense, MatrixXd(sp.g));
  EXPECT_EQ(e.dense, MatrixXd(sp.e));
  EXPECT_EQ(E.dense(sp.row_offset[2] + zero_row, sp.x_offset[1] + zero_col), 0.0);
  EXPECT_EQ(E.entries, (E.dense.array() != 0.0).count());  // no zero among the stored entries

  std::ifstream json_file(prefix + ".json");
  const nlohmann::json meta = nlohmann::json::parse(json_file, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(meta.is_discarded());
  EXPECT_EQ(meta["horizon"], 4);
  EXPECT_EQ(meta["nx"].get<std::vector<int>>(), qp.dims.nx);
  EXPECT_EQ(meta["nu"].get<std::vector<int>>(), qp.dims.nu);
  EXPECT_EQ(meta["x_offset"].get<std::vector<int>>(), sp.x_offset);
  EXPECT_EQ(meta["u_offset"].get<std::vector<int>>(), sp.u_offset);
  EXPECT_EQ(meta["variable_order"], "x0,u0,x1,u1,...,xN");
  EXPECT_EQ(meta["constraint_order"], "x0 = x0_meas, then dynamics k=0..N-1");
  std::filesystem::remove_all(dir);
}

// The import gives back the exported QP bit for bit (lower triangles of Q and R: the export
// symmetrizes them), and names the file it cannot read.
TEST(SparseKktTest, ImportQpMatrixMarketReadsBackWhatExportWrote) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 8, qp);
  qp.B[2].col(1).setZero();
  const auto dir = TempDir("import");
  const std::string prefix = (dir / "qp").string();
  ASSERT_EQ(ExportQpMatrixMarket(qp, prefix), "");
  OcpQp back;
  ASSERT_EQ(ImportQpMatrixMarket(prefix, back), "");
  ASSERT_EQ(back.dims, qp.dims);
  const int N = qp.dims.horizon();
  for (int k = 0; k <= N; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(MatrixXd(back.Q[k].triangularView<Eigen::Lower>()), MatrixXd(qp.Q[k].triangularView<Eigen::Lower>()));
    EXPECT_EQ(back.q[k], qp.q[k]);
    if (k == N) break;
    EXPECT_EQ(back.A[k], qp.A[k]);
    EXPECT_EQ(back.B[k], qp.B[k]);
    EXPECT_EQ(back.b[k], qp.b[k]);
    EXPECT_EQ(back.S[k], qp.S[k]);
    EXPECT_EQ(MatrixXd(back.R[k].triangularView<Eigen::Lower>()), MatrixXd(qp.R[k].triangularView<Eigen::Lower>()));
    EXPECT_EQ(back.r[k], qp.r[k]);
  }
  EXPECT_EQ(back.x0, qp.x0);

  EXPECT_EQ(ImportQpMatrixMarket((dir / "missing").string(), back), "cannot open " + (dir / "missing").string() + ".json");
  {
    std::ofstream broken(prefix + "_E.mtx");
    broken << "%%MatrixMarket matrix coordinate real general\n3 3 5\n1 1 -1\n";
  }
  EXPECT_NE(ImportQpMatrixMarket(prefix, back).find("_E.mtx"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(SparseKktTest, ExportQpMatrixMarketReportsErrors) {
  OcpQp qp;
  MakeRandomOcpQp(VaryingDims(), 7, qp);
  EXPECT_EQ(ExportQpMatrixMarket(qp, "/nonexistent_caravan_dir/qp"),
            std::string("cannot write /nonexistent_caravan_dir/qp_H.mtx: ") + std::strerror(ENOENT));
  // A write that fails after the file opened (a full disk; /dev/full fails every write with ENOSPC)
  // is reported too, naming the file, whichever of the five it is.
  if (std::filesystem::exists("/dev/full")) {
    for (const char* file : {"_H.mtx", "_g.mtx", "_E.mtx", "_e.mtx", ".json"}) {
      SCOPED_TRACE(file);
      const auto dir = TempDir(std::string("full") + file);
      const std::string prefix = (dir / "qp").string();
      std::filesystem::create_symlink("/dev/full", prefix + file);
      std::string message = "cannot write ";
      message.append(prefix).append(file).append(": ").append(std::strerror(ENOSPC));
      EXPECT_EQ(ExportQpMatrixMarket(qp, prefix), message);
      std::filesystem::remove_all(dir);
    }
  }
  qp.S[1].resize(1, 5);
  EXPECT_EQ(ExportQpMatrixMarket(qp, "/tmp/unused"), "size mismatch: S[1] is 1x5, expected 0x5");
}

}  // namespace
}  // namespace caravan
