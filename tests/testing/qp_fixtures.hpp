#pragma once
/// Stage-wise QPs and solutions for the QP back-end tests: stage sizes that vary, random candidate
/// solutions, and QPs whose optimum is known by construction.
#include <random>

#include "caravan/qp/ocp_qp.hpp"

namespace caravan::testing {

/// N = 4 stages with nx = {3, 5, 2, 6, 4} and nu = {2, 0, 4, 3}: sizes that change from stage to
/// stage, with a stage without inputs.
inline OcpQpDims VaryingDims() {
  OcpQpDims dims;
  dims.nx = {3, 5, 2, 6, 4};
  dims.nu = {2, 0, 4, 3};
  return dims;
}

/// A solution of the sizes of `dims` whose x, u and lam entries are standard normal (seeded).
inline OcpQpSolution RandomSolution(const OcpQpDims& dims, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  OcpQpSolution s;
  s.Resize(dims);
  for (auto* vs : {&s.x, &s.u, &s.lam}) {
    for (VectorXd& v : *vs) {
      for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = normal(rng);
    }
  }
  return s;
}

/// Picks x0, b, q, r and q_N of `qp` (keeping A, B, Q, R and S) so that `star` satisfies the KKT
/// conditions of ocp_qp.hpp: `star` becomes the optimum and its multipliers.
inline void ImposeOptimum(const OcpQpSolution& star, OcpQp& qp) {
  const int N = qp.dims.horizon();
  qp.x0 = star.x[0];
  for (int k = 0; k < N; ++k) {
    qp.b[k] = star.x[k + 1] - qp.A[k] * star.x[k] - qp.B[k] * star.u[k];
    qp.q[k] = star.lam[k] - qp.Q[k] * star.x[k] - qp.S[k].transpose() * star.u[k] -
              qp.A[k].transpose() * star.lam[k + 1];
    qp.r[k] = -(qp.S[k] * star.x[k] + qp.R[k] * star.u[k] + qp.B[k].transpose() * star.lam[k + 1]);
  }
  qp.q[N] = star.lam[N] - qp.Q[N] * star.x[N];
}

}  // namespace caravan::testing
