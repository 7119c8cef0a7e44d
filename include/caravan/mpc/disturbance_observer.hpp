#pragma once
/// Estimation of the external forces on each body (a push, a force the plant cut, a payload weight
/// the model does not have) from each body's measured motion and the inputs the controller commanded,
/// for Mpc::SetExternalForces (issue 10 item 4, push recovery; not in the paper).
///
/// Per body b (0 the payload, i robot i) with the model's mass m_b, over a sample of length h:
///     robot i:    d_i = m_i ((v_i(t+h) - v_i(t)) / h - g) - (sum over measured stance feet of f_f + f_h),
///     payload:    d_0 = m_0 ((v_0(t+h) - v_0(t)) / h - g) + sum_i f_h,i,
/// the force the model's (2a), (3a) leave unexplained, passed through a first-order low-pass with
/// time constant tau (d_hat += (1 - exp(-h / tau)) (d - d_hat)), and bounded to max_force x m_b |g|.
/// The commanded forces are used, not what a plant applied: a force the plant could not apply (a
/// friction cut, a foot not on the ground) shows up as a disturbance, as it would on a robot.
/// Only forces through each CoM are estimated (no torques).
///
/// Lifecycle: constructor (validates; the only allocation), Reset() with the first state, then
/// Update() once per sample. Allocation-free after construction.
#include <string>
#include <vector>

#include "caravan/model/team.hpp"

namespace caravan {

/// Options of DisturbanceObserver (scenario keys `mpc.disturbance_observer.*`).
struct DisturbanceObserverSettings {
  bool enabled = false;         ///< the closed loop estimates and feeds Mpc::SetExternalForces
  double time_constant = 0.05;  ///< tau of the residual's low-pass [s]
  double max_force = 2.0;       ///< bound on each estimate, fraction of the body's model weight m_b |g|
  bool payload = true;          ///< estimate the payload's too (false: it stays zero)
  /// Empty when valid, else a message naming the key (`mpc.disturbance_observer.<key>`).
  std::string Validate() const;
};

/// The external-force estimator described at the top of this file.
class DisturbanceObserver {
 public:
  /// `team`: the controller's model (masses, gravity); `h` the sample period [s]. Throws
  /// std::invalid_argument on bad settings or a non-positive h.
  DisturbanceObserver(const TeamDescription& team, double h, DisturbanceObserverSettings settings);

  /// Zero estimates, and `x` (R+1 bodies) as the last measured state.
  void Reset(const TeamState& x);
  /// One sample: `x` the measured state at the end of a step of length h, `u` the inputs commanded
  /// over it, `contacts` the measured contact flags over it. A non-finite sample is skipped (the
  /// estimate holds; the next difference starts from the next finite state).
  void Update(const TeamState& x, const TeamInput& u, const TeamContacts& contacts);

  /// The payload mass the model uses from now on [kg] (e.g. a PayloadEstimator's, the one handed to
  /// Mpc::SetPayload): the payload's residual must be the one of the model the controller plans with,
  /// or a mass error would be corrected twice. Throws std::invalid_argument unless positive and finite.
  void SetPayloadMass(double mass);

  /// R+1 forces, world frame [N]: [0] the payload, [i] robot i.
  const std::vector<Vec3>& estimate() const { return estimate_; }
  /// The settings it was built with.
  const DisturbanceObserverSettings& settings() const { return settings_; }

 private:
  std::vector<double> mass_;  ///< m_b
  Vec3 g_;
  double h_;
  double alpha_;  ///< 1 - exp(-h / tau)
  DisturbanceObserverSettings settings_;
  std::vector<Vec3> v_prev_;
  bool have_prev_ = false;
  std::vector<Vec3> estimate_;
};

}  // namespace caravan
