#pragma once
/// Generic back-end: the whole QP as one sparse KKT system [H A'; A 0] factored by Eigen's sparse
/// LDL' (SimplicialLDLT on the quasi-definite regularized system, refined) -- the reference the
/// tests compare the Riccati solver against, and a fallback. Allocates.
#include <Eigen/SparseCore>
#include <ostream>

#include "caravan/qp/ocp_qp.hpp"

namespace caravan {

/// The QP flattened over z = [x_0, u_0, x_1, u_1, ..., x_N]:  min 1/2 z'H z + g'z  s.t.  E z = e
/// (rows: x_0 = x0, then the dynamics of every stage, in stage order).
struct SparseQp {
  Eigen::SparseMatrix<double> H;  ///< upper and lower triangle stored
  VectorXd g;
  Eigen::SparseMatrix<double> E;
  VectorXd e;
  std::vector<int> x_offset;  ///< [k <= N]: index of x_k in z
  std::vector<int> u_offset;  ///< [k < N]: index of u_k in z
};
void BuildSparseQp(const OcpQp& qp, SparseQp& out);

/// Writes H, g, E, e as Matrix Market files `<prefix>_H.mtx` etc. and `<prefix>.json` with the stage
/// dimensions and the variable order. Returns an empty string on success, else the error.
std::string ExportQpMatrixMarket(const OcpQp& qp, const std::string& prefix);

class SparseKktSolver final : public OcpQpSolver {
 public:
  void Setup(const OcpQpDims& dims) override { dims_ = dims; }
  QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) override;
  std::string Name() const override { return "sparse_kkt"; }

 private:
  OcpQpDims dims_;
  SparseQp sparse_;
};

}  // namespace caravan
