#include "caravan/sim/plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }

inline double SmoothStep(double s) { return s * s * (3.0 - 2.0 * s); }

// The ground under p; NaN for a non-finite p (a diverged state is reported by the failure checks,
// and height fields must not be indexed with NaN).
inline double GroundUnder(const HeightMap& h, const Vec3& p) {
  return p.head<2>().allFinite() ? h.Height(p.x(), p.y()) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

std::string PlantSettings::Validate() const {
  if (!(rate > 0.0) || !std::isfinite(rate)) return "plant.rate must be positive and finite";
  if (!(mu >= 0.0) || !std::isfinite(mu)) return "plant.mu must be non-negative and finite";
  if (!(swing_clearance >= 0.0) || !std::isfinite(swing_clearance)) {
    return "plant.swing_clearance must be non-negative and finite";
  }
  if (!(touchdown_time_tolerance >= 0.0)) return "plant.touchdown_time_tolerance must be non-negative";
  if (!(budget_window > 0.0) || !std::isfinite(budget_window)) return "failures.budget_window must be positive";
  return {};
}

std::string FullBodySettings::Validate() const {
  const std::pair<const char*, double> positive[] = {
      {"hfield_spacing", hfield_spacing}, {"weld_timeconst", weld_timeconst}};
  for (const auto& [name, v] : positive) {
    if (!(v > 0.0) || !std::isfinite(v)) return std::string("full_body.") + name + " must be positive and finite";
  }
  const std::pair<const char*, double> non_negative[] = {
      {"leg_armature", leg_armature}, {"arm_armature", arm_armature}, {"joint_damping", joint_damping},
      {"ditch_depth", ditch_depth},   {"swing_kp", swing_kp},         {"swing_kd", swing_kd},
      {"stance_kd", stance_kd},       {"arm_kp", arm_kp},             {"arm_kd", arm_kd},
      {"late_descent_speed", late_descent_speed}};
  for (const auto& [name, v] : non_negative) {
    if (!(v >= 0.0) || !std::isfinite(v)) return std::string("full_body.") + name + " must be non-negative and finite";
  }
  if (noslip_iterations < 0 || noslip_iterations > 100) return "full_body.noslip_iterations must be in [0, 100]";
  if (!(early_contact_progress >= 0.0 && early_contact_progress <= 1.0)) {
    return "full_body.early_contact_progress must be in [0, 1]";
  }
  return {};
}

Vec3 ProjectOntoFrictionCone(const Vec3& f, const Vec3& n, double mu) {
  const double f_n = f.dot(n);
  const Vec3 f_t = f - f_n * n;
  const double s = f_t.norm();
  if (s <= mu * f_n) return f;                 // inside the cone
  if (mu * s <= -f_n) return Vec3::Zero();     // inside the polar cone: the apex is nearest
  // Nearest point on the boundary ray through the tangential direction of f.
  const double fn_new = (f_n + mu * s) / (1.0 + mu * mu);
  return fn_new * n + (mu * fn_new / s) * f_t;
}

Vec3 SwingFootPosition(const Vec3& p_liftoff, const Vec3& p_touchdown, double progress, double clearance) {
  const double s = std::clamp(progress, 0.0, 1.0);
  Vec3 p;
  p.head<2>() = p_liftoff.head<2>() + SmoothStep(s) * (p_touchdown.head<2>() - p_liftoff.head<2>());
  const double apex = std::max(p_liftoff.z(), p_touchdown.z()) + clearance;
  if (s < 0.5) {
    p.z() = p_liftoff.z() + SmoothStep(2.0 * s) * (apex - p_liftoff.z());
  } else {
    p.z() = apex + SmoothStep(2.0 * s - 1.0) * (p_touchdown.z() - apex);
  }
  return p;
}

Vec3 SwingFootPositionRate(const Vec3& p_liftoff, const Vec3& p_touchdown, double progress, double clearance) {
  if (!(progress >= 0.0 && progress <= 1.0)) return Vec3::Zero();
  const double s = progress;
  const auto rate = [](double u) { return 6.0 * u * (1.0 - u); };  // d SmoothStep / du
  Vec3 d;
  d.head<2>() = rate(s) * (p_touchdown.head<2>() - p_liftoff.head<2>());
  const double apex = std::max(p_liftoff.z(), p_touchdown.z()) + clearance;
  d.z() = s < 0.5 ? 2.0 * rate(2.0 * s) * (apex - p_liftoff.z()) : 2.0 * rate(2.0 * s - 1.0) * (p_touchdown.z() - apex);
  return d;
}

namespace {

// Progress of the nominal spline at t; 0 when the swing has no finite positive span.
inline double Progress(const SwingTrajectory& s, double t) {
  const double span = s.touchdown_time - s.liftoff_time;
  return (std::isfinite(span) && span > 0.0) ? (t - s.liftoff_time) / span : 0.0;
}

// The offset's Hermite parameter sigma in [0, 1] over [reaim_time, touchdown_time] and its span T;
// T = inf (sigma 0: the offset stays) when there is no finite touchdown.
inline double OffsetSigma(const SwingTrajectory& s, double t, double& T) {
  T = s.touchdown_time - s.reaim_time;
  if (!std::isfinite(T)) return 0.0;
  if (!(T > 0.0)) return 1.0;
  return std::clamp((t - s.reaim_time) / T, 0.0, 1.0);
}

}  // namespace

void SwingTrajectory::Start(const Vec3& p_liftoff, double t_liftoff, const Vec3& target, double t_touchdown,
                            double clear) {
  liftoff_p_W = p_liftoff;
  liftoff_time = t_liftoff;
  target_p_W = target;
  touchdown_time = t_touchdown;
  clearance = clear;
  offset_p_W.setZero();
  offset_v_W.setZero();
  reaim_time = t_liftoff;
}

void SwingTrajectory::Reaim(double t, const Vec3& target, double t_touchdown) {
  const Vec3 p = Position(t);
  const Vec3 v = Velocity(t);
  target_p_W = target;
  touchdown_time = t_touchdown;
  reaim_time = t;
  // The offset that keeps position and velocity at t on the new nominal spline.
  offset_p_W = p - SwingFootPosition(liftoff_p_W, target_p_W, Progress(*this, t), clearance);
  const double span = touchdown_time - liftoff_time;
  const Vec3 v_nominal = (std::isfinite(span) && span > 0.0)
                             ? Vec3(SwingFootPositionRate(liftoff_p_W, target_p_W, Progress(*this, t), clearance) / span)
                             : Vec3::Zero();
  offset_v_W = v - v_nominal;
}

Vec3 SwingTrajectory::Position(double t) const {
  double T = 0.0;
  const double sg = OffsetSigma(*this, t, T);
  // Cubic Hermite with value offset_p, slope offset_v at sigma 0 and zero value and slope at 1:
  // h00 = 2 s^3 - 3 s^2 + 1, h10 = s^3 - 2 s^2 + s.
  const double h00 = (2.0 * sg - 3.0) * sg * sg + 1.0;
  const double h10 = ((sg - 2.0) * sg + 1.0) * sg;
  Vec3 p = SwingFootPosition(liftoff_p_W, target_p_W, Progress(*this, t), clearance);
  p += h00 * offset_p_W;
  if (std::isfinite(T)) p += (h10 * T) * offset_v_W;
  return p;
}

Vec3 SwingTrajectory::Velocity(double t) const {
  const double span = touchdown_time - liftoff_time;
  Vec3 v = Vec3::Zero();
  if (std::isfinite(span) && span > 0.0) {
    v = SwingFootPositionRate(liftoff_p_W, target_p_W, Progress(*this, t), clearance) / span;
  }
  double T = 0.0;
  const double sg = OffsetSigma(*this, t, T);
  if (std::isfinite(T) && T > 0.0 && sg < 1.0) {
    const double d00 = 6.0 * sg * (sg - 1.0);      // h00'
    const double d10 = (3.0 * sg - 4.0) * sg + 1.0;  // h10'
    v += (d00 / T) * offset_p_W + d10 * offset_v_W;
  }
  return v;
}

Plant::Plant(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, PlantSettings settings,
             std::vector<Disturbance> disturbances)
    : team_(std::move(team)),
      terrain_(std::move(terrain)),
      gaits_(std::move(gaits)),
      settings_(settings),
      disturbances_(std::move(disturbances)) {
  if (auto e = ValidateTeam(team_); !e.empty()) throw std::invalid_argument("plant team: " + e);
  terrain_.Validate();
  if (auto e = settings_.Validate(); !e.empty()) throw std::invalid_argument(e);
  const int R = team_.num_robots();
  if (static_cast<int>(gaits_.size()) != R) {
    throw std::invalid_argument("plant: one gait schedule per robot is needed (got " +
                                std::to_string(gaits_.size()) + " for " + std::to_string(R) + " robots)");
  }
  for (GaitSchedule& g : gaits_) g.Reserve(g.segments().size() + 4);  // run-time changes reuse this
  h_ = 1.0 / settings_.rate;
  for (size_t d = 0; d < disturbances_.size(); ++d) {
    const Disturbance& dist = disturbances_[d];
    const std::string who = "disturbances[" + std::to_string(d) + "]";
    if (dist.body < 0 || dist.body > R) {
      throw std::invalid_argument(who + ".body " + std::to_string(dist.body) + " is not a body of a team of " +
                                  std::to_string(R) + " robots");
    }
    if (!std::isfinite(dist.start_time) || !(dist.duration >= 0.0) || !std::isfinite(dist.duration)) {
      throw std::invalid_argument(who + " needs a finite start time and a non-negative duration");
    }
    if (!dist.force_W.allFinite() || !dist.torque_W.allFinite()) {
      throw std::invalid_argument(who + " has a non-finite force or torque");
    }
    disturbance_steps_.push_back({std::lround(dist.start_time * settings_.rate),
                                  std::lround((dist.start_time + dist.duration) * settings_.rate)});
  }
  const auto window_steps = static_cast<size_t>(std::max(1L, std::lround(settings_.budget_window * settings_.rate)));
  removed_window_.Resize(window_steps);
  swing_window_.Resize(window_steps);
  x_.assign(Z(R + 1), BodyState{});
  feet_.assign(Z(R), {});
  feet_W_.assign(Z(R), ZeroVec3s());
  contacts_.assign(Z(R), ContactFlags{});
  applied_.assign(Z(R), RobotInput{});
  extra_force_W_.assign(Z(R + 1), Vec3::Zero());
  extra_torque_W_.assign(Z(R + 1), Vec3::Zero());
}

bool Plant::HasDisturbance(int body) const {
  for (size_t d = 0; d < disturbances_.size(); ++d) {
    if (disturbances_[d].body == body && disturbance_steps_[d][1] > disturbance_steps_[d][0]) return true;
  }
  return false;
}

SrbdPlant::SrbdPlant(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, PlantSettings settings,
                     std::vector<Disturbance> disturbances)
    : Plant(std::move(team), std::move(terrain), std::move(gaits), settings, std::move(disturbances)) {
  acc_.assign(x_.size(), BodyAcceleration{});
}

void SrbdPlant::Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) {
  ResetCommon(x, feet_W);
  UpdateFeet(true);
}

void Plant::ResetCommon(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) {
  const int R = team_.num_robots();
  if (static_cast<int>(x.size()) != R + 1 || static_cast<int>(feet_W.size()) != R) {
    throw std::invalid_argument("Plant::Reset: the state needs R+1 bodies and the feet R robots");
  }
  x_ = x;
  step_ = 0;
  inputs_applied_ = false;
  removed_impulse_ = 0.0;
  clipped_steps_ = 0;
  swing_impulse_ = 0.0;
  recorded_removed_ = 0.0;
  recorded_swing_ = 0.0;
  removed_window_.Clear();
  swing_window_.Clear();
  removed_window_peak_ = removed_window_peak_time_ = 0.0;
  swing_window_peak_ = swing_window_peak_time_ = 0.0;
  landings_ = 0;
  fallback_landings_ = 0;
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      PlantFoot& foot = feet_[Z(i)][Z(f)];
      foot = PlantFoot{};
      foot.p_W = feet_W[Z(i)][Z(f)];
      foot.p_W.z() = GroundUnder(*terrain_.height, foot.p_W);
    }
  }
  for (auto& a : applied_) a = RobotInput{};
  for (auto& v : extra_force_W_) v.setZero();
  for (auto& v : extra_torque_W_) v.setZero();
}

void Plant::UpdateDisturbances() {
  for (auto& v : extra_force_W_) v.setZero();
  for (auto& v : extra_torque_W_) v.setZero();
  for (size_t d = 0; d < disturbances_.size(); ++d) {
    if (step_ >= disturbance_steps_[d][0] && step_ < disturbance_steps_[d][1]) {
      extra_force_W_[Z(disturbances_[d].body)] += disturbances_[d].force_W;
      extra_torque_W_[Z(disturbances_[d].body)] += disturbances_[d].torque_W;
    }
  }
}

void Plant::WindowSum::Resize(size_t n) {
  values_.assign(std::max<size_t>(n, 1), 0.0);
  Clear();
}

void Plant::WindowSum::Clear() {
  std::fill(values_.begin(), values_.end(), 0.0);
  next_ = 0;
  pushes_ = 0;
  sum_ = 0.0;
}

void Plant::WindowSum::Push(double v) {
  sum_ += v - values_[next_];
  values_[next_] = v;
  next_ = (next_ + 1) % values_.size();
  // Re-sum once per lap so that the running sum's round-off cannot build up over a long run.
  if (++pushes_ % values_.size() == 0) {
    sum_ = 0.0;
    for (double x : values_) sum_ += x;
  }
}

void Plant::RecordStepCuts() {
  const double t_end = time() + h_;
  removed_window_.Push(removed_impulse_ - recorded_removed_);
  swing_window_.Push(swing_impulse_ - recorded_swing_);
  recorded_removed_ = removed_impulse_;
  recorded_swing_ = swing_impulse_;
  if (removed_window_.sum() > removed_window_peak_) {
    removed_window_peak_ = removed_window_.sum();
    removed_window_peak_time_ = t_end;
  }
  if (swing_window_.sum() > swing_window_peak_) {
    swing_window_peak_ = swing_window_.sum();
    swing_window_peak_time_ = t_end;
  }
}

void Plant::SetTouchdownTarget(int robot, int foot, const Vec3& p_W, double time) {
  PlantFoot& ft = feet_[Z(robot - 1)][Z(foot)];
  ft.has_target = true;
  ft.target_p_W = p_W;
  ft.target_time = time;
}

Vec3 Plant::HipOnTerrain(int robot, int foot) const {
  const BodyState& xi = x_[Z(robot)];
  Vec3 hip = xi.p + xi.q * team_.robots[Z(robot - 1)].hip_B[Z(foot)];
  hip.z() = GroundUnder(*terrain_.height, hip);
  return hip;
}

void SrbdPlant::UpdateFeet(bool at_reset) {
  const double t = time();
  const int R = team_.num_robots();
  for (int i = 0; i < R; ++i) {
    const GaitSchedule& gait = gaits_[Z(i)];
    const ContactFlags flags = gait.ContactsAt(t);
    for (int f = 0; f < kNumFeet; ++f) {
      PlantFoot& ft = feet_[Z(i)][Z(f)];
      const bool c = flags[Z(f)];
      bool swing_starts = false;
      if (at_reset) {
        if (!c) {
          ft.liftoff_p_W = ft.p_W;
          const double lo = gait.LastLiftoff(f, t);
          ft.liftoff_time = std::isfinite(lo) ? lo : t;
          swing_starts = true;
        }
      } else if (c && !ft.contact) {
        // Touchdown: where the latest plan put it, if that plan meant this touchdown.
        const bool use_target = ft.has_target && ft.target_p_W.allFinite() &&
                                std::abs(ft.target_time - t) <= settings_.touchdown_time_tolerance;
        Vec3 p = use_target ? ft.target_p_W : HipOnTerrain(i + 1, f);
        p.z() = GroundUnder(*terrain_.height, p);
        ft.p_W = p;
        ft.has_target = false;
        ft.last_landing_fallback = !use_target;
        ++landings_;
        if (!use_target) ++fallback_landings_;
      } else if (!c && ft.contact) {
        ft.liftoff_p_W = ft.p_W;
        ft.liftoff_time = t;
        swing_starts = true;
      }
      ft.contact = c;
      if (!c) {
        // The gait may change during a swing: ask for its end every step.
        ft.touchdown_time = gait.NextTouchdown(f, t);
        // Aim where the touchdown above will land: the plan's target if it means this touchdown, else
        // the hip projected onto the terrain.
        const bool use_target = ft.has_target && ft.target_p_W.allFinite() &&
                                std::abs(ft.target_time - ft.touchdown_time) <= settings_.touchdown_time_tolerance;
        Vec3 aim = use_target ? ft.target_p_W : HipOnTerrain(i + 1, f);
        aim.z() = GroundUnder(*terrain_.height, aim);
        if (swing_starts) {
          // From rest where the foot stands (after a reset mid-swing, over the swing's remaining time).
          ft.swing.Start(ft.p_W, t, aim, ft.touchdown_time, settings_.swing_clearance);
        } else if (aim != ft.swing.target_p_W || ft.touchdown_time != ft.swing.touchdown_time) {
          // Re-aimed (a new plan, a gait change, the moving hip): continue from where the foot is.
          ft.swing.Reaim(t, aim, ft.touchdown_time);
        }
        ft.p_W = ft.swing.Position(t);
      }
      feet_W_[Z(i)][Z(f)] = ft.p_W;
      contacts_[Z(i)][Z(f)] = c;
    }
  }
}

void Plant::ChangeGait(int robot, const Gait& gait, double time) {
  if (robot < 1 || robot > team_.num_robots()) {
    throw std::invalid_argument("plant: ChangeGait for robot " + std::to_string(robot) + " of " +
                                std::to_string(team_.num_robots()));
  }
  GaitSchedule& schedule = gaits_[Z(robot - 1)];
  schedule.DropSegmentsBefore(this->time());  // bounded; queries from now on, Last* included, are unchanged
  schedule.ChangeGait(time, gait);
}

void SrbdPlant::ApplyInputs(const TeamInput& u) {
  const int R = team_.num_robots();
  const double mu = settings_.mu;
  bool clipped = false;
  for (int i = 0; i < R; ++i) {
    const RobotInput& ui = u[Z(i)];
    RobotInput& ai = applied_[Z(i)];
    const Vec3& p_i = x_[Z(i + 1)].p;
    for (int f = 0; f < kNumFeet; ++f) {
      const Vec3& p_foot = feet_W_[Z(i)][Z(f)];
      ai.r_W[Z(f)] = p_foot - p_i;  // lever arm from the actual foot
      const Vec3& f_plan = ui.f_W[Z(f)];
      if (contacts_[Z(i)][Z(f)]) {
        if (p_foot.head<2>().allFinite()) {
          terrain_.height->Evaluate(p_foot.x(), p_foot.y(), terrain_point_);
        } else {
          terrain_point_.normal = Vec3::UnitZ();
        }
        const Vec3 f_cone = ProjectOntoFrictionCone(f_plan, terrain_point_.normal, mu);
        const double removed = (f_plan - f_cone).norm();
        if (std::isfinite(removed)) {
          removed_impulse_ += removed * h_;
          clipped = clipped || removed > 1e-9 * (1.0 + f_plan.norm());
        }
        ai.f_W[Z(f)] = f_cone;
      } else {
        ai.f_W[Z(f)].setZero();
        const double lost = f_plan.norm();
        if (std::isfinite(lost)) swing_impulse_ += lost * h_;
      }
    }
    ai.f_h = ui.f_h;  // on the robot at the handle; the payload receives the negative
    ai.tau_h = ui.tau_h;
  }
  if (clipped) ++clipped_steps_;
  RecordStepCuts();
  UpdateDisturbances();
  // (2a)-(3b) with the applied wrenches.
  ContinuousDynamics(team_, x_, applied_, contacts_, acc_, &extra_force_W_, &extra_torque_W_);
  inputs_applied_ = true;
}

void SrbdPlant::Advance() {
  if (!inputs_applied_) throw std::logic_error("SrbdPlant::Advance needs ApplyInputs first");
  for (size_t b = 0; b < x_.size(); ++b) {
    BodyState& xb = x_[b];
    xb.v += h_ * acc_[b].a;               // velocities first ...
    xb.w += h_ * acc_[b].wdot;
    xb.p += h_ * xb.v;                    // ... then positions with the new velocities
    xb.q = xb.q * QuatExp(h_ * xb.w);     // Lie-group update, body-frame angular velocity
  }
  ++step_;
  inputs_applied_ = false;
  UpdateFeet(false);
}

}  // namespace caravan
