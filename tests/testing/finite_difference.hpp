#pragma once
/// Central finite differences for Jacobians, with orientations perturbed on the right through the
/// exponential map (never coefficient by coefficient).
#include <Eigen/Core>
#include <functional>

namespace caravan::testing {

/// Jacobian of f: R^n -> R^m at 0 by central differences, f given as a function of the perturbation.
inline Eigen::MatrixXd CentralDifference(int n, int m,
                                         const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                         double step = 1e-6) {
  Eigen::MatrixXd jac(m, n);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
  for (int j = 0; j < n; ++j) {
    d.setZero();
    d[j] = step;
    const Eigen::VectorXd fp = f(d);
    d[j] = -step;
    const Eigen::VectorXd fm = f(d);
    jac.col(j) = (fp - fm) / (2.0 * step);
  }
  return jac;
}

/// Largest entry-wise error relative to the scale of the reference (max |ref|, at least 1).
inline double RelativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& ref) {
  const double scale = std::max(1.0, ref.cwiseAbs().maxCoeff());
  return (a - ref).cwiseAbs().maxCoeff() / scale;
}

}  // namespace caravan::testing
