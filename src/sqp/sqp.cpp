#include "caravan/sqp/sqp.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {

using Clock = std::chrono::steady_clock;
// An extra iteration's step is accepted when it cuts the worst excess over the tolerances by this factor.
constexpr double kFilterDecrease = 0.5;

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
    case SqpStatus::kOverTolerance: return "over_tolerance";
  }
  return "unknown";
}

std::array<double, kNumConstraintKinds> ConstraintTolerances::Defaults() {
  std::array<double, kNumConstraintKinds> t{};
  auto set = [&t](ConstraintKind k, double v) { t[static_cast<size_t>(k)] = v; };
  set(ConstraintKind::kDynamics, 1e6);     // not checked by default (see the README)
  set(ConstraintKind::kTouchdown, 1e-3);   // [m] exact by the feet's roll-out
  set(ConstraintKind::kStance, 1e-3);      // [m]
  set(ConstraintKind::kLegReach, 0.01);    // [m] the plant's failure margin
  set(ConstraintKind::kArmReach, 0.01);    // [m]
  // [N]; 1 N, not 5: a 2-5 N excess within tolerance cost K h^2 / 2 ~ 1e4, above 1000x a walking
  // plan's median cost (measured: 70 such plans on the ramp at 5 N, 1 at 1 N).
  set(ConstraintKind::kUnilateral, 1.0);
  set(ConstraintKind::kFriction, 1.0);     // [N]
  set(ConstraintKind::kDitch, 0.01);       // [m]
  set(ConstraintKind::kRegion, 0.01);      // [m]
  set(ConstraintKind::kActuator, 1.0);     // [N m]
  return t;
}

double ConstraintTolerances::Excess(const std::array<double, kNumConstraintKinds>& v) const {
  double worst = 0.0;
  for (int k = 0; k < kNumConstraintKinds; ++k) {
    const double r = v[static_cast<size_t>(k)] / value[static_cast<size_t>(k)];
    if (!(r <= worst)) worst = std::isnan(r) ? std::numeric_limits<double>::infinity() : r;
  }
  return worst;
}

ConstraintKind ConstraintTolerances::FirstExceeded(const std::array<double, kNumConstraintKinds>& v) const {
  for (int k = 0; k < kNumConstraintKinds; ++k) {
    // Written so that a NaN violation counts as exceeded.
    if (!(v[static_cast<size_t>(k)] <= value[static_cast<size_t>(k)])) return static_cast<ConstraintKind>(k);
  }
  return ConstraintKind::kCount;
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
  if (max_extra_iterations < 0) return "mpc.sqp.max_extra_iterations must be >= 0";
  if (active_set_refinements < 0) return "mpc.sqp.active_set_refinements must be >= 0";
  if (!(refine_trigger >= 0.0 && std::isfinite(refine_trigger))) return "mpc.sqp.refine_trigger must be finite and >= 0";
  if (proximal_retries < 0) return "mpc.sqp.proximal_retries must be >= 0";
  if (!(proximal_weight > 0.0 && std::isfinite(proximal_weight))) return "mpc.sqp.proximal_weight must be finite and positive";
  for (int k = 0; k < kNumConstraintKinds; ++k) {
    if (!(tolerance.value[static_cast<size_t>(k)] > 0.0)) {
      return std::string("mpc.sqp.tolerance.") + ToString(static_cast<ConstraintKind>(k)) + " must be positive";
    }
  }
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
  for (int f = 0; f < kNumPenaltyFamilies; ++f) {
    refine_trigger_[static_cast<size_t>(f)] = settings.refine_trigger * settings.tolerance[KindOf(static_cast<PenaltyFamily>(f))];
  }
  input_diagonal_.resize(qp_.R.size());
  for (size_t k = 0; k < qp_.R.size(); ++k) input_diagonal_[k].resize(qp_.R[k].rows());
  best_step_.Resize(problem.dims());
  plain_step_.Resize(problem.dims());
  gradient_q_ = qp_.q;
  gradient_r_ = qp_.r;
}

void SqpSolver::CopyStep(const OcpQpSolution& from, OcpQpSolution& to) {
  // Element-wise: the sizes match, so nothing is allocated.
  for (size_t k = 0; k < from.x.size(); ++k) to.x[k] = from.x[k];
  for (size_t k = 0; k < from.u.size(); ++k) to.u[k] = from.u[k];
  for (size_t k = 0; k < from.lam.size(); ++k) to.lam[k] = from.lam[k];
}

void SqpSolver::KeepGradient(int N) {
  for (int k = 0; k <= N; ++k) gradient_q_[static_cast<size_t>(k)] = qp_.q[static_cast<size_t>(k)];
  for (int k = 0; k < N; ++k) gradient_r_[static_cast<size_t>(k)] = qp_.r[static_cast<size_t>(k)];
}

double SqpSolver::Slope(bool kept_gradient, int N) const {
  const std::vector<Eigen::VectorXd>& q = kept_gradient ? gradient_q_ : qp_.q;
  const std::vector<Eigen::VectorXd>& r = kept_gradient ? gradient_r_ : qp_.r;
  double slope = 0.0;
  for (int k = 0; k < N; ++k) slope += r[static_cast<size_t>(k)].dot(step_.u[static_cast<size_t>(k)]);
  for (int k = 0; k <= N; ++k) slope += q[static_cast<size_t>(k)].dot(step_.x[static_cast<size_t>(k)]);
  return slope;
}

void SqpSolver::RefineStep(OcpProblem& problem, const OcpIterate& it, SqpStats& stats) {
  // While the step drives a penalty the model could not see (inactive at the linearization point)
  // above its trigger, solve again with the predicted active set. Each re-solve must lower the
  // Gauss-Newton model with the penalties as they are at the step (piecewise); one that does not is
  // undone, and so is one whose QP fails.
  const int refinements = settings_.active_set_refinements;
  double best_model = std::numeric_limits<double>::infinity();
  for (int solves = 0;;) {
    const auto r0 = Clock::now();
    double model = 0.0;
    const int predicted = problem.RefineCostModel(it, step_, refine_trigger_.data(), qp_, &model);
    const auto r1 = Clock::now();
    stats.time_derivatives_ms += Ms(r0, r1);
    if (solves > 0 && !(model < best_model)) {
      CopyStep(best_step_, step_);
      --stats.refinements;
      return;
    }
    if (predicted == 0 || solves == refinements) return;
    CopyStep(step_, best_step_);
    best_model = model;
    const QpStatus rs = qp_solver_->Solve(qp_, step_);
    ++solves;
    ++stats.refinements;
    stats.time_qp_ms += Ms(r1, Clock::now());
    CountFallbacks(stats);
    if (!Succeeded(rs)) {
      CopyStep(best_step_, step_);
      --stats.refinements;
      return;
    }
  }
}

void SqpSolver::CountFallbacks(SqpStats& stats) const {
  if (const auto* riccati = dynamic_cast<const RiccatiSolver*>(qp_solver_.get())) {
    stats.qp_dense_fallbacks += riccati->last_dense_fallbacks();
  }
}

double SqpSolver::StepMax(int N) const {
  double m = 0.0;
  for (int k = 0; k < N; ++k) m = std::max(m, step_.u[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
  for (int k = 0; k <= N; ++k) m = std::max(m, step_.x[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
  return m;
}

bool SqpSolver::FilterAccepts(OcpProblem& problem, double l1, double defect_l1, const SqpStats& stats) {
  if (l1 > defect_l1) return false;
  problem.Violations(trial_, trial_violation_.data());
  return settings_.tolerance.Excess(trial_violation_) <= kFilterDecrease * settings_.tolerance.Excess(stats.max_violation);
}

bool SqpSolver::ProximalRetry(OcpProblem& problem, const OcpIterate& it, bool kept_gradient, bool extra, double merit0,
                              double defect_l1, SqpStats& stats, double* merit, double* l1) {
  const int N = problem.horizon();
  // The retries damp the plain Gauss-Newton model: a refined one (RefineStep) is a model about the
  // predicted active set, whose step need not descend the merit once damped (measured: positive slopes).
  if (kept_gradient) {
    const auto t0 = Clock::now();
    problem.LinearizeCost(it, qp_);
    stats.time_derivatives_ms += Ms(t0, Clock::now());
  }
  for (int k = 0; k < N; ++k) input_diagonal_[static_cast<size_t>(k)] = qp_.R[static_cast<size_t>(k)].diagonal();
  bool accepted = false;
  double rho = settings_.proximal_weight;
  for (int j = 0; j < settings_.proximal_retries && !accepted; ++j, rho *= 100.0) {
    for (int k = 0; k < N; ++k) qp_.R[static_cast<size_t>(k)].diagonal() = input_diagonal_[static_cast<size_t>(k)].array() + rho;
    const auto t0 = Clock::now();
    const QpStatus qs = qp_solver_->Solve(qp_, step_);
    stats.time_qp_ms += Ms(t0, Clock::now());
    ++stats.proximal_solves;
    CountFallbacks(stats);
    if (!Succeeded(qs)) break;
    // The proximal term changes the model's Hessian, not the cost's gradient: the slope is the cost's.
    const double directional = Slope(kept_gradient, N) - nu_ * defect_l1;
    problem.Retract(it, step_, 1.0, trial_);
    double mx = 0.0;
    problem.Defects(trial_, *l1, mx);
    *merit = problem.Cost(trial_) + nu_ * *l1;
    if (!std::isfinite(*merit)) continue;
    accepted = *merit <= merit0 + settings_.armijo * std::min(directional, 0.0) ||
               (extra && FilterAccepts(problem, *l1, defect_l1, stats));  // the extra iterations' filter entry
  }
  for (int k = 0; k < N; ++k) qp_.R[static_cast<size_t>(k)].diagonal() = input_diagonal_[static_cast<size_t>(k)];
  return accepted;
}

SqpStats SqpSolver::Solve(OcpProblem& problem, OcpIterate& it, int max_iterations, bool line_search) {
  SqpStats stats;
  const int N = problem.horizon();
  const int budget = max_iterations + settings_.max_extra_iterations;
  bool checked = false;  // stats.max_violation is that of the current `it`
  for (int iter = 0; iter < budget; ++iter) {
    // Past the regular budget only while over tolerance (checked below), and with the line search.
    const bool extra = iter >= max_iterations;
    const bool search = line_search || extra;
    const auto t0 = Clock::now();
    const double cost = problem.Linearize(it, qp_);
    const auto t1 = Clock::now();
    stats.time_derivatives_ms += Ms(t0, t1);
    // A non-finite entry of the QP is reported by the back-end (OcpQpSolver's contract), which reads
    // every entry anyway; checking it here as well cost a second pass over the QP.
    if (!std::isfinite(cost)) {
      if (extra) break;  // keep the last accepted iterate (its merit was finite)
      stats.status = SqpStatus::kNonFinite;
      return stats;
    }
    QpStatus qs = qp_solver_->Solve(qp_, step_);
    auto t2 = Clock::now();
    stats.time_qp_ms += Ms(t1, t2);
    CountFallbacks(stats);
    // Active-set refinement (RefineStep) in every extra iteration: they are there to restore the
    // tolerances, which the penalties the model cannot see break (measured on the shipped scenarios:
    // better than refining only a rejected full step, as the line search below does otherwise). The
    // merit's slope needs the cost's own gradient, kept aside first.
    bool refined = false;  // the QP's cost blocks were refined, the gradient kept aside
    if (extra && Succeeded(qs) && settings_.active_set_refinements > 0) {
      KeepGradient(N);
      refined = true;
      RefineStep(problem, it, stats);
    }
    stats.qp_status = qs;
    if (!Succeeded(qs)) {
      if (extra) break;  // keep the last accepted iterate
      stats.status = qs == QpStatus::kNonFinite ? SqpStatus::kNonFinite : SqpStatus::kQpFailed;
      return stats;
    }
    // Merit: cost + nu |defects|_1 (the defects are the QP's b). nu exceeds the multipliers so the
    // QP step is a descent direction of the exact-penalty merit function.
    double defect_l1 = 0.0, defect_max = 0.0, lam_max = 0.0;
    for (int k = 0; k < N; ++k) {
      defect_l1 += qp_.b[static_cast<size_t>(k)].lpNorm<1>();
      defect_max = std::max(defect_max, qp_.b[static_cast<size_t>(k)].lpNorm<Eigen::Infinity>());
      lam_max = std::max(lam_max, step_.lam[static_cast<size_t>(k + 1)].lpNorm<Eigen::Infinity>());
    }
    double step_max = StepMax(N);
    nu_ = std::max(nu_, 2.0 * lam_max);
    const double merit0 = cost + nu_ * defect_l1;
    double directional = Slope(refined, N) - nu_ * defect_l1;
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
      if (std::isfinite(merit) && (!search || merit <= merit0 + settings_.armijo * alpha * std::min(directional, 0.0))) {
        accepted = true;
        break;
      }
      // A rejected full step of a line-search iteration (the cold solve) may have run into a penalty
      // the model did not see: the refined step replaces it when its own full step has the lower
      // merit (else the plain one is kept and backtracked as before).
      if (bt == 0 && !refined && settings_.active_set_refinements > 0) {
        KeepGradient(N);
        refined = true;
        CopyStep(step_, plain_step_);
        const int before = stats.refinements;
        RefineStep(problem, it, stats);
        if (stats.refinements > before) {
          problem.Retract(it, step_, 1.0, trial_);
          double l1r = 0.0, mxr = 0.0;
          problem.Defects(trial_, l1r, mxr);
          const double merit_r = problem.Cost(trial_) + nu_ * l1r;
          if (std::isfinite(merit_r) && (!std::isfinite(merit) || merit_r < merit)) {
            merit = merit_r;
            l1 = l1r;
            directional = Slope(true, N) - nu_ * defect_l1;
            if (merit <= merit0 + settings_.armijo * std::min(directional, 0.0)) {
              accepted = true;
              break;
            }
          } else {
            stats.refinements = before;
            CopyStep(plain_step_, step_);
            problem.Retract(it, step_, 1.0, trial_);
          }
        }
      }
      // An extra iteration is there to restore the tolerances: a step that cuts the worst excess
      // over them by kFilterDecrease (halves it) is accepted as progress (a filter's feasibility
      // entry) even when the merit, dominated by the stiff penalties, went up.
      // The dynamics defects may not grow on that path: a plan that meets the tolerances by
      // leaving its dynamics is worse, not better (measured: defects of 1.8 on the push).
      if (extra && std::isfinite(merit) && FilterAccepts(problem, l1, defect_l1, stats)) {
        accepted = true;
        break;
      }
      alpha *= settings_.backtrack;
    }
    stats.time_line_search_ms += Ms(t2, Clock::now());
    stats.iterations = iter + 1;
    double proximal_l1 = 0.0;
    if (!accepted && search && settings_.proximal_retries > 0 &&
        ProximalRetry(problem, it, refined, extra, merit0, defect_l1, stats, &merit, &proximal_l1)) {
      accepted = true;
      alpha = 1.0;
      step_max = StepMax(N);
      stats.step_norm = step_max;
    }
    if (!accepted) {
      if (extra) break;  // the last accepted iterate stands, over tolerance
      stats.status = SqpStatus::kLineSearchFailed;
      stats.cost = cost;
      stats.merit = merit0;
      problem.Violations(it, stats.max_violation.data());
      stats.over_tolerance = settings_.tolerance.FirstExceeded(stats.max_violation);
      return stats;
    }
    std::swap(it, trial_);
    checked = false;
    if (extra) ++stats.extra_iterations;
    stats.alpha = alpha;
    stats.merit = merit;
    if (alpha * step_max < settings_.step_tolerance && defect_max < settings_.constraint_tolerance) {
      stats.status = SqpStatus::kConverged;
      break;
    }
    stats.status = SqpStatus::kMaxIterations;
    // Globalization of the real-time iteration: the Gauss-Newton model cannot see a penalty that is
    // inactive where it was linearized, so a full step may plan far beyond it. At the end of the
    // budget the plan's violations are checked; over tolerance, the extra iterations (line search
    // on) linearize where the penalties are active.
    if (iter + 1 >= max_iterations) {
      problem.Violations(it, stats.max_violation.data());
      checked = true;
      if (settings_.tolerance.FirstExceeded(stats.max_violation) == ConstraintKind::kCount) break;
    }
  }
  if (!checked) problem.Violations(it, stats.max_violation.data());
  stats.over_tolerance = settings_.tolerance.FirstExceeded(stats.max_violation);
  if (stats.over_tolerance != ConstraintKind::kCount &&
      (stats.status == SqpStatus::kMaxIterations || stats.status == SqpStatus::kConverged)) {
    stats.status = SqpStatus::kOverTolerance;
  }
  stats.cost = problem.Cost(it);
  return stats;
}

}  // namespace caravan
