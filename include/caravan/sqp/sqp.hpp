#pragma once
/// SQP on the multiple-shooting problem (paper §IV-A, DESIGN §4): Gauss-Newton QP model, a QP
/// back-end, and a backtracking line search on the merit function
///   cost + penalties + nu * ||dynamics defects||_1.
#include <array>
#include <memory>
#include <string>

#include "caravan/ocp/problem.hpp"
#include "caravan/qp/ocp_qp.hpp"

namespace caravan {

/// Outcome of an SQP solve (and of Mpc::Step): a value, never an exception; Succeeded() says whether the plan
/// may be used.
enum class SqpStatus {
  kConverged,         ///< step and constraint violation below the tolerances
  kMaxIterations,     ///< iteration limit reached with the plan within every tolerance (the normal
                      ///< outcome of real-time iteration)
  kLineSearchFailed,  ///< no step decreased the merit function; the iterate is unchanged
  kQpFailed,          ///< the QP back-end failed even after regularization
  kNonFinite,         ///< a NaN or Inf appeared in the problem data or the step
  kInvalidInput,      ///< the measured state or foot positions were not finite, had the wrong
                      ///< size, or a quaternion was not near unit norm (Mpc::kQuaternionNormTolerance)
  kInvalidTime,       ///< Mpc::Step's time was not finite or earlier than the last accepted step
  kOverTolerance,     ///< the iterations (extra ones included) ended with some constraint kind
                      ///< violated beyond its tolerance (SqpSettings::tolerance): the plan is returned
                      ///< but is not a success; stats say which kind and by how much
  // Keep kOverTolerance last: kNumSqpStatuses (caravan/sim/simulation.hpp) counts up to it.
};
/// "converged", "max_iterations", "line_search_failed", "qp_failed", "non_finite", "invalid_input",
/// "invalid_time", "over_tolerance".
const char* ToString(SqpStatus status);
/// True for the statuses of a plan that may be used as it is: converged, or the iteration budget
/// spent with every constraint kind within its tolerance.
inline bool Succeeded(SqpStatus s) { return s == SqpStatus::kConverged || s == SqpStatus::kMaxIterations; }

/// Largest violation of each constraint kind that a plan may have and still be a success, in the
/// kind's units (ConstraintKind): [m] for reach, ditches, regions, (6) and (7); [N] for (9) and (10);
/// [N m] for the actuator limits; for the dynamics defects (1c), the tangent state's units per
/// shooting interval (m, rad, m/s, rad/s mixed: the largest entry). A huge value disables a kind
/// (the dynamics' default, 1e6: a real-time plan carries one Gauss-Newton step's linearization error).
struct ConstraintTolerances {
  /// Indexed by ConstraintKind, in the kind's units.
  std::array<double, kNumConstraintKinds> value = Defaults();
  /// The kind's tolerance.
  double& operator[](ConstraintKind kind) { return value[static_cast<size_t>(kind)]; }
  /// The kind's tolerance.
  double operator[](ConstraintKind kind) const { return value[static_cast<size_t>(kind)]; }
  /// The first kind whose violation in `max_violation` exceeds its tolerance, or kCount when none.
  ConstraintKind FirstExceeded(const std::array<double, kNumConstraintKinds>& max_violation) const;
  /// The largest ratio violation / tolerance over the kinds (+inf for a NaN); above 1 is over.
  double Excess(const std::array<double, kNumConstraintKinds>& max_violation) const;
  /// The default tolerances (scenario keys `mpc.sqp.tolerance.*`, docs/scenario.md).
  static std::array<double, kNumConstraintKinds> Defaults();
};

/// Options of the SQP (scenario keys `mpc.sqp.*`, docs/scenario.md).
struct SqpSettings {
  int max_iterations = 1;              ///< per MPC step (1 = real-time iteration)
  int max_iterations_first = 30;       ///< for the very first (cold) solve
  double step_tolerance = 1e-6;        ///< converged when max |step| is below this ...
  double constraint_tolerance = 1e-8;  ///< ... and the largest dynamics defect below this
  double merit_equality_weight = 1e2;  ///< initial nu; raised to 2 |lambda|_inf when needed
  /// Armijo constant of the sufficient-decrease test.
  double armijo = 1e-4;
  /// Step-length factor per backtrack, in (0, 1).
  double backtrack = 0.5;
  /// Backtracks before the line search fails.
  int max_backtracks = 10;
  std::string qp_backend = "riccati";  ///< "riccati" or "sparse_kkt"
  /// Line search in the real-time iterations after the first solve. Off by default: with a single
  /// iteration per step, the Gauss-Newton model cannot see penalties that are inactive at the
  /// linearization point, Armijo backtracking then stalls the plan (measured: alpha ~ 1e-3 on a
  /// crawl), while full steps are corrected by the next step's linearization. The first (cold) solve
  /// uses the line search unless `first_line_search` is false.
  bool rti_line_search = false;
  /// Line search in the first (cold) solve. False, with `max_iterations_first = 1` (and no extra
  /// iterations), bounds the first solve to one SQP iteration with the full step, as a real-time
  /// iteration: what delay mode needs from a team whose converged first solve takes longer than the
  /// gait can wait (scenarios/team8.yaml: one iteration with the line search takes 83 ms on the
  /// project's VM -- its full step is rejected, refined and backtracked -- and 30 ms without).
  bool first_line_search = true;
  /// When the iterations above end with the plan over tolerance, up to this many further iterations
  /// are run, each with a backtracking search that accepts a step decreasing the merit (Armijo) or
  /// at least halving the worst excess over the tolerances (ConstraintTolerances::Excess): the
  /// violated penalties are active at their linearization point, so the Gauss-Newton model sees
  /// them. 0 disables. Counted in SqpStats::extra_iterations; a plan still over tolerance after them
  /// is kOverTolerance. Measured on the shipped scenarios: 0.15-0.6 extra iterations per step on
  /// average, most steps none.
  int max_extra_iterations = 8;
  /// Active-set refinement: up to this many re-solves of a QP with the active set its step predicts
  /// (OcpProblem::RefineCostModel): a penalty inactive at the linearization point that the step's
  /// linear prediction drives above refine_trigger x its kind's tolerance enters the Gauss-Newton
  /// model, so that the step sees the constraint it would otherwise overshoot. A re-solve is kept only
  /// when it lowers the model with the penalties as they are at the step. Run in every extra iteration,
  /// and in a line-search iteration (the cold solve) whose full plain step was rejected, where the
  /// refined step replaces it only if its own full step has the lower merit. Each re-solve costs one
  /// evaluation of the cost terms and one QP solve. 0 disables.
  int active_set_refinements = 2;
  /// Trigger of a refinement, as a fraction of the kind's tolerance.
  double refine_trigger = 0.1;
  /// Levenberg-Marquardt retries of a line search that failed: the QP is solved again with a proximal
  /// term rho |du|^2 on every input (rho added to the diagonal of each stage's R, in the inputs' own
  /// units: N, m, N m), rho = proximal_weight x 100^j for j = 0 .. proximal_retries - 1, and the first
  /// step whose full length passes the line search's test is taken. Only a search that failed is
  /// retried, so a run whose searches all succeed is unchanged. It answers steps the Gauss-Newton model
  /// finds almost free: the foot forces' weight W_f is 1e-8, so force redistributions inside the
  /// friction cones cost nothing until they hit a penalty inactive at the linearization point, and the
  /// step runs tens of newtons into it (the arm-joint polytope's first solve: 52 N steps rejected 14
  /// times). Each retry costs one QP solve and one merit evaluation. 0 disables.
  int proximal_retries = 4;
  /// rho of the first retry [cost / unit^2].
  double proximal_weight = 1e-6;
  /// When a plan counts as within its constraints (kOverTolerance otherwise).
  ConstraintTolerances tolerance;
  /// Empty when valid, else a message naming the field.
  std::string Validate() const;
};

/// How one SqpSolver::Solve went (MpcStats copies it).
struct SqpStats {
  /// The solve's outcome.
  SqpStatus status = SqpStatus::kMaxIterations;
  /// Iterations run.
  int iterations = 0;
  /// Cost incl. penalties at the returned iterate.
  double cost = 0.0;
  /// Merit function at the returned iterate.
  double merit = 0.0;
  /// Largest entry of the last QP step.
  double step_norm = 0.0;
  /// Last line-search step length.
  double alpha = 1.0;
  int extra_iterations = 0;  ///< accepted steps beyond the budget, taken because the plan was over tolerance
  int refinements = 0;       ///< QP re-solves with a predicted active set (SqpSettings::active_set_refinements)
  int proximal_solves = 0;   ///< QP re-solves with a proximal term after a failed search (SqpSettings::proximal_retries)
  /// Largest violation per ConstraintKind at the returned iterate, in the kind's units.
  std::array<double, kNumConstraintKinds> max_violation{};
  /// The first kind over its tolerance at the returned iterate (kCount when none).
  ConstraintKind over_tolerance = ConstraintKind::kCount;
  /// The last QP solve's status.
  QpStatus qp_status = QpStatus::kSuccess;
  int qp_dense_fallbacks = 0;  ///< Riccati stages whose A, B left the structural pattern (should be 0)
  /// [ms].
  double time_derivatives_ms = 0.0;
  /// [ms].
  double time_qp_ms = 0.0;
  /// [ms].
  double time_line_search_ms = 0.0;
};

/// Creates the back-end named in SqpSettings::qp_backend (nullptr for an unknown name).
std::unique_ptr<OcpQpSolver> MakeQpSolver(const std::string& name);

/// The SQP of DESIGN §4 on an OcpProblem (the Mpc's workhorse); Setup once, then Solve per step.
class SqpSolver {
 public:
  /// Allocates the QP, its solution, the trial iterate and the back-end.
  void Setup(const OcpProblem& problem, const SqpSettings& settings);
  /// Runs up to `max_iterations` iterations from `it` (x_0 already set to the measured state).
  /// With `line_search` false every iteration takes the full QP step (classic real-time iteration).
  /// Then, while the plan is over tolerance, up to max_extra_iterations more (see SqpSettings); a plan
  /// that converged over tolerance gets none (its step is below step_tolerance).
  /// The returned stats hold the plan's violations per kind.
  SqpStats Solve(OcpProblem& problem, OcpIterate& it, int max_iterations, bool line_search = true);
  /// The QP built at the last linearization (for export and tests).
  const OcpQp& qp() const { return qp_; }
  /// The QP built at the last linearization.
  OcpQp& qp() { return qp_; }
  /// The QP back-end.
  OcpQpSolver& qp_solver() { return *qp_solver_; }
  /// The last QP step.
  const OcpQpSolution& last_step() const { return step_; }

 private:
  void CountFallbacks(SqpStats& stats) const;
  static void CopyStep(const OcpQpSolution& from, OcpQpSolution& to);
  void KeepGradient(int N);                       ///< qp_.q, r into gradient_q_, r_ (before a refinement)
  double Slope(bool kept_gradient, int N) const;  ///< the cost's gradient . step_
  void RefineStep(OcpProblem& problem, const OcpIterate& it, SqpStats& stats);
  double StepMax(int N) const;  ///< the largest entry of step_
  /// The extra iterations' filter entry for trial_: defects not grown (l1 <= defect_l1) and the worst
  /// excess over the tolerances at most kFilterDecrease of the current one (stats.max_violation).
  bool FilterAccepts(OcpProblem& problem, double l1, double defect_l1, const SqpStats& stats);
  /// The Levenberg-Marquardt retries (SqpSettings::proximal_retries) of a failed search from `it`:
  /// true with trial_, *merit and *l1 of the accepted step, else step_ and trial_ are unspecified.
  bool ProximalRetry(OcpProblem& problem, const OcpIterate& it, bool kept_gradient, bool extra, double merit0,
                     double defect_l1, SqpStats& stats, double* merit, double* l1);
  SqpSettings settings_;
  OcpQp qp_;
  OcpQpSolution step_;
  OcpIterate trial_;
  std::array<double, kNumConstraintKinds> trial_violation_{};
  std::array<double, kNumPenaltyFamilies> refine_trigger_{};  ///< per family, from the tolerances
  std::vector<Eigen::VectorXd> gradient_q_, gradient_r_;     ///< the cost's gradient while the model is refined
  OcpQpSolution best_step_;                                  ///< the step a refinement must improve on
  OcpQpSolution plain_step_;                                 ///< the unrefined step, while a refinement is tried
  std::vector<Eigen::VectorXd> input_diagonal_;              ///< the diagonals of R while a proximal term is tried
  std::unique_ptr<OcpQpSolver> qp_solver_;
  double nu_ = 0.0;
};

}  // namespace caravan
