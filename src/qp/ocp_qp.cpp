#include "caravan/qp/ocp_qp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

namespace caravan {

int OcpQpDims::num_variables() const {
  int n = 0;
  for (int v : nx) n += v;
  for (int v : nu) n += v;
  return n;
}

int OcpQpDims::num_constraints() const {
  int n = 0;
  for (int v : nx) n += v;
  return n;
}

bool OcpQpDims::IsValid() const {
  if (nx.size() != nu.size() + 1) return false;
  return std::all_of(nx.begin(), nx.end(), [](int v) { return v >= 0; }) &&
         std::all_of(nu.begin(), nu.end(), [](int v) { return v >= 0; });
}

OcpQpDims UniformDims(int horizon, int nx, int nu) {
  OcpQpDims dims;
  dims.nx.assign(static_cast<std::size_t>(horizon) + 1, nx);
  dims.nu.assign(static_cast<std::size_t>(horizon), nu);
  return dims;
}

void OcpQp::Resize(const OcpQpDims& new_dims) {
  dims = new_dims;
  const int N = dims.horizon();
  A.resize(N);
  B.resize(N);
  b.resize(N);
  S.resize(N);
  R.resize(N);
  r.resize(N);
  Q.resize(N + 1);
  q.resize(N + 1);
  for (int k = 0; k < N; ++k) {
    const int nx = dims.nx[k], nx1 = dims.nx[k + 1], nu = dims.nu[k];
    A[k].resize(nx1, nx);
    B[k].resize(nx1, nu);
    b[k].resize(nx1);
    S[k].resize(nu, nx);
    R[k].resize(nu, nu);
    r[k].resize(nu);
  }
  for (int k = 0; k <= N; ++k) {
    Q[k].resize(dims.nx[k], dims.nx[k]);
    q[k].resize(dims.nx[k]);
  }
  x0.resize(dims.nx.empty() ? 0 : dims.nx[0]);
  SetZero();
}

void OcpQp::SetZero() {
  for (auto* blocks : {&A, &B, &Q, &S, &R}) {
    for (MatrixXd& m : *blocks) m.setZero();
  }
  for (auto* blocks : {&b, &q, &r}) {
    for (VectorXd& v : *blocks) v.setZero();
  }
  x0.setZero();
}

namespace {

// Appends "name[k] is RxC, expected RxC" to `message` (when given) and returns false if the size of
// `m` differs; allocates only on a mismatch.
template <typename Matrix>
bool CheckBlock(const Matrix& m, const char* name, int k, Eigen::Index rows, Eigen::Index cols,
                std::string* message) {
  if (m.rows() == rows && m.cols() == cols) return true;
  if (message != nullptr) {
    std::ostringstream os;
    os << name;
    if (k >= 0) os << '[' << k << ']';
    os << " is " << m.rows() << 'x' << m.cols() << ", expected " << rows << 'x' << cols;
    *message = os.str();
  }
  return false;
}

bool Fail(const std::string& text, std::string* message) {
  if (message != nullptr) *message = text;
  return false;
}

}  // namespace

bool CheckSizes(const OcpQp& qp, std::string* message) {
  const OcpQpDims& d = qp.dims;
  if (!d.IsValid()) return Fail("dims: nx needs N+1 and nu N non-negative entries", message);
  const std::size_t N = static_cast<std::size_t>(d.horizon());
  if (qp.A.size() != N || qp.B.size() != N || qp.b.size() != N || qp.S.size() != N ||
      qp.R.size() != N || qp.r.size() != N || qp.Q.size() != N + 1 || qp.q.size() != N + 1) {
    return Fail("block counts: A, B, b, S, R, r need N and Q, q need N+1 entries", message);
  }
  for (std::size_t s = 0; s < N; ++s) {
    const int k = static_cast<int>(s);
    const int nx = d.nx[s], nx1 = d.nx[s + 1], nu = d.nu[s];
    if (!CheckBlock(qp.A[s], "A", k, nx1, nx, message) ||
        !CheckBlock(qp.B[s], "B", k, nx1, nu, message) ||
        !CheckBlock(qp.b[s], "b", k, nx1, 1, message) ||
        !CheckBlock(qp.S[s], "S", k, nu, nx, message) ||
        !CheckBlock(qp.R[s], "R", k, nu, nu, message) ||
        !CheckBlock(qp.r[s], "r", k, nu, 1, message)) {
      return false;
    }
  }
  for (std::size_t s = 0; s <= N; ++s) {
    const int k = static_cast<int>(s);
    if (!CheckBlock(qp.Q[s], "Q", k, d.nx[s], d.nx[s], message) ||
        !CheckBlock(qp.q[s], "q", k, d.nx[s], 1, message)) {
      return false;
    }
  }
  return CheckBlock(qp.x0, "x0", -1, d.nx[0], 1, message);
}

void OcpQpSolution::Resize(const OcpQpDims& dims) {
  const int N = dims.horizon();
  x.resize(N + 1);
  lam.resize(N + 1);
  u.resize(N);
  for (int k = 0; k <= N; ++k) {
    x[k].setZero(dims.nx[k]);
    lam[k].setZero(dims.nx[k]);
  }
  for (int k = 0; k < N; ++k) u[k].setZero(dims.nu[k]);
}

bool OcpQpSolution::HasDims(const OcpQpDims& dims) const {
  const std::size_t N = static_cast<std::size_t>(dims.horizon());
  if (dims.nx.size() != N + 1 || x.size() != N + 1 || lam.size() != N + 1 || u.size() != N) {
    return false;
  }
  for (std::size_t k = 0; k <= N; ++k) {
    if (x[k].size() != dims.nx[k] || lam[k].size() != dims.nx[k]) return false;
  }
  for (std::size_t k = 0; k < N; ++k) {
    if (u[k].size() != dims.nu[k]) return false;
  }
  return true;
}

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kSuccess:
      return "success";
    case QpStatus::kRegularized:
      return "regularized";
    case QpStatus::kNotPositiveDefinite:
      return "not_positive_definite";
    case QpStatus::kNonFinite:
      return "non_finite";
    case QpStatus::kSizeMismatch:
      return "size_mismatch";
  }
  return "unknown";
}

KktResidual ComputeKktResidual(const OcpQp& qp, const OcpQpSolution& sol) {
  KktResidual res;
  if (!CheckSizes(qp) || !sol.HasDims(qp.dims)) {
    res.stationarity = res.equality = std::numeric_limits<double>::infinity();
    return res;
  }
  const int N = qp.dims.horizon();
  auto inf_norm = [](const VectorXd& v) { return v.size() == 0 ? 0.0 : v.lpNorm<Eigen::Infinity>(); };
  // M v for the symmetric M stored in its lower triangle; an empty block (nu = 0) gives an empty
  // vector without entering Eigen's product, which binds a reference to its null data (UBSan).
  auto sym = [](const Eigen::MatrixXd& M, const VectorXd& v) -> VectorXd {
    if (M.size() == 0) return VectorXd::Zero(M.rows());
    return M.selfadjointView<Eigen::Lower>() * v;
  };
  for (int k = 0; k < N; ++k) {
    // dL/dx_k and dL/du_k of the Lagrangian in the header.
    const VectorXd rx = sym(qp.Q[k], sol.x[k]) +
                        qp.S[k].transpose() * sol.u[k] + qp.q[k] +
                        qp.A[k].transpose() * sol.lam[k + 1] - sol.lam[k];
    const VectorXd ru = qp.S[k] * sol.x[k] + sym(qp.R[k], sol.u[k]) +
                        qp.r[k] + qp.B[k].transpose() * sol.lam[k + 1];
    res.stationarity = std::max({res.stationarity, inf_norm(rx), inf_norm(ru)});
    const VectorXd defect = qp.A[k] * sol.x[k] + qp.B[k] * sol.u[k] + qp.b[k] - sol.x[k + 1];
    res.equality = std::max(res.equality, inf_norm(defect));
  }
  const VectorXd rN = sym(qp.Q[N], sol.x[N]) + qp.q[N] - sol.lam[N];
  res.stationarity = std::max(res.stationarity, inf_norm(rN));
  res.equality = std::max(res.equality, inf_norm(VectorXd(sol.x[0] - qp.x0)));
  // A NaN anywhere must not hide behind std::max (which drops NaN comparisons).
  for (const auto* vs : {&sol.x, &sol.u, &sol.lam}) {
    for (const VectorXd& v : *vs) {
      if (!v.allFinite()) res.stationarity = res.equality = std::numeric_limits<double>::quiet_NaN();
    }
  }
  return res;
}

double QpObjective(const OcpQp& qp, const OcpQpSolution& sol) {
  if (!CheckSizes(qp) || !sol.HasDims(qp.dims)) return std::numeric_limits<double>::quiet_NaN();
  const int N = qp.dims.horizon();
  double f = 0.0;
  for (int k = 0; k < N; ++k) {
    const VectorXd& x = sol.x[k];
    const VectorXd& u = sol.u[k];
    f += 0.5 * x.dot(qp.Q[k].selfadjointView<Eigen::Lower>() * x) + u.dot(qp.S[k] * x) +
         0.5 * u.dot(qp.R[k].selfadjointView<Eigen::Lower>() * u) + qp.q[k].dot(x) + qp.r[k].dot(u);
  }
  const VectorXd& xN = sol.x[N];
  f += 0.5 * xN.dot(qp.Q[N].selfadjointView<Eigen::Lower>() * xN) + qp.q[N].dot(xN);
  return f;
}

void MakeRandomOcpQp(const OcpQpDims& dims, std::uint64_t seed, OcpQp& qp) {
  qp.Resize(dims);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto randn = [&](Eigen::Index rows, Eigen::Index cols) {
    MatrixXd m(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j) {
      for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = normal(rng);
    }
    return m;
  };
  const int N = dims.horizon();
  constexpr double kEps = 1e-2;
  for (int k = 0; k <= N; ++k) {
    const int nx = dims.nx[k], nu = k < N ? dims.nu[k] : 0;
    const int n = nx + nu;
    const MatrixXd F = randn(n, n);
    MatrixXd H = F * F.transpose() / std::max(n, 1);
    H.diagonal().array() += kEps;
    qp.Q[k] = H.topLeftCorner(nx, nx);
    qp.q[k] = randn(nx, 1);
    if (k < N) {
      qp.S[k] = H.bottomLeftCorner(nu, nx);
      qp.R[k] = H.bottomRightCorner(nu, nu);
      qp.r[k] = randn(nu, 1);
      const int nx1 = dims.nx[k + 1];
      const double scale = 1.0 / std::sqrt(std::max(nx, 1));
      qp.A[k] = 0.1 * scale * randn(nx1, nx);
      qp.A[k].diagonal().array() += 1.0;
      qp.B[k] = scale * randn(nx1, nu);
      qp.b[k] = randn(nx1, 1);
    }
  }
  qp.x0 = randn(dims.nx[0], 1);
}

void MakeRandomTeamLikeOcpQp(int robots, int horizon, std::uint64_t seed, OcpQp& qp) {
  const int nx = 12 + 20 * robots, nu = 26 * robots;
  OcpQpDims dims;
  dims.nx.assign(static_cast<size_t>(horizon + 1), nx);
  dims.nu.assign(static_cast<size_t>(horizon), nu);
  MakeRandomOcpQp(dims, seed, qp);
  for (size_t k = 0; k < static_cast<size_t>(horizon); ++k) {
    MatrixXd A = MatrixXd::Identity(nx, nx);
    MatrixXd B = MatrixXd::Zero(nx, nu);
    A.topLeftCorner(12, 12) += 0.05 * qp.A[k].topLeftCorner(12, 12);
    B.block(0, 0, 12, 6 * robots) = qp.B[k].block(0, 0, 12, 6 * robots);
    for (int i = 0; i < robots; ++i) {
      const int row = 12 + 20 * i, hand = 6 * i, grf = 6 * robots + 20 * i;
      A.block(row, row, 20, 20) += 0.05 * qp.A[k].block(row, row, 20, 20);
      B.block(row, hand, 12, 6) = qp.B[k].block(row, hand, 12, 6);
      B.block(row + 6, grf, 6, 12) = qp.B[k].block(row + 6, grf, 6, 12);
      B.block(row + 12, grf + 12, 8, 8).diagonal().setConstant(0.1);
    }
    qp.A[k] = A;
    qp.B[k] = B;
  }
}

}  // namespace caravan
