#include "caravan/sim/closed_loop.hpp"

#include "caravan/model/leg_kinematics.hpp"
#include "caravan/sim/mujoco_plant.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }
using Clock = std::chrono::steady_clock;

constexpr double kPi = 3.14159265358979323846;

double WrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

SimulationConfig Validated(SimulationConfig config) {
  if (auto e = config.Validate(); !e.empty()) throw std::invalid_argument(e);
  if (config.plant_model == "mujoco") {
    // Reach (8a)-(8b) is the single-rigid-body model's limit; the articulated robot's joints and the
    // weld are the real ones, checked by fallen and grasp_torn. Counted, never fatal there.
    config.failures.fatal[static_cast<size_t>(FailureCheck::kGripLost)] = false;
    config.failures.fatal[static_cast<size_t>(FailureCheck::kLegOverextension)] = false;
    // The cut budgets are the single-rigid-body plant's (issue 10): there a cut force is simply gone.
    // The full-body plant's swing_force_impulse also holds feet that lost the ground, which its
    // whole-body controller handles; counted, never fatal, there.
    config.failures.fatal[static_cast<size_t>(FailureCheck::kFrictionCutoff)] = false;
    config.failures.fatal[static_cast<size_t>(FailureCheck::kSwingForceDropped)] = false;
  }
  if (auto e = config.mpc.Validate(); !e.empty()) throw std::invalid_argument(e);
  return config;
}

// Each robot's first gait only: the later segments reach the controller and the plant as
// ChangeGait calls during the run.
std::vector<GaitSchedule> InitialGaits(const std::vector<GaitSchedule>& schedules) {
  std::vector<GaitSchedule> out;
  for (const GaitSchedule& s : schedules) out.emplace_back(s.segments().front().gait, s.phase_shift());
  return out;
}

// The plan's landing point is on its grid, up to one shooting interval after the gait's touchdown.
PlantSettings PlantSettingsFor(const SimulationConfig& config) {
  PlantSettings s = config.plant;
  s.touchdown_time_tolerance = config.mpc.ocp.dt + 2.0 / s.rate;
  s.budget_window = config.failures.budget_window;
  return s;
}

std::unique_ptr<Plant> MakePlant(const SimulationConfig& config) {
  if (config.plant_model == "mujoco") {
    return std::make_unique<MujocoPlant>(config, InitialGaits(config.gaits), PlantSettingsFor(config));
  }
  return std::make_unique<SrbdPlant>(PlantTeam(config), config.terrain, InitialGaits(config.gaits),
                                     PlantSettingsFor(config), config.disturbances);
}

// The payload reference of `plan` at `time`, interpolated between its stages.
void ReferenceAt(const MpcPlan& plan, double time, BodyState& ref, double& yaw) {
  const auto& refs = plan.payload_reference;
  const int N = static_cast<int>(refs.size()) - 1;
  if (N <= 0 || !(plan.dt > 0.0)) {
    ref = refs.front();
  } else {
    const double s = std::clamp((time - plan.t0) / plan.dt, 0.0, static_cast<double>(N));
    const int k = std::min(static_cast<int>(std::floor(s)), N - 1);
    const double a = s - k;
    const BodyState& r0 = refs[Z(k)];
    const BodyState& r1 = refs[Z(k + 1)];
    ref.p = (1.0 - a) * r0.p + a * r1.p;
    ref.v = (1.0 - a) * r0.v + a * r1.v;
    ref.w = (1.0 - a) * r0.w + a * r1.w;
    ref.q = r0.q.slerp(a, r1.q);
  }
  yaw = Yaw(ref.q);
}

}  // namespace

ClosedLoop::ClosedLoop(SimulationConfig config)
    : config_(Validated(std::move(config))),
      mpc_(std::make_unique<Mpc>(config_.team, config_.terrain, InitialGaits(config_.gaits), CommandSchedule{},
                                 config_.mpc)),
      plant_(MakePlant(config_)) {
  // A scripted gait change is sent one horizon (plus the sample before stage 0) ahead, so that the
  // plan sees it coming over its whole horizon, as it would from a mission plan.
  const double lookahead = (config_.mpc.ocp.horizon + 1) * config_.mpc.ocp.dt;
  for (size_t i = 0; i < config_.gaits.size(); ++i) {
    const auto& segments = config_.gaits[i].segments();
    for (size_t j = 1; j < segments.size(); ++j) {
      gait_events_.push_back(GaitEvent{std::max(0.0, segments[j].start_time - lookahead), static_cast<int>(i + 1),
                                       segments[j].start_time, segments[j].gait});
    }
  }
  std::stable_sort(gait_events_.begin(), gait_events_.end(),
                   [](const GaitEvent& a, const GaitEvent& b) { return a.send_time < b.send_time; });
  // Same shapes as the controller's plan, so that copying one in delay mode does not allocate.
  delayed_active_ = mpc_->plan();
  delayed_pending_ = mpc_->plan();
  grasp_errors_.assign(Z(config_.team.num_robots()), 0.0);
  measured_.assign(Z(config_.team.num_robots() + 1), BodyState{});
  plant_com_B_ = PlantPayloadCom(config_);
  if (config_.payload_estimation.enabled) {
    estimator_ = std::make_unique<PayloadEstimator>(config_.team.payload, config_.team.gravity, 1.0 / config_.plant.rate,
                                                    config_.payload_estimation);
  }
  if (config_.disturbance_observer.enabled) {
    disturbance_ = std::make_unique<DisturbanceObserver>(config_.team, 1.0 / config_.plant.rate,
                                                         config_.disturbance_observer);
  }
  step_contacts_.assign(Z(config_.team.num_robots()), ContactFlags{});
  solve_ms_.reserve(Z(static_cast<int>(std::ceil(config_.duration * config_.mpc_rate)) + 8));
  plan_costs_.reserve(solve_ms_.capacity());
}

ClosedLoop::~ClosedLoop() = default;

const TeamState& ClosedLoop::Measured() {
  measured_ = plant_->state();  // same size: no allocation
  if (plant_com_B_ != Vec3::Zero()) measured_[0] = BodyPointState(measured_[0], -plant_com_B_);  // O = C - R c
  return measured_;
}

const TeamInput& ClosedLoop::StandingOnStanceFeet(const TeamInput& u0) {
  // A robot whose loaded feet are all on the ground keeps its standing input. Otherwise its standing
  // foot force, summed, is spread equally over the feet the plant has on the ground now: the plant's
  // gait runs from t = 0, so a swing foot would be asked to hold its share (and the plant would drop
  // it) while the first solve is computed. In flight the force stays on the feet and the plant drops
  // and counts it.
  pre_plan_ = u0;  // same shapes after the first call: no allocation
  for (size_t i = 0; i < pre_plan_.size(); ++i) {
    const ContactFlags& c = plant_->contacts()[i];
    int stance = 0;
    bool loaded_swing = false;
    Vec3 total = Vec3::Zero();
    for (int f = 0; f < kNumFeet; ++f) {
      stance += c[Z(f)] ? 1 : 0;
      loaded_swing = loaded_swing || (!c[Z(f)] && u0[i].f_W[Z(f)] != Vec3::Zero());
      total += u0[i].f_W[Z(f)];
    }
    if (stance == 0 || !loaded_swing) continue;
    for (int f = 0; f < kNumFeet; ++f) {
      pre_plan_[i].f_W[Z(f)] = c[Z(f)] ? Vec3(total / stance) : Vec3::Zero();
    }
  }
  return pre_plan_;
}

const TeamState& ClosedLoop::PredictState(const MpcPlan& plan, const TeamState& measured, double t, double d) {
  const TeamDescription& team = mpc_->team();
  predicted_ = measured;  // same shapes after the first call: no allocation
  predicted_contacts_.resize(plant_->contacts().size());
  predicted_feet_ = plant_->feet_W();  // same shapes after the first call: no allocation
  predicted_next_ = measured;
  // The model integrates the payload's CoM: O -> C and back (as the controller does).
  const Vec3 com = mpc_->payload_com();
  predicted_[0] = BodyPointState(predicted_[0], com);
  const double end = t + d;
  for (double tau = t; tau < end - 1e-12;) {
    // Steps of at most the plant's interval, up to the next boundary of the plan's shooting grid (its
    // input is held over an interval).
    const double k = std::floor((tau - plan.t0) / plan.dt + 1e-9);
    const double h = std::min({end, plan.t0 + (k + 1.0) * plan.dt, tau + 1.0 / config_.plant.rate}) - tau;
    // The feet in stance over the sub-step: the plant's gait (a touchdown or liftoff inside the solve);
    // a foot that touches down in it stands where the plan in force aims it.
    for (size_t i = 0; i < predicted_contacts_.size(); ++i) {
      predicted_contacts_[i] = plant_->gaits()[i].ContactsAt(tau);
      for (int f = 0; f < kNumFeet; ++f) {
        const PlantFoot& foot = plant_->feet()[i][Z(f)];
        if (predicted_contacts_[i][Z(f)] && !plant_->contacts()[i][Z(f)] && foot.has_target) {
          predicted_feet_[i][Z(f)] = foot.target_p_W;
        }
      }
    }
    predicted_input_ = plan.InputAt(tau);
    for (size_t i = 0; i < predicted_input_.size(); ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        predicted_input_[i].r_W[Z(f)] = predicted_feet_[i][Z(f)] - predicted_[i + 1].p;
      }
    }
    DiscreteStep(team, h, predicted_, predicted_input_, predicted_contacts_, predicted_next_);
    std::swap(predicted_, predicted_next_);
    tau += h;
  }
  predicted_[0] = BodyPointState(predicted_[0], -com);
  return predicted_;
}

void ClosedLoop::SetTargets(const MpcPlan& plan) {
  const int R = config_.team.num_robots();
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      const PlannedFoothold& td = plan.next_touchdown[Z(i)][Z(f)];
      if (td.valid && td.p_W.allFinite()) plant_->SetTouchdownTarget(i + 1, f, td.p_W, td.time);
    }
  }
}

void ClosedLoop::SendScheduledChanges(double time) {
  const CommandSchedule& commands = config_.commands;
  bool command_due = false;
  while (next_command_ < commands.size() && commands[next_command_].start_time <= time + 1e-9) {
    ++next_command_;
    command_due = true;
  }
  if (command_due) mpc_->SetCommand(commands[next_command_ - 1].command);
  while (next_gait_event_ < gait_events_.size() && gait_events_[next_gait_event_].send_time <= time + 1e-9) {
    const GaitEvent& e = gait_events_[next_gait_event_++];
    mpc_->ChangeGait(e.robot, e.gait, e.at);
    plant_->ChangeGait(e.robot, e.gait, e.at);
  }
}

void ClosedLoop::AccumulateJointTorques(std::vector<RunSummary::JointTorquePeak>& peaks) const {
  if (const FullBodyStatus* fb = plant_->full_body()) {
    // The actuators' applied torques: 12 leg joints first, LF RF LH RH x (hip, thigh, calf).
    for (size_t i = 0; i < peaks.size() && i < fb->robots.size(); ++i) {
      const FullBodyRobotStatus& st = fb->robots[i];
      for (size_t n = 0; n < 12 && n < st.tau.size(); ++n) {
        const int j = static_cast<int>(n % 3);
        peaks[i].torque(j) = std::max(peaks[i].torque(j), std::abs(st.tau[n]));
        if (n < st.tau_limit.size()) peaks[i].limit(j) = st.tau_limit[n];
      }
    }
    return;
  }
  // srbd: the applied ground forces through the closed-form leg at the plant's trunk and feet.
  for (size_t i = 0; i < peaks.size(); ++i) {
    // The state and feet after the step, with the forces applied over it: trajectory.csv's row.
    const RobotInput& a = plant_->applied()[i];
    const BodyState& body = plant_->state()[i + 1];
    const Mat3 R_WB = body.q.toRotationMatrix();
    for (int f = 0; f < kNumFeet; ++f) {
      const Vec3& f_W = a.f_W[static_cast<size_t>(f)];
      if (f_W.squaredNorm() == 0.0) continue;  // swing foot
      const Vec3 r_W = plant_->feet_W()[i][static_cast<size_t>(f)] - body.p;
      Vec3 tau = Vec3::Zero();
      if (StanceLegTorques(plant_->team().robots[i], f, R_WB, r_W, f_W, &tau) !=
          LegIkStatus::kOk) {
        ++peaks[i].unreachable_steps;
        continue;
      }
      peaks[i].torque = peaks[i].torque.cwiseMax(tau.cwiseAbs());
    }
  }
}

RunSummary ClosedLoop::Run(RunObserver* observer) {
  RunSummary sum;
  TeamState x0;
  std::vector<std::array<Vec3, kNumFeet>> feet0;
  TeamInput u0;
  InitialTeamState(config_, x0, feet0, u0);
  {
    // x0 is the controller's view, the payload at its frame's origin; the plant integrates its CoM.
    TeamState x0_plant = x0;
    x0_plant[0] = BodyPointState(x0[0], plant_com_B_);
    plant_->Reset(x0_plant, feet0);
  }
  if (estimator_) {
    estimator_->Reset(Measured()[0]);
    mpc_->SetPayload(config_.team.payload.mass, Vec3::Zero());
  }
  if (disturbance_) {
    disturbance_->SetPayloadMass(config_.team.payload.mass);
    disturbance_->Reset(Measured());
    mpc_->SetExternalForces(disturbance_->estimate());
  }
  const double sag_from = std::max(0.0, config_.duration - RunSummary::kSagWindow);
  double sag_sum = 0.0;
  long sag_samples = 0;
  solve_ms_.clear();
  plan_costs_.clear();
  sum.hand_wrench_peak.assign(plant_->applied().size(), RunSummary::HandWrenchPeak{});
  sum.joint_torque_peak.assign(plant_->applied().size(), RunSummary::JointTorquePeak{});
  for (size_t i = 0; i < sum.joint_torque_peak.size(); ++i) {
    sum.joint_torque_peak[i].limit = plant_->team().robots[i].leg_torque_limit;
  }

  const long last_step = std::lround(config_.duration * config_.plant.rate);
  const double mpc_period = 1.0 / config_.mpc_rate;
  const bool delay = config_.delay_by_solve_time;
  long mpc_index = 0;
  double next_mpc_time = 0.0;
  const MpcPlan* active = nullptr;
  bool pending = false;
  const bool first_before_start = config_.solve_time.first_solve == "before_start";
  double expected_delay = 0.0;  // delay compensation: the last step's delay [s]
  double last_plan_time = -std::numeric_limits<double>::infinity();
  double pending_time = 0.0;

  FailureReport report;
  const double team_weight = TeamWeight(plant_->team());
  BodyState ref = x0[0];
  double ref_yaw = Yaw(x0[0].q);
  const Vec2 start_xy = x0[0].p.head<2>();
  double pos_sq = 0.0, yaw_sq = 0.0, vel_sum = 0.0;
  long vel_samples = 0;

  const auto wall_start = Clock::now();
  for (long k = 0;; ++k) {
    const double t = plant_->time();
    if (const FullBodyStatus* fb = plant_->full_body()) {
      for (size_t i = 0; i < fb->robots.size(); ++i) grasp_errors_[i] = fb->robots[i].grasp_error;
    }
    CheckFailures(plant_->team(), plant_->terrain(), config_.failures, t, plant_->state(), plant_->feet_W(),
                  plant_->contacts(), report, plant_->full_body() ? &grasp_errors_ : nullptr);
    // What the plant cut from the inputs applied up to t (zero before the first step).
    CheckBudgets(config_.failures, team_weight, t, plant_->friction_removed_window(), plant_->swing_force_window(),
                 report);
    for (int c = 0; c < kNumFailureChecks; ++c) {
      if (report.fired[Z(c)]) ++sum.failure_counts[Z(c)];
    }
    const FailureEvent* fatal = report.FirstFatal(config_.failures);

    // A plan whose solve time has passed goes into force first: the next solve may start at the
    // same instant (when a solve takes longer than the MPC period) and must neither overwrite it
    // unapplied nor predict from the plan it replaces.
    if (delay && pending && t >= pending_time) {
      std::swap(delayed_active_, delayed_pending_);
      active = &delayed_active_;
      pending = false;
      SetTargets(*active);
    }

    if (!fatal && k < last_step && t >= next_mpc_time - 1e-9) {
      SendScheduledChanges(t);
      if (estimator_) mpc_->SetPayload(estimator_->estimate().mass, estimator_->estimate().com_B);
      // The observer's payload residual is the model's: with the estimated mass once there is one.
      if (estimator_ && disturbance_) disturbance_->SetPayloadMass(estimator_->estimate().mass);
      if (disturbance_) mpc_->SetExternalForces(disturbance_->estimate());
      const TeamState& measured = Measured();
      // Delay compensation: the plan starts at the first instant of the MPC grid (its plant row) at or
      // after the time this solve is expected to be done (the last step's delay; the solve was started
      // that much ahead of it), from the state the plan in force will have taken the team to by then;
      // the plan in force stays until that instant.
      double t_plan = t;
      const TeamState* x_plan = &measured;
      const bool compensated = delay && config_.solve_time.compensate && active && expected_delay > 0.0;
      if (compensated) {
        const long instant = std::max<long>(
            mpc_index, static_cast<long>(std::ceil((t + expected_delay) / mpc_period - 1e-9)));
        mpc_index = instant;
        // On the plant's rows, like the steps without delay (its first row at or after the instant).
        const double rows = std::ceil(static_cast<double>(instant) * mpc_period * config_.plant.rate - 1e-9);
        t_plan = std::max(rows / config_.plant.rate, last_plan_time);
        x_plan = &PredictState(*active, measured, t, t_plan - t);
      }
      last_plan_time = t_plan;
      const auto t_solve = Clock::now();
      const MpcPlan& plan = mpc_->Step(t_plan, *x_plan, compensated ? predicted_feet_ : plant_->feet_W());
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t_solve).count();
      const MpcStats& stats = mpc_->stats();
      ++sum.mpc_steps;
      solve_ms_.push_back(ms);
      ++sum.status_counts[Z(static_cast<int>(stats.status))];
      if (stats.used_previous_plan) ++sum.used_previous_plan;
      // A rejected call (invalid time or input) solved nothing and reports no plan quality.
      if (stats.status != SqpStatus::kInvalidTime && stats.status != SqpStatus::kInvalidInput) {
        plan_costs_.push_back(stats.cost);
        if (stats.over_tolerance != ConstraintKind::kCount) ++sum.plan_over_tolerance_steps;
        if (stats.over_tolerance != ConstraintKind::kCount && Succeeded(stats.status)) ++sum.plan_over_tolerance_successes;
        for (int c = 0; c < kNumConstraintKinds; ++c) {
          sum.plan_violation_max[Z(c)] = std::max(sum.plan_violation_max[Z(c)], stats.max_violation[Z(c)]);
        }
      }
      if (observer) observer->OnMpcStep(MpcStepView{t_plan, plan, stats, ms});
      ++mpc_index;
      next_mpc_time = static_cast<double>(mpc_index) * mpc_period;
      const bool ready_at_start = mpc_index == 1 && first_before_start;
      if (delay && !ready_at_start) {
        delayed_pending_ = plan;
        pending = true;
        expected_delay = 1e-3 * config_.solve_time.DelayMs(ms, stats.iterations);
        pending_time = compensated ? std::max(t + expected_delay, t_plan) : t + expected_delay;
        // A real controller starts its next solve only when this one is done; with the compensation,
        // one expected delay ahead of its instant of the grid.
        // (On the plant's rows: the last one that leaves the whole delay before the instant.)
        if (config_.solve_time.compensate) {
          next_mpc_time = std::floor((next_mpc_time - expected_delay) * config_.plant.rate + 1e-9) / config_.plant.rate;
        }
        // Not before this plan is in force: one plan waits at a time.
        next_mpc_time = std::max(next_mpc_time, pending_time);
      } else if (delay) {
        delayed_active_ = plan;  // same shapes: no allocation
        active = &delayed_active_;
        SetTargets(*active);
      } else {
        active = &plan;
        SetTargets(plan);
      }
    }

    // Zero-order hold of the plan in force; before any plan (delay mode) the standing input.
    const TeamInput& commanded = active ? active->InputAt(t) : StandingOnStanceFeet(u0);
    plant_->ApplyInputs(commanded);
    if (active) ReferenceAt(*active, t, ref, ref_yaw);

    const BodyState& payload = plant_->state()[0];
    if (payload.p.allFinite()) {
      const double e_pos = (payload.p.head<2>() - ref.p.head<2>()).norm();
      const double e_yaw = std::abs(WrapAngle(Yaw(payload.q) - ref_yaw));
      sum.position_error_max = std::max(sum.position_error_max, e_pos);
      sum.yaw_error_max = std::max(sum.yaw_error_max, e_yaw);
      pos_sq += e_pos * e_pos;
      yaw_sq += e_yaw * e_yaw;
      sum.payload_max_displacement = std::max(sum.payload_max_displacement, (payload.p.head<2>() - start_xy).norm());
      if (t >= config_.velocity_error_from - 1e-9) {
        const VelocityCommand cmd = CommandAt(config_.commands, t);
        const double c = std::cos(ref_yaw), s = std::sin(ref_yaw);
        const Vec2 v_cmd(c * cmd.vx - s * cmd.vy, s * cmd.vx + c * cmd.vy);
        const double e_vel = (payload.v.head<2>() - v_cmd).norm();
        vel_sum += e_vel;
        ++vel_samples;
        sum.velocity_error_max = std::max(sum.velocity_error_max, e_vel);
      }
    }
    if (t >= sag_from - 1e-9) {
      // The reference of the payload frame's origin: the modelled CoM's, moved back by the model's c.
      const double z_ref_O = ref.p.z() - (ref.q * mpc_->payload_com()).z();
      const double z_O = payload.p.z() - (payload.q * plant_com_B_).z();
      if (std::isfinite(z_ref_O - z_O)) {
        sag_sum += z_ref_O - z_O;
        ++sag_samples;
      }
    }
    ++sum.plant_steps;
    for (size_t i = 0; i < sum.hand_wrench_peak.size(); ++i) {
      const RobotInput& a = plant_->applied()[i];
      sum.hand_wrench_peak[i].force = std::max(sum.hand_wrench_peak[i].force, a.f_h.norm());
      sum.hand_wrench_peak[i].torque = std::max(sum.hand_wrench_peak[i].torque, a.tau_h.norm());
    }
    AccumulateJointTorques(sum.joint_torque_peak);
    if (observer) {
      observer->OnPlantStep(PlantStepView{*plant_, ref, ref_yaw, estimator_ ? &estimator_->estimate() : nullptr,
                                          disturbance_ ? &disturbance_->estimate() : nullptr});
    }

    if (fatal) {
      sum.outcome = RunOutcome::kFailed;
      sum.failure = *fatal;
      break;
    }
    if (k >= last_step) break;
    if (observer && observer->StopRequested()) {
      sum.outcome = RunOutcome::kInterrupted;
      break;
    }
    if (disturbance_) {
      for (size_t i = 0; i < step_contacts_.size(); ++i) step_contacts_[i] = plant_->contacts()[i];
    }
    plant_->Advance();
    if (disturbance_) disturbance_->Update(Measured(), commanded, step_contacts_);
    // The hands' wrenches of the step just taken (srbd: applied; mujoco: measured at the welds) and
    // the motion they caused.
    if (estimator_) estimator_->Update(Measured()[0], plant_->applied());
  }
  sum.wall_time = std::chrono::duration<double>(Clock::now() - wall_start).count();

  sum.simulated_time = plant_->time();
  sum.real_time_factor = sum.wall_time > 0.0 ? sum.simulated_time / sum.wall_time : 0.0;
  const double n = static_cast<double>(std::max<long>(sum.plant_steps, 1));
  sum.position_error_rms = std::sqrt(pos_sq / n);
  sum.yaw_error_rms = std::sqrt(yaw_sq / n);
  sum.velocity_error_mean =
      vel_samples > 0 ? vel_sum / static_cast<double>(vel_samples) : std::numeric_limits<double>::quiet_NaN();
  if (vel_samples == 0) sum.velocity_error_max = std::numeric_limits<double>::quiet_NaN();
  sum.friction_removed_impulse = plant_->friction_removed_impulse();
  sum.friction_clipped_steps = plant_->friction_clipped_steps();
  sum.swing_force_impulse = plant_->swing_force_impulse();
  sum.budget_window = config_.failures.budget_window;
  sum.friction_removed_window_peak = plant_->friction_removed_window_peak();
  sum.friction_removed_window_peak_time = plant_->friction_removed_window_peak_time();
  sum.friction_cutoff_limit = config_.failures.friction_cutoff_budget * team_weight * sum.budget_window;
  sum.swing_force_window_peak = plant_->swing_force_window_peak();
  sum.swing_force_window_peak_time = plant_->swing_force_window_peak_time();
  sum.swing_force_limit = config_.failures.swing_force_budget * team_weight * sum.budget_window;
  sum.landings = plant_->landings();
  sum.fallback_landings = plant_->fallback_landings();
  sum.payload_final_position = plant_->state()[0].p;
  sum.payload_sag_from = sag_from;
  sum.payload_sag = sag_samples > 0 ? sag_sum / static_cast<double>(sag_samples) : std::numeric_limits<double>::quiet_NaN();
  if (estimator_) sum.payload_estimate = estimator_->estimate();
  sum.plant = plant_->Kind();
  if (const FullBodyStatus* fb = plant_->full_body()) sum.full_body = *fb;
  if (!solve_ms_.empty()) {
    std::vector<double> sorted = solve_ms_;
    std::sort(sorted.begin(), sorted.end());
    const size_t m = sorted.size();
    sum.solve_ms_median = m % 2 == 1 ? sorted[m / 2] : 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]);
    const size_t rank = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(m)));
    sum.solve_ms_p99 = sorted[std::clamp<size_t>(rank, 1, m) - 1];
    sum.solve_ms_max = sorted.back();
    double total = 0.0;
    for (double v : sorted) total += v;
    sum.solve_ms_mean = total / static_cast<double>(m);
  }
  if (!plan_costs_.empty()) {
    std::vector<double> sorted = plan_costs_;
    std::sort(sorted.begin(), sorted.end());
    const size_t m = sorted.size();
    sum.plan_cost_median = m % 2 == 1 ? sorted[m / 2] : 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]);
    sum.plan_cost_max = sorted.back();
    for (double c : sorted) {
      if (!(c <= RunSummary::kCostOutlierFactor * sum.plan_cost_median)) ++sum.plan_cost_outlier_steps;
    }
  }
  return sum;
}

}  // namespace caravan
