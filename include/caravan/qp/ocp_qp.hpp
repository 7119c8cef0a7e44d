#pragma once
/// The stage-wise optimal-control QP (HPIPM-style) that every SQP iteration builds, and the status
/// values of its back-ends. Stages k = 0..N; states x_k (nx[k]), inputs u_k (nu[k], k < N):
///
///   min  sum_{k<N} ( 1/2 x'Q x + u'S x + 1/2 u'R u + q'x + r'u )_k + 1/2 x_N'Q_N x_N + q_N'x_N
///   s.t. x_{k+1} = A_k x_k + B_k u_k + b_k,   k = 0..N-1
///        x_0 = x0                                               (the measured state, (1b))
///
/// Multipliers (the convention of every back-end): lam_k belongs to the equality that defines x_k,
/// with the Lagrangian
///
///   L = f + lam_0'(x0 - x_0) + sum_{k<N} lam_{k+1}'(A_k x_k + B_k u_k + b_k - x_{k+1}),
///
/// so that lam_k is the gradient of the optimal cost-to-go at x_k (lam_k = P_k x_k + p_k in the Riccati
/// recursion) and the KKT conditions read
///
///   Q_k x_k + S_k'u_k + q_k + A_k'lam_{k+1} - lam_k = 0,   S_k x_k + R_k u_k + r_k + B_k'lam_{k+1} = 0,
///   Q_N x_N + q_N - lam_N = 0,   plus the equalities.
///
/// Q and R are symmetric; every consumer reads only their lower triangles.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace caravan {

using Eigen::MatrixXd;
using Eigen::VectorXd;

/// Stage sizes of an OcpQp: nx[k] states at stages k = 0..N, nu[k] inputs at k = 0..N-1.
struct OcpQpDims {
  std::vector<int> nx;  ///< N+1 entries
  std::vector<int> nu;  ///< N entries
  /// N, the number of intervals.
  int horizon() const { return static_cast<int>(nu.size()); }
  int num_variables() const;    ///< sum nx + sum nu
  int num_constraints() const;  ///< sum nx (x_0 = x0 and the N dynamics)
  /// True when nx has N+1 entries and every entry is >= 0.
  bool IsValid() const;
  /// Same sizes at every stage.
  bool operator==(const OcpQpDims&) const = default;
};

/// Dimensions with the same nx and nu at every stage.
OcpQpDims UniformDims(int horizon, int nx, int nu);

/// The QP's data, stage by stage (the problem at the top of this file); every block is dense and
/// column-major.
struct OcpQp {
  /// The stage sizes every block has.
  OcpQpDims dims;
  std::vector<MatrixXd> A;  ///< [k < N]: nx[k+1] x nx[k]
  std::vector<MatrixXd> B;  ///< [k < N]: nx[k+1] x nu[k]
  /// b_k, the dynamics' offset: [k < N], nx[k+1].
  std::vector<VectorXd> b;  ///< [k < N]: nx[k+1]
  std::vector<MatrixXd> Q;  ///< [k <= N]: nx[k] x nx[k], symmetric
  std::vector<MatrixXd> S;  ///< [k < N]: nu[k] x nx[k]
  std::vector<MatrixXd> R;  ///< [k < N]: nu[k] x nu[k], symmetric
  /// q_k, the state gradient: [k <= N], nx[k].
  std::vector<VectorXd> q;  ///< [k <= N]: nx[k]
  /// r_k, the input gradient: [k < N], nu[k].
  std::vector<VectorXd> r;  ///< [k < N]: nu[k]
  VectorXd x0;              ///< nx[0]

  /// Allocates every block for `dims` and zeroes it (the only allocating call).
  void Resize(const OcpQpDims& dims);
  /// Zeroes every block (keeps the sizes).
  void SetZero();
};

/// True when every block of `qp` has the size its `dims` prescribe. Otherwise false and, if
/// `message` is given, a description naming the first offending block (e.g. "B[3] is 52x50, expected
/// 52x52"). Does not allocate when the sizes agree.
bool CheckSizes(const OcpQp& qp, std::string* message = nullptr);

/// A primal-dual solution of an OcpQp.
struct OcpQpSolution {
  /// x_k: [k <= N], nx[k].
  std::vector<VectorXd> x;    ///< [k <= N]: nx[k]
  /// u_k: [k < N], nu[k].
  std::vector<VectorXd> u;    ///< [k < N]: nu[k]
  std::vector<VectorXd> lam;  ///< [k <= N]: nx[k], multiplier of x_k's defining equality (k = 0: of x_0 = x0)
  /// Sizes the vectors for `dims` (allocates).
  void Resize(const OcpQpDims& dims);
  /// True when the vectors have the sizes of `dims`.
  bool HasDims(const OcpQpDims& dims) const;
};

/// Outcome of OcpQpSolver::Solve: a value, never an exception.
enum class QpStatus {
  kSuccess,
  kRegularized,       ///< solved after adding a multiple of the identity to a non-PD block
  kNotPositiveDefinite,
  kNonFinite,         ///< a NaN or Inf in the data or the result
  kSizeMismatch,
};
/// "success", "regularized", "not_positive_definite", "non_finite", "size_mismatch".
const char* ToString(QpStatus status);
/// True for kSuccess and kRegularized: the solution may be used.
inline bool Succeeded(QpStatus s) { return s == QpStatus::kSuccess || s == QpStatus::kRegularized; }

/// Residuals of the KKT conditions of a candidate solution (infinity norms): stationarity with
/// respect to x and u, and the equality constraints. Allocates; for tests and diagnostics. Both are
/// +inf when the sizes of `qp` or `sol` are inconsistent.
struct KktResidual {
  /// |stationarity in x and u|_inf.
  double stationarity = 0.0;
  /// |equality residual (x_0 = x0 and the dynamics)|_inf.
  double equality = 0.0;
};
/// The residuals of `sol` for `qp` (see KktResidual).
KktResidual ComputeKktResidual(const OcpQp& qp, const OcpQpSolution& sol);

/// The objective value at a candidate solution.
double QpObjective(const OcpQp& qp, const OcpQpSolution& sol);

/// Fills `qp` (resized to `dims`) with a random strictly convex stage-wise QP: stage Hessians
/// [Q S'; S R] = F F'/n + 0.01 I with F standard normal (n = nx + nu), A = I + 0.1 normal/sqrt(nx)
/// (I on the leading diagonal of a non-square A), B = normal/sqrt(nx), q, r, b, x0 standard normal.
/// Dense blocks; seeded. For tests and benchmarks.
void MakeRandomOcpQp(const OcpQpDims& dims, std::uint64_t seed, OcpQp& qp);

/// A random QP with the block structure of a Caravan team of `robots` robots (nx = 12 + 20 R,
/// nu = 26 R): A the identity plus a dense block per body, B with hand wrenches touching the payload
/// and the robot, contact forces the robot's velocity rows, foot inputs the foot rows. For tests and
/// benchmarks of the sparse Riccati path.
void MakeRandomTeamLikeOcpQp(int robots, int horizon, std::uint64_t seed, OcpQp& qp);

/// Common interface of the QP back-ends. Setup() allocates; Solve() must not (Riccati).
class OcpQpSolver {
 public:
  virtual ~OcpQpSolver() = default;
  /// Sizes the back-end's workspace for `dims` (the only call that may allocate).
  virtual void Setup(const OcpQpDims& dims) = 0;
  /// Solves `qp` into `sol`. Contract: returns QpStatus::kNonFinite when any entry of the QP data or
  /// of the solution is NaN or Inf (the SQP relies on it and does not check the QP itself).
  virtual QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) = 0;
  /// "riccati" or "sparse_kkt" (the names MakeQpSolver takes).
  virtual std::string Name() const = 0;
};

}  // namespace caravan
