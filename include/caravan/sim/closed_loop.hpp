#pragma once
/// The closed loop (DESIGN §5): the MPC at its rate, the plant at its own, the plan's inputs held in
/// between, failure checks at every plant step; a run stops at the first fatal failure.
#include <memory>
#include <vector>

#include "caravan/mpc/mpc.hpp"
#include "caravan/sim/failures.hpp"
#include "caravan/sim/plant.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// A closed-loop run: the controller and a plant built from one SimulationConfig (what `caravan run` does,
/// without the files; a RunWriter as the observer writes them).
class ClosedLoop {
 public:
  /// Builds the controller (with config.team) and the plant (with PlantTeam(config)): config.plant_model
  /// "srbd" (SrbdPlant) or "mujoco" (MujocoPlant, which needs config.presets). Throws
  /// std::invalid_argument naming the problem when the configuration is inconsistent.
  explicit ClosedLoop(SimulationConfig config);
  ~ClosedLoop();
  ClosedLoop(const ClosedLoop&) = delete;
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  /// Runs once (the controller and the plant keep their state), from t = 0 to config.duration (or the first fatal failure, or the observer's stop). One
  /// observer row per plant time 0, h, ..., duration; one MPC callback per control step. The loop
  /// allocates nothing per step beyond what the observer does.
  RunSummary Run(RunObserver* observer = nullptr);

  /// The configuration it was built from.
  const SimulationConfig& config() const { return config_; }
  /// The plant (its state and counters after Run()).
  const Plant& plant() const { return *plant_; }
  /// The controller (for its stats and plan after Run()).
  Mpc& mpc() { return *mpc_; }

 private:
  void SetTargets(const MpcPlan& plan);
  const TeamInput& StandingOnStanceFeet(const TeamInput& u0);
  /// Delay compensation: the measured state rolled forward over [t, t + d] with the plan in force
  /// (its zero-order hold, the plant's gait, lever arms from the plant's feet, a foot touching down
  /// in the window at its target), in predicted_ and predicted_feet_.
  const TeamState& PredictState(const MpcPlan& plan, const TeamState& measured, double t, double d);
  /// Raises each robot's joint-torque peak with the plant's current step (RunSummary::joint_torque_peak).
  void AccumulateJointTorques(std::vector<RunSummary::JointTorquePeak>& peaks) const;
  /// Sends the scenario's commands and gait changes that are due at `time` (Mpc::SetCommand,
  /// Mpc::ChangeGait and Plant::ChangeGait): the scripted equivalent of a joystick.
  void SendScheduledChanges(double time);

  /// A scheduled gait change: sent at `send_time`, one horizon before it takes effect at `at`.
  struct GaitEvent {
    double send_time;
    int robot;  ///< 1..R
    double at;
    Gait gait;
  };

  SimulationConfig config_;
  std::unique_ptr<Mpc> mpc_;
  std::unique_ptr<Plant> plant_;
  MpcPlan delayed_active_;   ///< delay mode: the plan in force
  MpcPlan delayed_pending_;  ///< delay mode: the plan waiting for its solve time to elapse
  TeamInput pre_plan_;       ///< delay mode: the standing input before the first plan, on the stance feet
  TeamState predicted_, predicted_next_;  ///< delay compensation: the state one expected delay ahead
  TeamInput predicted_input_;             ///< delay compensation: the plan's input with measured lever arms
  TeamContacts predicted_contacts_;       ///< delay compensation: the plant gait's flags over a sub-step
  std::vector<std::array<Vec3, kNumFeet>> predicted_feet_;  ///< delay compensation: the feet at the plan's start
  std::vector<double> solve_ms_;
  std::vector<double> plan_costs_;  ///< cost of each MPC step's plan, for the median
  /// The plant's state as the controller measures it: the payload at its frame's origin O.
  const TeamState& Measured();
  std::vector<double> grasp_errors_;  ///< [robot-1], full-body plant
  TeamState measured_;                ///< Measured()'s buffer
  Vec3 plant_com_B_ = Vec3::Zero();   ///< the plant's payload CoM in B0 (mismatch.payload_com)
  std::unique_ptr<PayloadEstimator> estimator_;  ///< null when estimation is off
  std::unique_ptr<DisturbanceObserver> disturbance_;  ///< null when the observer is off
  TeamContacts step_contacts_;  ///< the plant's contacts over the step being taken (observer scratch)
  std::vector<GaitEvent> gait_events_;  ///< sorted by send time
  size_t next_gait_event_ = 0;
  size_t next_command_ = 0;             ///< index into config_.commands of the next one to send
};

}  // namespace caravan
