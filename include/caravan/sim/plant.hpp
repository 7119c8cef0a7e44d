#pragma once
/// The plant of the closed loop (DESIGN §5): what the controller's plans act on. `Plant` is the
/// interface the closed loop, the failure checks and the run writer see; two plants implement it:
///
/// - `SrbdPlant` (here): the team's continuous dynamics (2a)-(3b) integrated at a fine step of its own,
///   independent of the MPC's grid. It holds the latest plan's inputs (zero-order hold: the caller
///   passes them every step), keeps stance feet where they landed, applies ground reaction forces only
///   to stance feet, with the lever arm from the actual foot and projected onto the exact friction
///   cone, and adds scripted disturbances. Its team description may differ from the controller's
///   (model mismatch). Fast, but it shares the controller's own equations.
/// - `MujocoPlant` (mujoco_plant.hpp): the articulated robots in MuJoCo, each tracking the plan with a
///   whole-body controller.
///
/// Lifecycle: the constructor validates and allocates; Reset() sets the initial state; then per step
/// ApplyInputs() (wrenches at the current time) and Advance() (integrate to the next time). Neither
/// allocates.
#include <array>
#include <string>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/dynamics.hpp"
#include "caravan/model/team.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

/// A scripted external wrench on one body, active on the plant steps whose start time lies in
/// [start_time, start_time + duration) (both rounded to the plant grid).
struct Disturbance {
  int body = 1;                  ///< 0 the payload, i robot i
  double start_time = 0.0;       ///< [s]
  double duration = 0.0;         ///< [s]
  Vec3 force_W = Vec3::Zero();   ///< through the body's CoM, world frame [N]
  Vec3 torque_W = Vec3::Zero();  ///< about the CoM, world frame [N m]
};

/// Options of the plants (scenario keys `plant.*`).
struct PlantSettings {
  double rate = 1000.0;           ///< integration rate 1/h [Hz]
  double mu = 0.8;                ///< friction coefficient of the exact cone the forces are projected on
  double swing_clearance = 0.08;  ///< apex of the logged swing spline above the higher end point [m]
  /// How far the plan's touchdown time may be from the gait's for its foothold to be used [s]. The
  /// plan's touchdown lies on its grid, up to one MPC interval after the gait's.
  double touchdown_time_tolerance = 0.05;
  /// Window of the cut measures (friction_removed_window, swing_force_window) [s]; the closed loop
  /// sets it to failures.budget_window.
  double budget_window = 0.1;
  /// Empty when valid, else a message naming the field.
  std::string Validate() const;
};

/// The full-body plant's model options and whole-body control gains (MujocoPlant; scenario key
/// `full_body`). Every robot gets the same gains.
struct FullBodySettings {
  // The MuJoCo model (sim/mujoco_model.hpp).
  double leg_armature = 0.01;    ///< reflected rotor inertia of each leg joint [kg m^2]
  double arm_armature = 0.01;    ///< the same for each arm joint [kg m^2]
  double joint_damping = 0.1;    ///< viscous damping of every joint, added to the URDF's [N m s/rad]
  double hfield_spacing = 0.02;  ///< height-field grid spacing [m] (below the narrowest ditch)
  double ditch_depth = 0.6;      ///< how deep ditches are cut into the height field [m]
  double weld_timeconst = 0.005; ///< time constant of the grasp weld's constraint [s]
  int noslip_iterations = 3;     ///< MuJoCo's no-slip solver iterations (0: off; soft contacts then creep)
  // Whole-body control.
  double swing_kp = 700.0;       ///< swing foot task-space stiffness [N/m]
  double swing_kd = 25.0;        ///< swing foot task-space damping [N s/m]
  double stance_kd = 0.0;        ///< stance foot task-space damping against slip [N s/m]
  double arm_kp = 5.0;           ///< arm joint stiffness towards the grasp posture [N m/rad]
  double arm_kd = 1.0;           ///< arm joint damping [N m s/rad]
  double early_contact_progress = 0.5;  ///< a swing foot that touches after this fraction lands early
  double late_descent_speed = 0.3;      ///< a late foot keeps descending at this speed [m/s]
  /// Empty when valid, else a message naming the field.
  std::string Validate() const;
};

/// Joint groups whose torque saturation a full-body run counts.
enum class JointGroup : int { kHip = 0, kThigh, kCalf, kArm, kCount };
/// The number of JointGroup values.
inline constexpr int kNumJointGroups = static_cast<int>(JointGroup::kCount);
/// Names of the joint groups, indexed by JointGroup.
inline constexpr std::array<const char*, kNumJointGroups> kJointGroupNames = {"hip", "thigh", "calf", "arm"};

/// What a full-body plant measures besides the single-rigid-body state (Plant::full_body()).
struct FullBodyRobotStatus {
  std::vector<std::string> joint_names;  ///< URDF names: 12 leg joints (LF RF LH RH; hip thigh calf), then the arm's
  std::vector<JointGroup> joint_group;   ///< [joint]
  std::vector<double> q;                 ///< joint angles [rad]
  std::vector<double> qd;                ///< joint velocities [rad/s]
  std::vector<double> tau;               ///< applied (saturated) joint torques [N m]
  std::vector<double> tau_limit;         ///< actuator limits [N m]
  Vec3 grasp_force_W = Vec3::Zero();     ///< the weld's force on the hand, world [N] (the measured f_h)
  Vec3 grasp_torque_W = Vec3::Zero();    ///< its torque about the grasp point, world [N m] (the measured tau_h)
  Vec3 grasp_point_W = Vec3::Zero();     ///< where the torque is taken: the hand's grasp point, world [m]
  double grasp_error = 0.0;              ///< weld position violation [m]
  ContactFlags planned_contact{};        ///< the gait's flags at the plant time
  std::array<long, kNumJointGroups> saturated_steps{};  ///< steps at which a joint of the group hit its limit
  double slip_distance = 0.0;            ///< integral of the tangential speed of the feet's contact points [m]
  double max_grasp_force = 0.0;          ///< [N]
  double max_grasp_torque = 0.0;         ///< [N m]
  /// Swing feet that touched the ground before early_contact_progress ended their swing.
  long early_touchdowns = 0;
  /// Feet still in the air at their planned touchdown (they kept descending).
  long late_touchdowns = 0;
};
/// The full-body plant's per-robot measurements and its simulator's warnings.
struct FullBodyStatus {
  std::vector<FullBodyRobotStatus> robots;  ///< [robot-1]
  long simulator_warnings = 0;              ///< MuJoCo warnings (a diverged step, a full contact buffer)
};

/// Euclidean projection of `f` onto the exact friction cone {f : |f - (f.n) n| <= mu (f.n)} with unit
/// normal `n` (world frame). Inside: unchanged; in the polar cone: zero.
Vec3 ProjectOntoFrictionCone(const Vec3& f, const Vec3& n, double mu);

/// Swing foot on a cubic spline from `p_liftoff` to `p_touchdown` (world) at `progress` in [0, 1]:
/// horizontally the cubic 3s^2 - 2s^3 (zero velocity at both ends); vertically two cubics that rise to
/// max(z_liftoff, z_touchdown) + clearance at progress 1/2 and fall to the touchdown height.
Vec3 SwingFootPosition(const Vec3& p_liftoff, const Vec3& p_touchdown, double progress, double clearance);
/// d SwingFootPosition / d progress (world) [m per unit progress]; zero outside [0, 1].
Vec3 SwingFootPositionRate(const Vec3& p_liftoff, const Vec3& p_touchdown, double progress, double clearance);

/// A swing foot's path, world frame, continuous in position and velocity when its target or its
/// touchdown time changes mid-swing. It is the nominal SwingFootPosition spline from the lift-off point
/// to the current target over [liftoff_time, touchdown_time], plus an offset that, at the last re-aim
/// time t_c, takes up the difference between where the foot is (and how fast it moves) and where the
/// new nominal spline would have it, and decays to zero value and slope at touchdown (a cubic Hermite
/// over [t_c, touchdown_time]). So the foot lands on the last target, keeps the nominal apex profile,
/// and never jumps; it is the plain spline when no re-aim happens. Value type; allocation-free.
struct SwingTrajectory {
  Vec3 liftoff_p_W = Vec3::Zero();  ///< start of the nominal spline [m]
  double liftoff_time = 0.0;        ///< [s]
  Vec3 target_p_W = Vec3::Zero();   ///< where it lands [m]
  double touchdown_time = 0.0;      ///< when it lands [s]; not finite: the foot holds still
  double clearance = 0.0;           ///< apex above the higher end point [m]
  Vec3 offset_p_W = Vec3::Zero();   ///< offset at reaim_time [m]
  Vec3 offset_v_W = Vec3::Zero();   ///< its rate at reaim_time [m/s]
  double reaim_time = 0.0;          ///< t_c [s]

  /// A swing from rest at `p_liftoff` at `t_liftoff` to `target` at `t_touchdown`.
  void Start(const Vec3& p_liftoff, double t_liftoff, const Vec3& target, double t_touchdown, double clear);
  /// From time `t` on, land on `target` at `t_touchdown`, continuing from Position(t) and Velocity(t).
  void Reaim(double t, const Vec3& target, double t_touchdown);
  /// Foot position at time `t` [s], world [m].
  Vec3 Position(double t) const;
  /// Foot velocity at time `t` [s], world [m/s].
  Vec3 Velocity(double t) const;
};

/// One foot of the plant.
struct PlantFoot {
  bool contact = false;                 ///< s_f at the plant time, from the robot's gait schedule
  Vec3 p_W = Vec3::Zero();              ///< stance: where it landed; swing: on the spline (for the logs)
  Vec3 liftoff_p_W = Vec3::Zero();      ///< where the current (or last) swing started
  double liftoff_time = 0.0;            ///< [s]
  double touchdown_time = 0.0;          ///< gait's touchdown ending the current swing [s]
  bool has_target = false;              ///< a plan has set the landing point of the coming touchdown
  Vec3 target_p_W = Vec3::Zero();       ///< MpcPlan::next_touchdown p_W
  double target_time = 0.0;             ///< MpcPlan::next_touchdown time [s]
  bool last_landing_fallback = false;   ///< the last touchdown used the hip projection
  SwingTrajectory swing;                ///< srbd plant: the current (or last) swing's path
};

struct FullBodyStatus;

/// What the closed loop drives (see the top of this file): the team's state, feet and contacts, the wrenches
/// applied, and the counters of what the plant changed in the plan.
class Plant {
 public:
  virtual ~Plant() = default;
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  /// "srbd" or "mujoco".
  virtual const char* Kind() const = 0;

  /// Time 0, state `x` (size R+1), feet `feet_W[i-1][f]` (world; snapped onto the terrain). Counters
  /// are cleared. Throws std::invalid_argument on wrong sizes.
  virtual void Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) = 0;

  /// The landing point of foot `foot` (0..3) of robot `robot` (1..R) at its coming touchdown, at
  /// plan time `time` (MpcPlan::next_touchdown). Replaces any earlier target; cleared at touchdown.
  void SetTouchdownTarget(int robot, int foot, const Vec3& p_W, double time);

  /// Robot `robot` (1..R) switches to `gait` at `time`, as Mpc::ChangeGait does for the controller
  /// (the closed loop makes the same call on both). Throws std::invalid_argument as
  /// GaitSchedule::ChangeGait.
  void ChangeGait(int robot, const Gait& gait, double time);

  /// Computes the wrenches that act over [t, t + h) from the held plan inputs `u` (size R): planned
  /// forces on stance feet only, projected onto the friction cone at the actual foot, lever arm from
  /// the actual foot; the hand wrench as planned; the active disturbances.
  virtual void ApplyInputs(const TeamInput& u) = 0;
  /// Integrates (2)-(3) over one step h with the wrenches of ApplyInputs (semi-implicit Euler with the
  /// quaternion exponential), advances the time, then updates contacts, landings and swing feet.
  virtual void Advance() = 0;
  /// ApplyInputs(u) then Advance().
  void Step(const TeamInput& u) {
    ApplyInputs(u);
    Advance();
  }

  /// Plant time: step_index() x dt() [s].
  double time() const { return static_cast<double>(step_) * h_; }
  /// Steps taken since Reset().
  long step_index() const { return step_; }
  /// Integration step h = 1 / settings().rate [s].
  double dt() const { return h_; }
  /// The team the plant integrates (the physical truth).
  const TeamDescription& team() const { return team_; }
  /// The ground.
  const Terrain& terrain() const { return terrain_; }
  /// [robot-1]: each robot's gait schedule (with ChangeGait's changes).
  const std::vector<GaitSchedule>& gaits() const { return gaits_; }
  /// The settings it was built with.
  const PlantSettings& settings() const { return settings_; }
  /// The scripted disturbances.
  const std::vector<Disturbance>& disturbances() const { return disturbances_; }

  /// x: [0] the payload (its CoM), [i] robot i, at time(); what the controller measures (the payload moved to
  /// its frame's origin by the closed loop).
  const TeamState& state() const { return x_; }
  /// [robot-1][foot]
  const std::vector<std::array<PlantFoot, kNumFeet>>& feet() const { return feet_; }
  /// Foot positions, world: stance where they landed, swing on the spline; what the MPC measures.
  const std::vector<std::array<Vec3, kNumFeet>>& feet_W() const { return feet_W_; }
  /// Contact flags at the plant time, [robot-1].
  const TeamContacts& contacts() const { return contacts_; }
  /// What ApplyInputs applies over the current step: forces actually applied (zero on swing feet),
  /// r_W from the actual feet, hand wrench on the robot (world). [robot-1]
  const TeamInput& applied() const { return applied_; }
  /// Disturbance force / torque on each body over the current step, world frame. [body]
  const std::vector<Vec3>& disturbance_force_W() const { return extra_force_W_; }
  /// See disturbance_force_W [N m], about each CoM.
  const std::vector<Vec3>& disturbance_torque_W() const { return extra_torque_W_; }
  /// True when some scripted disturbance acts on `body` at any time of the run.
  bool HasDisturbance(int body) const;

  /// Sum over steps and stance feet of |f_planned - f_projected| h [N s].
  double friction_removed_impulse() const { return removed_impulse_; }
  /// Plant steps at which at least one stance force was changed by the projection.
  long friction_clipped_steps() const { return clipped_steps_; }
  /// Sum over steps of |f_planned| h on feet the plant has in swing (the plan's grid saw stance) [N s].
  double swing_force_impulse() const { return swing_impulse_; }
  /// The budgeted measures (FailureCheck::kFrictionCutoff, kSwingForceDropped): friction_removed_impulse
  /// and swing_force_impulse accumulated over the last settings().budget_window only, i.e. over the
  /// steps whose inputs were applied in (t_end - budget_window, t_end], t_end the end of the last
  /// applied step [N s]; with their largest values over the run and the t_end where they occurred.
  double friction_removed_window() const { return removed_window_.sum(); }
  /// The largest friction_removed_window over the run [N s].
  double friction_removed_window_peak() const { return removed_window_peak_; }
  /// The end of that window [s].
  double friction_removed_window_peak_time() const { return removed_window_peak_time_; }
  /// The planned force on swing feet over the last budget_window [N s].
  double swing_force_window() const { return swing_window_.sum(); }
  /// The largest swing_force_window over the run [N s].
  double swing_force_window_peak() const { return swing_window_peak_; }
  /// The end of that window [s].
  double swing_force_window_peak_time() const { return swing_window_peak_time_; }
  /// Touchdowns since Reset().
  long landings() const { return landings_; }
  /// Touchdowns without a usable plan target, landed at the hip projected onto the terrain.
  long fallback_landings() const { return fallback_landings_; }

  /// Joints, torques, grasp and slip of a full-body plant; null for the single-rigid-body plant.
  virtual const FullBodyStatus* full_body() const { return nullptr; }

 protected:
  /// `team` is the physical truth (it may differ from the controller's); `gaits[i-1]` is robot i's
  /// schedule. Throws std::invalid_argument naming the problem on an invalid team, gait count,
  /// settings or disturbance.
  Plant(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, PlantSettings settings,
        std::vector<Disturbance> disturbances);
  /// Clears the time, the counters and the applied wrenches; sets the state and the feet.
  void ResetCommon(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W);
  /// The scripted disturbances acting over the current step, into disturbance_force_W/torque_W.
  void UpdateDisturbances();
  /// Robot `robot`'s (1..R) hip of `foot` projected vertically onto the terrain, world [m] (the fallback
  /// landing).
  Vec3 HipOnTerrain(int robot, int foot) const;
  /// Ends ApplyInputs: pushes this step's increments of removed_impulse_ and swing_impulse_ into the
  /// windows and updates their peaks. Call exactly once per ApplyInputs, after the counters.
  void RecordStepCuts();

  /// Sum of the last n pushed values over a ring buffer sized at setup; allocation-free after that.
  class WindowSum {
   public:
    /// Sizes the ring for n values (allocates).
    void Resize(size_t n);
    /// Forgets every value.
    void Clear();
    /// Adds v, dropping the value pushed n pushes ago.
    void Push(double v);
    /// The sum of the last n values (never negative).
    double sum() const { return sum_ > 0.0 ? sum_ : 0.0; }  // round-off never shows a negative sum

   private:
    std::vector<double> values_;
    size_t next_ = 0;
    size_t pushes_ = 0;
    double sum_ = 0.0;
  };

  /// The physical truth.
  TeamDescription team_;
  /// The ground.
  Terrain terrain_;
  /// [robot-1].
  std::vector<GaitSchedule> gaits_;
  /// The settings.
  PlantSettings settings_;
  /// The scripted disturbances.
  std::vector<Disturbance> disturbances_;
  std::vector<std::array<long, 2>> disturbance_steps_;  ///< [d]: first step, one past the last

  /// Integration step [s].
  double h_ = 1e-3;
  /// Steps since Reset().
  long step_ = 0;
  /// ApplyInputs was called for the current step.
  bool inputs_applied_ = false;
  TeamState x_;                                       ///< [body]
  std::vector<std::array<PlantFoot, kNumFeet>> feet_;  ///< [robot-1][foot]
  std::vector<std::array<Vec3, kNumFeet>> feet_W_;     ///< [robot-1][foot]
  TeamContacts contacts_;                             ///< [robot-1]
  TeamInput applied_;                                 ///< [robot-1]
  std::vector<Vec3> extra_force_W_;                   ///< [body]
  std::vector<Vec3> extra_torque_W_;                  ///< [body]
  TerrainPoint terrain_point_;                        ///< scratch

  /// friction_removed_impulse() [N s].
  double removed_impulse_ = 0.0;
  /// friction_clipped_steps().
  long clipped_steps_ = 0;
  /// swing_force_impulse() [N s].
  double swing_impulse_ = 0.0;
  double recorded_removed_ = 0.0;  ///< removed_impulse_ at the last RecordStepCuts
  double recorded_swing_ = 0.0;    ///< swing_impulse_ at the last RecordStepCuts
  /// friction_removed_window()'s ring.
  WindowSum removed_window_;
  /// swing_force_window()'s ring.
  WindowSum swing_window_;
  /// friction_removed_window_peak() [N s].
  double removed_window_peak_ = 0.0;
  /// friction_removed_window_peak_time() [s].
  double removed_window_peak_time_ = 0.0;
  /// swing_force_window_peak() [N s].
  double swing_window_peak_ = 0.0;
  /// swing_force_window_peak_time() [s].
  double swing_window_peak_time_ = 0.0;
  /// landings().
  long landings_ = 0;
  /// fallback_landings().
  long fallback_landings_ = 0;
};

/// The single-rigid-body plant (see the top of this file).
class SrbdPlant final : public Plant {
 public:
  /// See Plant's constructor.
  SrbdPlant(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, PlantSettings settings = {},
            std::vector<Disturbance> disturbances = {});
  const char* Kind() const override { return "srbd"; }
  void Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) override;
  void ApplyInputs(const TeamInput& u) override;
  void Advance() override;

 private:
  void UpdateFeet(bool at_reset);
  std::vector<BodyAcceleration> acc_;  ///< [body]
};

}  // namespace caravan
