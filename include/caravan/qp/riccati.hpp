#pragma once
/// Riccati-recursion back-end for OcpQp: a backward sweep of cost-to-go matrices and a forward
/// roll-out. Allocation-free after Setup().
#include "caravan/qp/ocp_qp.hpp"

namespace caravan {

struct RiccatiSettings {
  double initial_regularization = 1e-9;  ///< first multiple of I tried when R + B'PB is not PD
  double max_regularization = 1e3;
};

class RiccatiSolver final : public OcpQpSolver {
 public:
  explicit RiccatiSolver(RiccatiSettings settings = {}) : settings_(settings) {}
  void Setup(const OcpQpDims& dims) override;
  QpStatus Solve(const OcpQp& qp, OcpQpSolution& sol) override;
  std::string Name() const override { return "riccati"; }
  /// Largest regularization added in the last Solve (0 if none).
  double last_regularization() const { return last_regularization_; }

 private:
  RiccatiSettings settings_;
  OcpQpDims dims_;
  double last_regularization_ = 0.0;
  // Workspace, sized in Setup().
  std::vector<MatrixXd> P_;    ///< [k <= N] cost-to-go Hessian
  std::vector<VectorXd> p_;    ///< [k <= N] cost-to-go gradient
  std::vector<MatrixXd> K_;    ///< [k < N] feedback gains (nu x nx)
  std::vector<VectorXd> kff_;  ///< [k < N] feedforward (nu)
  std::vector<MatrixXd> PA_, PB_, G_, H_, Hfac_;
  std::vector<VectorXd> Pb_, g_;
};

}  // namespace caravan
