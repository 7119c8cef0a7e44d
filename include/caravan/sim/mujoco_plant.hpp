#pragma once
/// The full-body plant (issue 9): the team's articulated robots in MuJoCo (BuildFullBodyModel), each
/// tracking the held plan with a whole-body controller at the plant rate, in the split of Di Carlo et
/// al. (IROS 2018):
///
/// - stance legs: tau = -J_foot' f_plan (the planned ground force, world frame, through the foot's
///   translational Jacobian over the leg's joints), plus optional damping of the foot's velocity;
/// - swing legs: task-space PD along SwingFootPosition from the lift-off point to the plan's
///   foothold, re-aimed at every step, plus the leg's gravity and Coriolis torques (qfrc_bias);
/// - the arm: tau = -J_hand' [f_h; tau_h] (the plan's hand wrench on the robot, so the hand pushes the
///   payload with its negative), plus the arm's qfrc_bias and a weak joint impedance towards the grasp
///   posture;
/// - a swing foot that touches after early_contact_progress of its swing lands early (stance from then
///   on); a foot still in the air at its planned touchdown keeps descending until it touches;
/// - every torque saturates at its actuator's ctrlrange (the URDF effort) and is counted per group.
///
/// The controller reads only what a robot measures: its joint angles and velocities, its base pose and
/// twist, and foot contact flags (from MuJoCo's contact list). What the plant reports as the state is
/// the single-rigid-body estimate the MPC models: the lumped CoM at its nominal offset in the trunk
/// frame (RobotPresetDetails::com_T), the trunk's orientation and velocities; the payload's free body.
/// applied() holds what acted: the contact forces MuJoCo computed (summed per foot) and the welds'
/// wrenches on the hands.
#include <memory>
#include <vector>

#include "caravan/sim/mujoco_model.hpp"
#include "caravan/sim/plant.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// The full-body plant described at the top of this file (plant_model "mujoco").
class MujocoPlant final : public Plant {
 public:
  /// Builds and compiles the team model from `config` (BuildFullBodyModel). `gaits[i-1]` is robot i's
  /// schedule (the closed loop passes the first segments and sends the rest as ChangeGait).
  /// Throws std::invalid_argument naming the problem (a robot without a preset, invalid settings) and
  /// std::runtime_error when MuJoCo cannot compile the model.
  MujocoPlant(const SimulationConfig& config, std::vector<GaitSchedule> gaits, PlantSettings settings);
  ~MujocoPlant() override;

  const char* Kind() const override { return "mujoco"; }
  /// Resets MuJoCo to the model's keyframe "initial" (built from the same initial state the closed loop
  /// passes; `x` and `feet_W` only set the sizes and the first estimate's feet).
  void Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) override;
  /// Whole-body control of every robot for the held plan inputs `u`; the torques act over [t, t + h).
  void ApplyInputs(const TeamInput& u) override;
  /// One MuJoCo step, then the new measurements and estimates.
  void Advance() override;
  const FullBodyStatus* full_body() const override { return &status_; }

  /// The model it compiled.
  const FullBodyModel& model() const { return model_; }

 private:
  struct Impl;
  void Measure(bool count_slip);
  void UpdateLegModes();

  FullBodyModel model_;
  FullBodySettings fb_;
  FullBodyStatus status_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace caravan
