#pragma once
/// The plant of the closed loop (DESIGN §5): the team's continuous dynamics (2a)-(3b) integrated at a
/// fine step of its own, independent of the MPC's grid. The plant holds the latest plan's inputs
/// (zero-order hold: the caller passes them every step), keeps stance feet where they landed, applies
/// ground reaction forces only to stance feet, with the lever arm from the actual foot and projected
/// onto the exact friction cone, and adds scripted disturbances. Its team description may differ from
/// the controller's (model mismatch).
///
/// Lifecycle: the constructor validates and allocates; Reset() sets the initial state; then per step
/// ApplyInputs() (wrenches at the current time) and Advance() (integrate to the next time). Neither
/// allocates.
#include <array>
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

struct PlantSettings {
  double rate = 1000.0;           ///< integration rate 1/h [Hz]
  double mu = 0.8;                ///< friction coefficient of the exact cone the forces are projected on
  double swing_clearance = 0.08;  ///< apex of the logged swing spline above the higher end point [m]
  /// How far the plan's touchdown time may be from the gait's for its foothold to be used [s]. The
  /// plan's touchdown lies on its grid, up to one MPC interval after the gait's.
  double touchdown_time_tolerance = 0.05;
  /// Empty when valid, else a message naming the field.
  std::string Validate() const;
};

/// Euclidean projection of `f` onto the exact friction cone {f : |f - (f.n) n| <= mu (f.n)} with unit
/// normal `n` (world frame). Inside: unchanged; in the polar cone: zero.
Vec3 ProjectOntoFrictionCone(const Vec3& f, const Vec3& n, double mu);

/// Swing foot on a cubic spline from `p_liftoff` to `p_touchdown` (world) at `progress` in [0, 1]:
/// horizontally the cubic 3s^2 - 2s^3 (zero velocity at both ends); vertically two cubics that rise to
/// max(z_liftoff, z_touchdown) + clearance at progress 1/2 and fall to the touchdown height.
Vec3 SwingFootPosition(const Vec3& p_liftoff, const Vec3& p_touchdown, double progress, double clearance);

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
};

class Plant {
 public:
  /// `team` is the physical truth (it may differ from the controller's); `gaits[i-1]` is robot i's
  /// schedule. Throws std::invalid_argument naming the problem on an invalid team, gait count,
  /// settings or disturbance.
  Plant(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, PlantSettings settings = {},
        std::vector<Disturbance> disturbances = {});

  /// Time 0, state `x` (size R+1), feet `feet_W[i-1][f]` (world; snapped onto the terrain). Counters
  /// are cleared. Throws std::invalid_argument on wrong sizes.
  void Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W);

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
  void ApplyInputs(const TeamInput& u);
  /// Integrates (2)-(3) over one step h with the wrenches of ApplyInputs (semi-implicit Euler with the
  /// quaternion exponential), advances the time, then updates contacts, landings and swing feet.
  void Advance();
  /// ApplyInputs(u) then Advance().
  void Step(const TeamInput& u) {
    ApplyInputs(u);
    Advance();
  }

  double time() const { return static_cast<double>(step_) * h_; }
  long step_index() const { return step_; }
  double dt() const { return h_; }
  const TeamDescription& team() const { return team_; }
  const Terrain& terrain() const { return terrain_; }
  const std::vector<GaitSchedule>& gaits() const { return gaits_; }
  const PlantSettings& settings() const { return settings_; }
  const std::vector<Disturbance>& disturbances() const { return disturbances_; }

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
  const std::vector<Vec3>& disturbance_torque_W() const { return extra_torque_W_; }
  /// True when some scripted disturbance acts on `body` at any time of the run.
  bool HasDisturbance(int body) const;

  /// Sum over steps and stance feet of |f_planned - f_projected| h [N s].
  double friction_removed_impulse() const { return removed_impulse_; }
  /// Plant steps at which at least one stance force was changed by the projection.
  long friction_clipped_steps() const { return clipped_steps_; }
  /// Sum over steps of |f_planned| h on feet the plant has in swing (the plan's grid saw stance) [N s].
  double swing_force_impulse() const { return swing_impulse_; }
  long landings() const { return landings_; }
  /// Touchdowns without a usable plan target, landed at the hip projected onto the terrain.
  long fallback_landings() const { return fallback_landings_; }

 private:
  void UpdateFeet(bool at_reset);
  Vec3 HipOnTerrain(int robot, int foot) const;

  TeamDescription team_;
  Terrain terrain_;
  std::vector<GaitSchedule> gaits_;
  PlantSettings settings_;
  std::vector<Disturbance> disturbances_;
  std::vector<std::array<long, 2>> disturbance_steps_;  ///< [d]: first step, one past the last

  double h_ = 1e-3;
  long step_ = 0;
  bool inputs_applied_ = false;
  TeamState x_;                                       ///< [body]
  std::vector<BodyAcceleration> acc_;                 ///< [body]
  std::vector<std::array<PlantFoot, kNumFeet>> feet_;  ///< [robot-1][foot]
  std::vector<std::array<Vec3, kNumFeet>> feet_W_;     ///< [robot-1][foot]
  TeamContacts contacts_;                             ///< [robot-1]
  TeamInput applied_;                                 ///< [robot-1]
  std::vector<Vec3> extra_force_W_;                   ///< [body]
  std::vector<Vec3> extra_torque_W_;                  ///< [body]
  TerrainPoint terrain_point_;                        ///< scratch

  double removed_impulse_ = 0.0;
  long clipped_steps_ = 0;
  double swing_impulse_ = 0.0;
  long landings_ = 0;
  long fallback_landings_ = 0;
};

}  // namespace caravan
