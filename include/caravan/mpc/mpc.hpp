#pragma once
/// The controller (paper §IV-A): real-time-iteration SQP on the multiple-shooting problem, warm
/// started from the previous plan shifted by one step. Setup in the constructor (the only place that
/// allocates); Step() is allocation-free after the first call.
#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/team.hpp"
#include "caravan/ocp/problem.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/sqp/sqp.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

/// Everything the controller is configured with: the problem (Table I defaults), the solver, and the
/// re-initialization thresholds.
struct MpcSettings {
  /// The optimal-control problem: horizon N, interval dt, weights, penalties, constraint switches.
  OcpSettings ocp;
  /// The SQP: iterations per step, tolerances, QP back-end.
  SqpSettings sqp;
  /// Re-initialization (see Mpc::Step): the warm start is replaced by a cold start from the
  /// measurement when, for some body (payload or robot), the measured position is more than
  /// `reinit_position` [m] from the warm start's prediction of it, or the measured orientation more
  /// than `reinit_angle` [rad] from it. The prediction is the previous plan at the current time
  /// (its stage 1 after a one-interval step), i.e. stage 0 of the shifted warm start. +inf disables.
  /// Both must be positive. The defaults lie well above what a tracking team sees -- over the
  /// shipped scenarios (push, ditches, ramp, gaits, teams of 3 and 4) the largest prediction errors
  /// are 2.6 cm and 0.25 rad (a robot's orientation on the ramp and the ditches) -- and well below
  /// the metre-sized jumps (estimator resets, relocalization) that the warm start cannot absorb.
  /// Scenario keys mpc.reinit_position, mpc.reinit_angle.
  double reinit_position = 0.25;
  /// See reinit_position [rad].
  double reinit_angle = 0.8;
  /// The stages a warm-start shift fills by holding the old last stage get their foot forces
  /// redistributed over the feet in stance there (sum kept) and their landings at the reference
  /// footholds (Mpc::Step). False: held as they are (before issue 10's actuator work).
  bool warm_start_tail = true;
  /// Empty when valid, else a message naming the field (the ocp's and sqp's included).
  std::string Validate() const;
};

/// Where a foot will next touch down in the current plan.
struct PlannedFoothold {
  bool valid = false;  ///< false when no touchdown falls inside the horizon
  /// Absolute time of the touchdown [s] (a stage time t0 + k dt of the plan); NaN when not valid.
  double time = std::numeric_limits<double>::quiet_NaN();
  /// Where the foot lands, world [m], on the terrain; NaN when not valid and the foot is in stance at the
  /// horizon's end (a foot still in swing there has its planned landing point here, with valid false).
  Vec3 p_W = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// The plan over the horizon: stages k = 0..N at times t0 + k dt.
struct MpcPlan {
  /// Time of stage 0: the `time` of the Step() that made the plan [s].
  double t0 = 0.0;
  /// Shooting interval (OcpSettings::dt) [s].
  double dt = 0.0;
  std::vector<TeamState> x;     ///< [k <= N][body]: 0 the payload (its CoM), i robot i; x[0] the measurement
  std::vector<TeamInput> u;     ///< [k < N][robot-1]; r_W is the paper's r_f (foot minus CoM, world)
  std::vector<TeamContacts> contacts;                       ///< [k <= N][robot-1][foot] s_{k,f}^i
  std::vector<std::vector<std::array<Vec3, kNumFeet>>> feet_W;  ///< [k][robot-1][foot] stance foothold (or next)
  std::vector<std::array<PlannedFoothold, kNumFeet>> next_touchdown;  ///< [robot-1][foot]
  std::vector<BodyState> payload_reference;                 ///< [k <= N] x^0* (14), the payload CoM's
  /// Input of the plan at `time` [s, absolute] (zero-order hold on the shooting grid: u[k] with
  /// k = floor((time - t0) / dt), clamped to 0..N-1). [robot-1], as u.
  const TeamInput& InputAt(double time) const;
};

/// How the last Mpc::Step went: status, iterations, cost, plan quality, timings.
struct MpcStats {
  /// Success or failure of the step (Succeeded() tells which); kInvalidTime / kInvalidInput for a rejected
  /// call.
  SqpStatus status = SqpStatus::kMaxIterations;
  /// SQP iterations run (extra ones included).
  int iterations = 0;
  double cost = 0.0;            ///< cost (12), (13) incl. the penalties (15) at the returned plan
  /// Merit function (cost + penalties + nu x l1 norm of the defects) at the returned plan.
  double merit = 0.0;
  /// Largest entry of the last QP step (tangent units: m, rad, m/s, rad/s, N, N m mixed).
  double step_norm = 0.0;
  /// Step length of the last line search (1: the full step).
  double line_search_alpha = 1.0;
  /// Largest violation per ConstraintKind of the returned plan, in the kind's units ([m], [N], [N m]).
  std::array<double, kNumConstraintKinds> max_violation{};
  /// The first kind over its tolerance (SqpSettings::tolerance) in the returned plan, kCount when none;
  /// then status is kOverTolerance (or a failure status).
  ConstraintKind over_tolerance = ConstraintKind::kCount;
  int extra_iterations = 0;  ///< accepted SQP steps beyond the budget, taken because the plan was over tolerance
  int refinements = 0;       ///< QP re-solves with a predicted active set (SqpSettings::active_set_refinements)
  int proximal_solves = 0;   ///< QP re-solves with a proximal term after a failed search (SqpSettings::proximal_retries)
  /// Wall time of the linearizations (derivatives, cost blocks) [ms].
  double time_derivatives_ms = 0.0;
  /// Wall time of the QP solves [ms].
  double time_qp_ms = 0.0;
  /// Wall time of the line searches [ms].
  double time_line_search_ms = 0.0;
  /// Wall time of the whole Step() [ms].
  double time_total_ms = 0.0;
  bool used_previous_plan = false;  ///< true when the step failed and the shifted plan was returned,
                                    ///< or Step rejected its arguments and returned the previous plan
  int qp_dense_fallbacks = 0;       ///< QP stages solved without the block pattern (0 unless a bug)
  /// The warm start was dropped for a cold start from the measurement, because the measurement was
  /// far from its prediction (MpcSettings::reinit_position, reinit_angle). False on the first step
  /// and after Reset(), which are cold starts anyway.
  bool reinitialized = false;
  /// Largest distance over the bodies between the measurement and the warm start's prediction of
  /// it, in position [m] and orientation [rad] (0 on cold starts: nothing was predicted).
  double prediction_error_position = 0.0;
  /// See prediction_error_position [rad].
  double prediction_error_angle = 0.0;
};

class MpcProblem;  // the multiple-shooting problem and SQP workspace (ocp/, sqp/)

/// The centralized controller of the team (see the top of this file). Construct it once, then call Step() at
/// the control rate with the measured state; steer it with the Set*/ChangeGait calls between steps.
class Mpc {
 public:
  /// `gaits[i-1]` is robot i's schedule (R of them), `commands` the payload's velocity commands over
  /// absolute time (empty: stand still), `settings` Table I by default. Throws std::invalid_argument
  /// with a message naming the problem on an invalid team (ValidateTeam), invalid settings
  /// (MpcSettings::Validate) or a gait count other than R. Allocates everything Step() needs.
  Mpc(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, CommandSchedule commands,
      MpcSettings settings = {});
  ~Mpc();
  Mpc(const Mpc&) = delete;
  Mpc& operator=(const Mpc&) = delete;

  /// Measured quaternions q with | |q| - 1 | <= kQuaternionNormTolerance are normalized before use
  /// (estimators drift off the unit sphere); farther ones are rejected with kInvalidInput.
  static constexpr double kQuaternionNormTolerance = 1e-2;

  /// One control step at `time` from the measured team state and each robot's measured foot positions
  /// (world; for stance feet these are p_{-1,f}). Returns the plan; statistics in stats().
  ///
  /// The measured payload state is that of the payload frame B0's origin O (the point the handles'
  /// p_B0 are given from), which the model takes for the CoM until SetPayload() says otherwise: with a
  /// CoM offset c the model's x^0 is the CoM's state, O's moved by c (BodyPointState); the plan's
  /// payload states and references are then the CoM's.
  ///
  /// Arguments are checked first, and a rejected call changes nothing: it returns the previous plan
  /// with stats().used_previous_plan set, and the next accepted call behaves exactly as if the
  /// rejected one had never been made (pending SetCommand / SetTerrain stay pending).
  ///  - kInvalidTime: `time` is not finite, or earlier than the last accepted step's time (equal is
  ///    accepted: a re-solve at the same time).
  ///  - kInvalidInput: the state or the feet have the wrong size or a non-finite entry, or a
  ///    quaternion's norm is more than kQuaternionNormTolerance from 1.
  /// An accepted step warm starts from the previous plan shifted by the elapsed time, unless the
  /// measurement is far from that plan's prediction (MpcSettings::reinit_position, reinit_angle):
  /// then it re-initializes -- a cold start from the measurement, solved and re-anchored like the
  /// first step (max_iterations_first, with the line search), reported in stats().reinitialized.
  const MpcPlan& Step(double time, const TeamState& measured,
                      const std::vector<std::array<Vec3, kNumFeet>>& measured_feet_W);

  /// Forgets the warm start: the next Step() is a cold start, solved exactly as a newly constructed
  /// controller's first Step() (same iterations, line search, merit weight, payload reference
  /// anchored at the measurement). Keeps what the caller configured: the team, the settings, the
  /// terrain (incl. SetTerrain), the gait schedules (incl. ChangeGait), the commands (incl.
  /// SetCommand; pending ones stay pending), and the time of the last accepted step -- the gait
  /// schedules are in absolute time, so later steps must still not go back in time (construct a new
  /// controller to restart the clock). The returned plan() and stats() stay until the next Step().
  /// Not real-time: it re-creates the SQP workspace (allocates).
  void Reset();

  /// Steering at run time. Each call takes effect at the next Step() and keeps the warm start.

  /// The payload's planar velocity command (heading frame) from the next Step() on; it replaces the
  /// command schedule given to the constructor. Allocation-free.
  void SetCommand(const VelocityCommand& command);
  /// Robot `robot` (1..R) switches to `gait` at `time` (>= its last change; may lie in the future,
  /// so that the plan sees the change coming). The phase continues through the change (see
  /// GaitSchedule::ChangeGait). Allocation-free after warm-up: segments that ended before the last
  /// step are dropped. Throws std::invalid_argument naming the problem (robot index, invalid gait,
  /// time before the robot's last change).
  void ChangeGait(int robot, const Gait& gait, double time);
  /// Replaces the terrain (height map, ditches, regions) from the next Step() on, e.g. from
  /// perception. The copy is made here; Step() only moves it in. Throws std::invalid_argument when
  /// the terrain is invalid (Terrain::Validate).
  void SetTerrain(Terrain terrain);
  /// The payload as an estimator sees it (PayloadEstimator), from the next Step() on, keeping the
  /// warm start: the mass m^0 [kg], the inertia scaled with it (I^0 = I^0_nominal m / m_nominal, the
  /// same shape: the offset's cause is unknown, so no parallel-axis term), and the CoM offset c
  /// (payload frame B0, from its origin O) [m]: the handles, relative to the modelled CoM, move to
  /// p_B0 - c, and Step() moves the measured O (and the warm start's payload states) to the CoM.
  /// SetPayload(nominal mass, zero) restores the constructor's payload exactly. Allocation-free.
  /// Throws std::invalid_argument naming the problem when the mass is not positive and finite, or c
  /// is not finite or farther than kMaxPayloadComOffset x the payload's largest extent from O.
  void SetPayload(double mass, const Vec3& com_B);
  /// Bound on |c| in SetPayload, as a fraction of the payload's largest extent (PayloadDescription::size).
  static constexpr double kMaxPayloadComOffset = 0.5;
  /// Known external forces on each body's CoM from the next Step() on (world frame [N]; R+1 entries,
  /// [0] the payload, [i] robot i), held constant over the horizon: e.g. a DisturbanceObserver's
  /// estimate of a push (not in the paper). The model adds f_i / m_i to each body's acceleration in
  /// (2a) and (3a); the derivatives are unchanged (the forces are constants). Keeps the warm start;
  /// all zeros restores the paper's model exactly. Allocation-free. Throws std::invalid_argument
  /// naming the problem when the size is not R+1 or an entry is not finite.
  void SetExternalForces(const std::vector<Vec3>& force_W);
  /// The external forces the model uses (after the last Step; all zeros unless set).
  const std::vector<Vec3>& external_forces() const;
  /// The payload mass [kg] and CoM offset c [m] the model uses (after the last Step).
  double payload_mass() const;
  /// The payload CoM offset c in B0 the model uses [m] (zero unless SetPayload moved it).
  const Vec3& payload_com() const;
  /// Robot `robot`'s (1..R) gait schedule as the controller uses it.
  const GaitSchedule& gait(int robot) const;

  /// How the last Step() went.
  const MpcStats& stats() const { return stats_; }
  /// The plan the last Step() returned (stages sized at construction).
  const MpcPlan& plan() const { return plan_; }
  /// The team the controller models (with SetPayload's and SetExternalForces' changes).
  const TeamDescription& team() const;
  /// The terrain in use (after the last Step: a SetTerrain takes effect there).
  const Terrain& terrain() const;
  /// The settings it was built with.
  const MpcSettings& settings() const;
  /// Writes the QP of the next SQP iteration (at the current iterate) as Matrix Market files.
  std::string ExportCurrentQp(const std::string& prefix) const;
  /// The shifted warm start of the last Step, before it was solved (x_0 already measured).
  const OcpIterate& warm_start() const;
  /// The QP of the last SQP iteration (for tests, benchmarks and export).
  const OcpQp& last_qp() const;

 private:
  std::unique_ptr<MpcProblem> problem_;
  MpcPlan plan_;
  MpcStats stats_;
};

}  // namespace caravan
