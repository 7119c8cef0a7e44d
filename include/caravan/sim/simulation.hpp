#pragma once
/// Everything a closed-loop run needs (the resolved form of a scenario), what it reports while it
/// runs, and what it sums up at the end. Plain data and helpers that do not need the controller; the
/// loop itself is in closed_loop.hpp.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/team.hpp"
#include "caravan/mpc/mpc.hpp"
#include "caravan/mpc/disturbance_observer.hpp"
#include "caravan/mpc/payload_estimator.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/sim/failures.hpp"
#include "caravan/sim/plant.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

/// The plant's payload where it differs from the controller's model (unset: the same).
struct ModelMismatch {
  std::optional<double> payload_mass;  ///< m^0 of the plant [kg]
  std::optional<Mat3> payload_inertia;  ///< I^0 of the plant, body frame [kg m^2]
  /// c: where the plant's payload CoM lies in the payload frame B0, from the frame's origin O (the
  /// point the controller's model takes for the CoM and the handles are given from) [m]. Only on plant
  /// "srbd"; |c| at most half the payload's largest extent.
  ///
  /// Which point is measured: the controller is given the state of O (what a motion-capture marker
  /// or the robots' kinematics at known handles give), never the CoM it cannot see; the srbd plant
  /// integrates its CoM and the closed loop hands the controller O = C - R c (MeasuredPayloadState).
  std::optional<Vec3> payload_com;
};

/// Everything a closed-loop run needs: the resolved form of a scenario file (io/scenario.hpp), or built in
/// code.
struct SimulationConfig {
  TeamDescription team;             ///< what the controller assumes
  ModelMismatch mismatch;           ///< the plant's payload, where it differs
  /// The ground, shared by the controller and the plant.
  Terrain terrain;
  std::vector<GaitSchedule> gaits;  ///< [robot-1]; shared by the controller and the plant
  CommandSchedule commands;         ///< payload velocity commands
  /// The controller's settings.
  MpcSettings mpc;
  /// Online payload estimation (scenario key mpc.payload_estimation): when enabled, a
  /// PayloadEstimator runs at the plant rate on the hand wrenches the plant applied (srbd) or
  /// measured at the welds (mujoco) and on the payload frame's measured motion, and every MPC step
  /// hands its estimate to Mpc::SetPayload.
  PayloadEstimatorSettings payload_estimation;
  /// External-force estimation (scenario key mpc.disturbance_observer): when enabled, a
  /// DisturbanceObserver runs at the plant rate on the measured state, the commanded inputs and the
  /// plant's contact flags, and every MPC step hands its estimate to Mpc::SetExternalForces.
  DisturbanceObserverSettings disturbance_observer;
  double mpc_rate = 30.0;           ///< MPC updates per second [Hz]
  /// Apply each plan only once its solve time has elapsed in simulated time.
  bool delay_by_solve_time = false;
  /// The solve time of delay mode. "model" (the default): fixed_ms + per_iteration_ms * SQP
  /// iterations, so a run is reproducible byte for byte; "wall_clock": the measured solve time, which
  /// differs from run to run and machine to machine.
  struct SolveTimeModel {
    /// "model" or "wall_clock".
    std::string source = "model";
    double fixed_ms = 0.5;          ///< [ms] per MPC step
    double per_iteration_ms = 1.0;  ///< [ms] per SQP iteration (about 2 robots, N = 15 on the project's VM)
    /// "delayed": the first (cold) solve is delayed like every other, the robots holding their standing
    /// input meanwhile; "before_start": it is computed before t = 0, as a controller that is ready
    /// before the robots start (its plan is applied at t = 0; every later one is delayed).
    std::string first_solve = "delayed";
    /// Delay compensation: each solve (after the first) plans from the state predicted at the end of
    /// the expected solve time (the last step's delay), rolled forward from the measurement with the
    /// plan in force, and its plan starts there; without it a plan starts at the measurement's time and
    /// is applied that much late.
    bool compensate = false;
    /// The delay of one MPC step [ms], given its measured wall time and its SQP iterations.
    double DelayMs(double wall_ms, int iterations) const {
      return source == "wall_clock" ? wall_ms : fixed_ms + per_iteration_ms * iterations;
    }
  } solve_time;  ///< Only with delay_by_solve_time.
  PlantSettings plant;              ///< plant.rate is the integration rate
  /// "srbd": the single-rigid-body plant (SrbdPlant, fast, the controller's own model); "mujoco": the
  /// articulated robots in MuJoCo with a whole-body controller each (MujocoPlant).
  std::string plant_model = "srbd";
  /// [robot-1]: the preset each robot was built from ("" for none); the full-body plant needs them.
  std::vector<std::string> presets;
  FullBodySettings full_body;       ///< the full-body plant's model and whole-body control
  /// The failure checks' margins, budgets and which are fatal.
  FailureThresholds failures;
  /// Scripted pushes on the plant's bodies.
  std::vector<Disturbance> disturbances;
  double duration = 8.0;            ///< simulated time [s]
  Vec3 payload_initial_position = Vec3(0.0, 0.0, 0.7);  ///< world [m]
  double payload_initial_yaw = 0.0;                     ///< [rad]
  /// Time from which the payload velocity error is averaged (transient excluded) [s].
  double velocity_error_from = 1.0;

  /// Empty when the pieces fit together (sizes, rates, times, body indices), else a message.
  std::string Validate() const;
};

/// True when the principal moments of `inertia` satisfy the triangle inequality (a rigid body can have it).
bool IsPhysicalInertia(const Mat3& inertia);
/// The inertia of a solid box of `mass` and full extents `size`, about its centre, box axes.
Mat3 SolidBoxInertia(double mass, const Vec3& size);
/// The full-body plant's payload is a real rigid body. When the controller's payload inertia is not one
/// (the paper's Table I diag(1.6, 24, 1.6) is not: 1.6 + 1.6 < 24), this sets it, and an unset or
/// unphysical mismatch inertia, to the solid box's of the payload's mass and size, so that the controller
/// and the plant agree; returns a one-line note saying so (empty when nothing changed). Only for
/// plant_model "mujoco": a controller told a roll inertia 27 times the box's destabilizes the payload's
/// roll within half a second there.
std::string UsePhysicalPayloadInertia(SimulationConfig& config);

/// The controller's team with the mismatched payload mass and inertia, and the handles moved to be
/// relative to the plant's CoM (p_B0 - c): the plant's truth.
TeamDescription PlantTeam(const SimulationConfig& config);
/// The plant's payload CoM offset c in B0 (mismatch.payload_com, zero when unset) [m].
Vec3 PlantPayloadCom(const SimulationConfig& config);

/// The team at rest in its nominal standing pose around the initial payload pose (rotated by the
/// initial yaw), feet under the hips on the terrain; `u` carries the weights (used before a first plan).
/// x: size R+1, feet_W and u: size R.
void InitialTeamState(const SimulationConfig& config, TeamState& x, std::vector<std::array<Vec3, kNumFeet>>& feet_W,
                      TeamInput& u);

class Plant;

/// What an observer sees at every plant step (valid during the callback only). The row's time is
/// plant.time(): the state there, the contacts and wrenches that act over the step starting there.
struct PlantStepView {
  /// The plant at the row's time, with the inputs of the step starting there applied.
  const Plant& plant;
  /// The controller's payload reference at the plant time (interpolated on the active plan's grid).
  const BodyState& payload_reference;
  double payload_reference_yaw;  ///< [rad]
  /// The payload estimate after this row's step was sampled; null when estimation is off.
  const PayloadEstimate* payload_estimate = nullptr;
  /// The external-force estimates (R+1, world [N]) after this row's step; null when the observer is off.
  const std::vector<Vec3>* external_force_estimate = nullptr;
};

/// What an observer sees after every MPC step.
struct MpcStepView {
  double time;           ///< plan time t0 [s] (with delay compensation: the measurement's time plus the expected delay)
  /// The plan just made.
  const MpcPlan& plan;
  /// Its statistics.
  const MpcStats& stats;
  double wall_ms;        ///< solve time measured around Mpc::Step [ms]
};

/// Callbacks of a closed-loop run, on the running thread. All are optional.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  /// After every MPC step.
  virtual void OnMpcStep(const MpcStepView&) {}
  /// At every plant time, after the plant's inputs for the step were applied and before it advances.
  virtual void OnPlantStep(const PlantStepView&) {}
  /// Polled at every plant step; true ends the run with outcome "interrupted".
  virtual bool StopRequested() { return false; }
};

/// How a run ended.
enum class RunOutcome { kCompleted, kFailed, kInterrupted };
/// "completed", "failed", "interrupted".
const char* ToString(RunOutcome outcome);

/// The number of SqpStatus values (RunSummary::status_counts' size).
inline constexpr int kNumSqpStatuses = static_cast<int>(SqpStatus::kOverTolerance) + 1;

/// What a closed-loop run sums up at its end (summary.json holds the same).
struct RunSummary {
  /// How the run ended.
  RunOutcome outcome = RunOutcome::kCompleted;
  std::optional<FailureEvent> failure;  ///< the fatal failure that ended a failed run
  std::array<long, kNumFailureChecks> failure_counts{};  ///< plant steps at which each check fired
  double simulated_time = 0.0;   ///< [s]
  double wall_time = 0.0;        ///< [s]
  double real_time_factor = 0.0; ///< simulated time / wall time
  long plant_steps = 0;          ///< rows written (one per plant time)
  /// Control steps taken.
  long mpc_steps = 0;
  // Payload tracking against the controller's reference (horizontal position, yaw).
  double position_error_max = 0.0;  ///< [m]
  double position_error_rms = 0.0;  ///< [m]
  double yaw_error_max = 0.0;       ///< [rad]
  double yaw_error_rms = 0.0;       ///< [rad]
  /// Largest horizontal distance of the payload from where it started [m].
  double payload_max_displacement = 0.0;
  /// Mean and max of |v_xy - v_cmd,xy| from velocity_error_from on (command rotated by the reference
  /// yaw) [m/s]; NaN when the run ended before.
  double velocity_error_mean = 0.0;
  /// See velocity_error_mean [m/s].
  double velocity_error_max = 0.0;
  double friction_removed_impulse = 0.0;  ///< [N s]
  /// Plant steps at which the friction projection changed a stance force.
  long friction_clipped_steps = 0;
  double swing_force_impulse = 0.0;       ///< planned force on feet the plant had in swing [N s]
  /// The budgeted measures (failures.budget_window, FailureCheck::kFrictionCutoff / kSwingForceDropped):
  /// the largest impulse over any budget_window [N s], the end of that window [s], and the budget [N s]
  /// (fraction x team weight x window).
  double budget_window = 0.0;                   ///< [s]
  double friction_removed_window_peak = 0.0;    ///< [N s]
  double friction_removed_window_peak_time = 0.0;  ///< [s]
  double friction_cutoff_limit = 0.0;           ///< [N s]
  double swing_force_window_peak = 0.0;         ///< [N s]
  double swing_force_window_peak_time = 0.0;    ///< [s]
  double swing_force_limit = 0.0;               ///< [N s]
  /// Touchdowns over the run.
  long landings = 0;
  /// Touchdowns without a usable plan target (landed at the hip projection).
  long fallback_landings = 0;
  /// Median wall time of Mpc::Step over the run [ms].
  double solve_ms_median = 0.0;
  /// 99th percentile [ms].
  double solve_ms_p99 = 0.0;
  /// Largest [ms].
  double solve_ms_max = 0.0;
  /// Mean [ms].
  double solve_ms_mean = 0.0;
  std::array<long, kNumSqpStatuses> status_counts{};  ///< by SqpStatus
  /// Steps that returned the shifted previous plan (MpcStats::used_previous_plan).
  long used_previous_plan = 0;
  /// Plan quality over the MPC steps: the largest violation of each ConstraintKind in any returned
  /// plan (its units), the steps whose plan was over a tolerance (MpcStats::over_tolerance), and the
  /// plans' cost: median, max, and the steps above kCostOutlierFactor times the median.
  std::array<double, kNumConstraintKinds> plan_violation_max{};
  /// Steps whose plan was over a tolerance.
  long plan_over_tolerance_steps = 0;
  /// Steps whose plan was over a tolerance yet whose status said success (0 unless a bug).
  long plan_over_tolerance_successes = 0;
  /// Median cost of the plans.
  double plan_cost_median = 0.0;
  /// Largest cost of a plan.
  double plan_cost_max = 0.0;
  /// Plans whose cost exceeded kCostOutlierFactor x the median.
  long plan_cost_outlier_steps = 0;
  /// See plan_cost_outlier_steps.
  static constexpr double kCostOutlierFactor = 1000.0;
  /// Largest hand wrench each robot's hand applied over the run, as trajectory.csv's robot<i>.hand.f
  /// and .hand.tau (srbd: the plan's; mujoco: the weld's measured wrench): |f_h| [N], |tau_h| [N m].
  struct HandWrenchPeak {
    /// Largest |f_h| [N].
    double force = 0.0;
    /// Largest |tau_h| [N m].
    double torque = 0.0;
  };
  std::vector<HandWrenchPeak> hand_wrench_peak;  ///< [robot-1]
  /// Steady-state sag: the mean, over the plant steps from payload_sag_from on, of how far the payload
  /// frame's origin O is below its reference (z*_O - z_O, the reference moved from the modelled CoM to
  /// O) [m]; NaN when the run ended before. payload_sag_from = max(0, duration - kSagWindow).
  double payload_sag = 0.0;
  double payload_sag_from = 0.0;  ///< [s]
  static constexpr double kSagWindow = 2.0;  ///< [s]
  /// The last payload estimate, when estimation was on.
  std::optional<PayloadEstimate> payload_estimate;
  /// Largest leg joint torque of each robot over the run, per joint kind (hip abduction, hip flexion,
  /// knee) over its four legs [N m], and its ratio to the joint's limit (0 with no limit). srbd: from
  /// the applied foot forces through the closed-form leg (model/leg_kinematics.hpp) at the plant's
  /// trunk and foot positions; mujoco: the actuators' applied torques. unreachable_steps counts the
  /// loaded feet (srbd) whose position no leg configuration reaches, summed over plant steps.
  struct JointTorquePeak {
    /// Largest torque per joint kind (hip abduction, hip flexion, knee) [N m].
    Vec3 torque = Vec3::Zero();
    /// The joints' limits [N m] (infinity: none).
    Vec3 limit = Vec3::Constant(std::numeric_limits<double>::infinity());
    /// Loaded foot-steps no leg configuration reaches (srbd).
    long unreachable_steps = 0;
  };
  std::vector<JointTorquePeak> joint_torque_peak;  ///< [robot-1]
  Vec3 payload_final_position = Vec3::Zero();  ///< [m]
  std::string plant = "srbd";                  ///< Plant::Kind()
  /// The full-body plant's counters at the end (saturation, slip, grasp wrench); unset for srbd.
  std::optional<FullBodyStatus> full_body;
};

}  // namespace caravan
