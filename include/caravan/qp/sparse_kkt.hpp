#pragma once
/// Generic back-end: the whole QP as one sparse KKT system [H E'; E 0] factored by Eigen's sparse
/// LDL' (SimplicialLDLT on the quasi-definite regularized system [H + rho I, E'; E, -delta I], then
/// iterative refinement on the unregularized system) -- the reference the tests compare the Riccati
/// solver against, and a fallback. Allocates.
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <ostream>
#include <string>
#include <vector>

#include "caravan/qp/ocp_qp.hpp"

namespace caravan {

/// The QP flattened over z = [x_0, u_0, x_1, u_1, ..., x_N]:  min 1/2 z'H z + g'z  s.t.  E z = e.
/// Rows of E, in this order: -x_0 = -x0 (nx[0] rows), then for k = 0..N-1 the dynamics
/// A_k x_k + B_k u_k - x_{k+1} = -b_k (nx[k+1] rows). With these signs the multipliers y of
/// H z + g + E'y = 0 are exactly the lam_k of ocp_qp.hpp, stacked in stage order.
struct SparseQp {
  Eigen::SparseMatrix<double> H;  ///< n_z x n_z, upper and lower triangle stored (from Q's, R's lower)
  VectorXd g;                     ///< n_z: [q_0; r_0; q_1; ...; q_N]
  Eigen::SparseMatrix<double> E;  ///< sum nx x n_z
  VectorXd e;                     ///< sum nx: [-x0; -b_0; ...; -b_{N-1}]
  std::vector<int> x_offset;      ///< [k <= N]: index of x_k in z
  std::vector<int> u_offset;      ///< [k < N]: index of u_k in z
  std::vector<int> row_offset;    ///< [k <= N]: first row of E (and of y) of x_k's defining equality
};
/// Builds `out` from `qp` (exact zeros of the blocks are not stored). Sizes must be consistent
/// (CheckSizes).
void BuildSparseQp(const OcpQp& qp, SparseQp& out);

/// Writes H, g, E, e as Matrix Market files `<prefix>_H.mtx`, `<prefix>_g.mtx`, `<prefix>_E.mtx`,
/// `<prefix>_e.mtx` (matrices in coordinate, vectors in array format, 17 significant digits) and
/// `<prefix>.json` with the stage dimensions and the variable order. Returns an empty string on
/// success, else the error: "cannot write <file>: <strerror>" when a file cannot be opened, written,
/// flushed, synced or closed (a full disk), "size mismatch: ..." for inconsistent sizes.
std::string ExportQpMatrixMarket(const OcpQp& qp, const std::string& prefix);

/// Reads what ExportQpMatrixMarket wrote under `prefix` back into `qp` (resized to the stage dims of
/// `<prefix>.json`): Q_k, S_k, R_k from H's diagonal blocks (lower triangles; H must have no entry
/// outside the stage blocks), A_k, B_k, b_k and x0 from E and e (each dynamics row block must have
/// -I at x_{k+1}). Returns an empty string on success, else the error naming the file. Allocates;
/// for benchmarks and tests that time or check Caravan on the same QP as the HPIPM anchor.
std::string ImportQpMatrixMarket(const std::string& prefix, OcpQp& qp);

/// Options of SparseKktSolver.
struct SparseKktSettings {
  double primal_regularization = 1e-9;  ///< rho: added to H's diagonal in the factored matrix
  double dual_regularization = 1e-9;    ///< delta: subtracted on the constraint block's diagonal
  int max_refinement_steps = 10;        ///< iterative refinement on the unregularized KKT system
  double refinement_tolerance = 1e-14;  ///< stop when |residual|_inf <= tol * (1 + |rhs|_inf)
};

/// Solves the QP from its KKT system. The lower triangle of the regularized KKT matrix is laid out
/// in Setup() (every entry of every block is structural, so the pattern and the fill-reducing
/// ordering depend on the dims only) and refilled, factored and refined in each Solve().
class SparseKktSolver final : public OcpQpSolver {
 public:
  /// Call Setup() before Solve().
  explicit SparseKktSolver(SparseKktSettings settings = {}) : settings_(settings) {}
  /// Lays out the KKT pattern for `dims` and orders it (allocates).
  void Setup(const OcpQpDims& dims) override;
  /// kNotPositiveDefinite when the factored KKT matrix does not have the inertia (n_z, n_eq, 0)
  /// of a strictly convex equality-constrained QP.
  QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) override;
  /// "sparse_kkt".
  std::string Name() const override { return "sparse_kkt"; }
  /// Infinity norm of the unregularized KKT residual after the last Solve's refinement.
  double last_residual() const { return last_residual_; }
  /// Refinement steps of the last Solve.
  int last_refinement_steps() const { return last_refinement_steps_; }

 private:
  // Writes the values of the lower triangle of [H + rho I, E'; E, -delta I] into kkt_, in the
  // order of the pattern built by Setup() (which calls it with qp == nullptr to lay it out).
  void FillKkt(const OcpQp* qp);

  SparseKktSettings settings_;
  OcpQpDims dims_;
  std::vector<int> x_offset_, u_offset_, row_offset_;  ///< as in SparseQp
  int num_z_ = 0;                                      ///< n_z
  int num_eq_ = 0;                                     ///< n_eq
  Eigen::SparseMatrix<double> kkt_;  ///< (n_z + n_eq)^2, lower triangle, regularized
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt_;
  bool analyzed_ = false;
  VectorXd rhs_, w_, residual_, candidate_;
  double last_residual_ = 0.0;
  int last_refinement_steps_ = 0;
};

}  // namespace caravan
