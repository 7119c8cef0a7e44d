#pragma once
/// The stage-wise optimal-control QP (HPIPM-style) that every SQP iteration builds, and the status
/// values of its back-ends. Stages k = 0..N; states x_k (nx[k]), inputs u_k (nu[k], k < N):
///
///   min  sum_{k<N} ( 1/2 x'Q x + u'S x + 1/2 u'R u + q'x + r'u )_k + 1/2 x_N'Q_N x_N + q_N'x_N
///   s.t. x_{k+1} = A_k x_k + B_k u_k + b_k,   k = 0..N-1
///        x_0 = x0                                               (the measured state, (1b))
#include <string>
#include <vector>

#include <Eigen/Core>

namespace caravan {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct OcpQpDims {
  std::vector<int> nx;  ///< N+1 entries
  std::vector<int> nu;  ///< N entries
  int horizon() const { return static_cast<int>(nu.size()); }
  int num_variables() const;  ///< sum nx + sum nu
  bool operator==(const OcpQpDims&) const = default;
};

struct OcpQp {
  OcpQpDims dims;
  std::vector<MatrixXd> A;  ///< [k < N]: nx[k+1] x nx[k]
  std::vector<MatrixXd> B;  ///< [k < N]: nx[k+1] x nu[k]
  std::vector<VectorXd> b;  ///< [k < N]: nx[k+1]
  std::vector<MatrixXd> Q;  ///< [k <= N]: nx[k] x nx[k], symmetric
  std::vector<MatrixXd> S;  ///< [k < N]: nu[k] x nx[k]
  std::vector<MatrixXd> R;  ///< [k < N]: nu[k] x nu[k], symmetric
  std::vector<VectorXd> q;  ///< [k <= N]: nx[k]
  std::vector<VectorXd> r;  ///< [k < N]: nu[k]
  VectorXd x0;              ///< nx[0]

  /// Allocates every block for `dims` and zeroes it (the only allocating call).
  void Resize(const OcpQpDims& dims);
  void SetZero();
};

struct OcpQpSolution {
  std::vector<VectorXd> x;    ///< [k <= N]
  std::vector<VectorXd> u;    ///< [k < N]
  std::vector<VectorXd> lam;  ///< [k <= N]: multiplier of x_k's defining equality (k = 0: of x_0 = x0)
  void Resize(const OcpQpDims& dims);
};

enum class QpStatus {
  kSuccess,
  kRegularized,       ///< solved after adding a multiple of the identity to a non-PD block
  kNotPositiveDefinite,
  kNonFinite,         ///< a NaN or Inf in the data or the result
  kSizeMismatch,
};
const char* ToString(QpStatus status);
inline bool Succeeded(QpStatus s) { return s == QpStatus::kSuccess || s == QpStatus::kRegularized; }

/// Residuals of the KKT conditions of a candidate solution (infinity norms): stationarity with
/// respect to x and u, and the equality constraints. Allocates; for tests and diagnostics.
struct KktResidual {
  double stationarity = 0.0;
  double equality = 0.0;
};
KktResidual ComputeKktResidual(const OcpQp& qp, const OcpQpSolution& sol);

/// The objective value at a candidate solution.
double QpObjective(const OcpQp& qp, const OcpQpSolution& sol);

/// Common interface of the QP back-ends. Setup() allocates; Solve() must not (Riccati).
class OcpQpSolver {
 public:
  virtual ~OcpQpSolver() = default;
  virtual void Setup(const OcpQpDims& dims) = 0;
  virtual QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) = 0;
  virtual std::string Name() const = 0;
};

}  // namespace caravan
