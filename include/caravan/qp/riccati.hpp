#pragma once
/// Riccati-recursion back-end for OcpQp: a backward sweep of cost-to-go matrices and a forward
/// roll-out. Allocation-free after Setup().
///
/// Backward sweep (P_N = Q_N, p_N = q_N), per stage with M = [B A] and the stage Hessian
/// [R S; S' Q] over [u; x]:
///   W = [R S; S' Q] + M'P_{k+1}M = [G H; H' Q+A'PA]   (G: nu x nu, H = S + B'PA: nu x nx),
///   G = L L' (blocked Cholesky in place in W),  V = H'L^{-T},  P_k = Q + A'PA - V V',
///   g_u = r + B'(P b + p),  l = L^{-1} g_u,  p_k = q + A'(P b + p) - V l.
/// Forward: u_k = -L^{-T}(V'x_k + l) (= K x_k + k_ff with K = -G^{-1}H, k_ff = -G^{-1}g_u),
/// x_{k+1} = A x + B u + b, lam_k = P_k x_k + p_k (lam_0 from the stationarity in x_0, so stage 0
/// needs no P_0). When G is not positive definite, G + delta I is factored instead, delta =
/// initial_regularization * 10^j for the smallest j that works (status kRegularized).
///
/// Decoupled inputs (RiccatiSettings::eliminate_decoupled_inputs, on by default): an input j of
/// stage k whose column of B_k and row of S_k are zero and whose row and column of R_k are zero off
/// the diagonal (both triangles), with 0 < R_jj < inf, is decided from the values of each QP (so it
/// follows the contact schedule: a swing foot's forces, a foot's landing input away from its
/// touchdown). It touches neither the dynamics nor the other variables, so its stationarity alone
/// gives u_j = -r_j / (R_jj + delta); the recursion factors only the coupled inputs (their B columns
/// gathered into one matrix), and x, u, lam are the same as with every input in the factorization.
///
/// When A and B are block-sparse (Caravan: A is near the identity plus body blocks, many B columns
/// touch few rows), SetSparsity() makes the products with P skip the zero blocks; every Solve checks
/// that the data respects the pattern and falls back to the dense products at a stage where it
/// does not (last_dense_fallbacks()).
#include <vector>

#include "caravan/qp/ocp_qp.hpp"

namespace caravan {

/// Options of RiccatiSolver.
struct RiccatiSettings {
  double initial_regularization = 1e-9;  ///< first multiple of I tried when R + B'PB is not PD
  double max_regularization = 1e3;       ///< larger multiples are not tried: kNotPositiveDefinite
  /// Solve decoupled inputs (see RiccatiSolver) in closed form and factor only the rest; false:
  /// every input goes through the factorization (the reference path of the tests).
  bool eliminate_decoupled_inputs = true;
};

/// Where one stage's M_k = [B_k A_k] (nx[k+1] x (nu[k] + nx[k])) may be nonzero: its columns split
/// into consecutive blocks, each zero outside its row ranges. No block straddles column nu[k] (the
/// B|A boundary); a block without row ranges is entirely zero.
struct StageSparsity {
  /// Rows [begin, end) of M.
  struct RowRange {
    int begin = 0;  ///< first row
    int end = 0;    ///< one past the last row
    /// Same range.
    bool operator==(const RowRange&) const = default;
  };
  /// Columns [begin, end) of M and the row ranges where they may be nonzero.
  struct ColumnBlock {
    int begin = 0;               ///< first column of M
    int end = 0;                 ///< one past the last column of M
    std::vector<RowRange> rows;  ///< ascending, disjoint
    /// Same columns and rows.
    bool operator==(const ColumnBlock&) const = default;
  };
  int rows = 0;                     ///< nx[k+1]
  int nu = 0;                       ///< nu[k]
  int nx = 0;                       ///< nx[k]
  std::vector<ColumnBlock> blocks;  ///< ascending, covering columns 0..nu+nx-1
  /// Same shape and blocks.
  bool operator==(const StageSparsity&) const = default;
};

/// The dense pattern of an nx_next x (nu + nx) matrix [B A]: one block for B, one for A, all rows.
StageSparsity DenseStageSparsity(int nx_next, int nu, int nx);

/// A block pattern of the nonzeros of [B A] (B: nx_next x nu, A: nx_next x nx). Neighbouring
/// columns share a block, and nearby row ranges merge, when the padded zeros cost fewer flops than
/// one more small product.
StageSparsity AnalyzeStageSparsity(const MatrixXd& B, const MatrixXd& A);

/// True when `pattern` has the shape of [B A] and [B A] is zero outside it.
bool SparsityCovers(const StageSparsity& pattern, const MatrixXd& B, const MatrixXd& A);

/// The Riccati back-end described at the top of this file (the default, SqpSettings::qp_backend "riccati").
class RiccatiSolver final : public OcpQpSolver {
 public:
  /// Call Setup() before Solve().
  explicit RiccatiSolver(RiccatiSettings settings = {}) : settings_(settings) {}
  /// Sizes the workspace for `dims` and resets the sparsity patterns to dense.
  void Setup(const OcpQpDims& dims) override;
  /// Solves `qp` into `sol` (resized if its sizes differ from the dims of Setup()).
  QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) override;
  /// "riccati".
  std::string Name() const override { return "riccati"; }
  /// Largest regularization added in the last Solve (0 if none).
  double last_regularization() const { return last_regularization_; }

  /// Uses the block pattern of the nonzeros of `structure`'s A and B (AnalyzeStageSparsity per
  /// stage) in later solves; `structure` should have a nonzero wherever later QPs may. Call after
  /// Setup(); allocates. Returns false (and keeps the patterns) when the dims differ from Setup()'s.
  bool SetSparsity(const OcpQp& structure);
  /// Uses the given patterns ([k < N]); false (patterns kept) if a shape does not match the dims.
  bool SetSparsity(const std::vector<StageSparsity>& patterns);
  /// Back to dense products at every stage.
  void ClearSparsity();
  /// [k < N] the patterns in use.
  const std::vector<StageSparsity>& sparsity() const { return pattern_; }
  /// Stages of the last Solve whose A or B had a nonzero outside the pattern (solved densely).
  int last_dense_fallbacks() const { return last_dense_fallbacks_; }
  /// Inputs of the last Solve, summed over the stages, that were solved in closed form.
  int last_decoupled_inputs() const { return last_decoupled_inputs_; }

 private:
  // Fills coupled_[k], compact_col_[k], num_coupled_[k] from this QP's values (b_col_abs_ holds the
  // column sums of |B_k| that CheckAgainstPattern left).
  void ClassifyInputs(const OcpQp& qp, int k);
  // Column of Mc = [B_k(:, coupled) A_k] of M_k's column c (c <= nu: a block boundary in B).
  int CompactColumn(int k, int c) const;
  // Rows [r0, r0 + len) and columns [c0, c0 + w) of Mc (B part from Bc_ when inputs are decoupled).
  Eigen::Block<const MatrixXd> CompactBlock(const OcpQp& qp, int k, int c0, int w, int r0, int len) const;
  // W_[k]'s [R; S'] columns of the coupled inputs.
  void LoadInputHessian(const OcpQp& qp, int k);
  // Backward step of stage k: builds W_[k] from P_{k+1} (full symmetric) and p_{k+1}, factors it.
  QpStatus BackwardStage(const OcpQp& qp, int k, const StageSparsity& pattern);
  // W_[k](rows [c0, c0 + w), columns [0, col_end)) += Mc(:, c0:c0+w)' * PM(:, [0, col_end)), over
  // the block's row ranges; `diagonal` adds its own (lower) diagonal block too. Compact columns.
  void AccumulateBlockRow(const OcpQp& qp, int k, int c0, int w, const std::vector<StageSparsity::RowRange>& rows,
                          int col_end, bool diagonal);

  RiccatiSettings settings_;
  OcpQpDims dims_;
  double last_regularization_ = 0.0;
  int last_dense_fallbacks_ = 0;
  int last_decoupled_inputs_ = 0;
  std::vector<StageSparsity> pattern_;  ///< [k < N] block pattern of [B_k A_k]
  std::vector<StageSparsity> dense_;    ///< [k < N] the dense pattern (fallback)
  std::vector<unsigned char> used_dense_;  ///< [k < N] the last Solve fell back to dense_[k]
  // Workspace, sized in Setup().
  /// [k < N] (nu+nx) x (nu+nx); its leading (mc+nx) x (mc+nx) corner (mc = num_coupled_[k]), lower
  /// triangle: [G .; H' P_k] before, [L .; V P_k] after the factorization, over the coupled inputs
  /// (P_k symmetrized to both triangles; stage 0 keeps only G, L and H').
  std::vector<MatrixXd> W_;
  std::vector<Eigen::VectorXi> coupled_;      ///< [k < N] nu: the coupled inputs, ascending (first mc)
  std::vector<Eigen::VectorXi> compact_col_;  ///< [k < N] nu+1: coupled inputs before input j
  std::vector<int> num_coupled_;              ///< [k < N] mc
  std::vector<double> delta_;                 ///< [k < N] regularization of stage k in the last Solve
  MatrixXd Bc_;          ///< nx[k+1] x mc: the coupled columns of B_k (largest stage)
  VectorXd uc_;          ///< mc: the coupled inputs (largest stage)
  VectorXd b_col_abs_;   ///< nu: sum |B(:, j)| inside the pattern
  VectorXd s_row_abs_;   ///< nu: sum |S(j, :)|
  VectorXd r_off_abs_;   ///< nu: sum of |R(j, i)| + |R(i, j)| over i != j
  MatrixXd PN_;                ///< nx[N] x nx[N]: Q_N, both triangles
  std::vector<VectorXd> p_;    ///< [k <= N] cost-to-go gradient (p_0 unused)
  std::vector<VectorXd> kff_;  ///< [k < N] l = L^{-1} g_u (stage 0: g_u itself)
  VectorXd PM_;                ///< storage of P_{k+1} M_k, nx[k+1] x (nu[k]+nx[k]) (largest stage)
  VectorXd Pb_;                ///< nx[k+1]: P_{k+1} b_k + p_{k+1} (largest stage)
  VectorXd gz_;                ///< nu[k]+nx[k]: [r; q] + M'Pb (largest stage)
  MatrixXd panel_scratch_;     ///< (nu+nx) x 16: scratch of the blocked Cholesky (largest stage)
};

}  // namespace caravan
