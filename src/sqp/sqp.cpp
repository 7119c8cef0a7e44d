#include "caravan/sqp/sqp.hpp"

#include <chrono>
#include <cmath>

#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

const char* ToString(SqpStatus status) {
  switch (status) {
    case SqpStatus::kConverged: return "converged";
    case SqpStatus::kMaxIterations: return "max_iterations";
    case SqpStatus::kLineSearchFailed: return "line_search_failed";
    case SqpStatus::kQpFailed: return "qp_failed";
    case SqpStatus::kNonFinite: return "non_finite";
    case SqpStatus::kInvalidInput: return "invalid_input";
    case SqpStatus::kInvalidTime: return "invalid_time";
  }
  return "unknown";
}

std::string SqpSettings::Validate() const {
  if (max_iterations < 1) return "mpc.sqp.max_iterations must be at least 1";
  if (max_iterations_first < 1) return "mpc.sqp.max_iterations_first must be at least 1";
  if (!(step_tolerance > 0.0)) return "mpc.sqp.step_tolerance must be positive";
  if (!(constraint_tolerance > 0.0)) return "mpc.sqp.constraint_tolerance must be positive";
  if (!(merit_equality_weight > 0.0)) return "mpc.sqp.merit_equality_weight must be positive";
  if (!(armijo > 0.0 && armijo < 0.5)) return "mpc.sqp.armijo must be in (0, 0.5)";
  if (!(backtrack > 0.0 && backtrack < 1.0)) return "mpc.sqp.backtrack must be in (0, 1)";
  if (max_backtracks < 0) return "mpc.sqp.max_backtracks must be >= 0";
  if (!MakeQpSolver(qp_backend)) return "mpc.sqp.qp_backend must be \"riccati\" or \"sparse_kkt\" (got \"" + qp_backend + "\")";
  return {};
}

std::unique_ptr<OcpQpSolver> MakeQpSolver(const std::string& name) {
  if (name == "riccati") return std::make_unique<RiccatiSolver>();
  if (name == "sparse_kkt") return std::make_unique<SparseKktSolver>();
  return nullptr;
}

void SqpSolver::Setup(const OcpProblem& problem, const SqpSettings& settings) {
  settings_ = settings;
  qp_.Resize(problem.dims());
  step_.Resize(problem.dims());
  problem.AllocateIterate(trial_);
  qp_solver_ = MakeQpSolver(settings.qp_backend);
  qp_solver_->Setup(problem.dims());
  if (auto* riccati = dynamic_cast<RiccatiSolver*>(qp_solver_.get())) {
    // The block pattern of the dynamics lets the recursion skip products with zero blocks.
    OcpQp structure;
    structure.Resize(problem.dims());
    problem.FillStructure(structure);
    riccati->SetSparsity(structure);
  }
  nu_ = settings.merit_equality_weight;
}

SqpStats SqpSolver::Solve(OcpProblem& problem, OcpIterate& it, int max_iterations, bool line_search) {
  SqpStats stats;
  const int N = problem.horizon();
  for (int iter = 0; iter < max_iterations; ++iter) {
    const auto t0 = Clock::now();
    const double cost = problem.Linearize(it, qp_);
    const auto t1 = Clock::now();
    stats.time_derivatives_ms += Ms(t0, t1);
    // A non-finite entry of the QP is reported by the back-end (OcpQpSolver's contract), which reads
    // every entry anyway; checking it here as well cost a second pass over the QP.
    if (!std::isfinite(cost)) {
      stats.status = SqpStatus::kNonFinite;
      return stats;
    }
    const QpStatus qs = qp_solver_->Solve(qp_, step_);
    const auto t2 = Clock::now();
    stats.time_qp_ms += Ms(t1, t2);
    stats.qp_status = qs;
    if (auto* riccati = dynamic_cast<RiccatiSolver*>(qp_solver_.get())) {
      stats.qp_dense_fallbacks += riccati->last_dense_fallbacks();
    }
    if (!Succeeded(qs)) {
      stats.status = qs == QpStatus::kNonFinite ? SqpStatus::kNonFinite : SqpStatus::kQpFailed;
      return stats;
    }

    // Merit: cost + nu |defects|_1 (the defects are the QP's b). nu exceeds the multipliers so the
    // QP step is a descent direction of the exact-penalty merit function.
    double defect_l1 = 0.0, defect_max = 0.0, lam_max = 0.0, step_max = 0.0, slope = 0.0;
    for (int k = 0; k < N; ++k) {
      defect_l1 += qp_.b[static_cast<size_t>(k)].lpNorm<1>();
      defect_max = std::max(defect_max, qp_.b[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
      lam_max = std::max(lam_max, step_.lam[static_cast<size_t>(k + 1)].lpNorm<Eigen::Infinity>());
      step_max = std::max(step_max, step_.u[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
      slope += qp_.r[static_cast<size_t>(k)].dot(step_.u[static_cast<size_t>(k)]);
    }
    for (int k = 0; k <= N; ++k) {
      step_max = std::max(step_max, step_.x[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
      slope += qp_.q[static_cast<size_t>(k)].dot(step_.x[static_cast<size_t>(k)]);
    }
    nu_ = std::max(nu_, 2.0 * lam_max);
    const double merit0 = cost + nu_ * defect_l1;
    const double directional = slope - nu_ * defect_l1;
    stats.step_norm = step_max;
    if (step_max < settings_.step_tolerance && defect_max < settings_.constraint_tolerance) {
      stats.iterations = iter + 1;
      stats.status = SqpStatus::kConverged;
      break;
    }

    double alpha = 1.0;
    bool accepted = false;
    double merit = merit0;
    for (int bt = 0; bt <= settings_.max_backtracks; ++bt) {
      problem.Retract(it, step_, alpha, trial_);
      double l1 = 0.0, mx = 0.0;
      problem.Defects(trial_, l1, mx);
      merit = problem.Cost(trial_) + nu_ * l1;
      if (std::isfinite(merit) && (!line_search || merit <= merit0 + settings_.armijo * alpha * std::min(directional, 0.0))) {
        accepted = true;
        break;
      }
      alpha *= settings_.backtrack;
    }
    stats.time_line_search_ms += Ms(t2, Clock::now());
    stats.iterations = iter + 1;
    if (!accepted) {
      stats.status = SqpStatus::kLineSearchFailed;
      stats.cost = cost;
      stats.merit = merit0;
      return stats;
    }
    std::swap(it, trial_);
    stats.alpha = alpha;
    stats.merit = merit;
    stats.cost = merit;  // refined below
    if (alpha * step_max < settings_.step_tolerance && defect_max < settings_.constraint_tolerance) {
      stats.status = SqpStatus::kConverged;
      break;
    }
    stats.status = SqpStatus::kMaxIterations;
  }
  stats.cost = problem.Cost(it);
  return stats;
}

}  // namespace caravan
