#pragma once
/// Online estimation of the payload's mass and CoM offset (issue 10 item 5; not in the paper) from the
/// wrenches the hands apply to it and its measured motion, for Mpc::SetPayload.
///
/// The payload frame B0 has its origin O where the controller's model puts the CoM (the handles are
/// given from O). The estimator is given O's state and, per step, the hands' wrenches; it estimates
///  - the mass m from Newton's law            m (a_C - g) = F,   F = sum_i F_i  (the hands' forces),
///  - the CoM offset c (in B0, from O) from the torque balance about the CoM, written about O:
///        c x F_B = M_B - (I Omegadot + Omega x I Omega),
///    F_B = R^T F and M_B = R^T sum_i (R p_h,i x F_i + T_i) the hands' force and moment about O in B0.
///    The component of c along F (vertical when level) is unobservable and stays at its prior 0;
///    rotations (Omegadot) are down-weighted, so c is learned mainly while the payload is still.
/// Both are exponentially weighted least squares (recursive least squares with forgetting factor
/// lambda = exp(-h / time_constant), in information form), with a leaky prior at the nominal mass
/// and a zero offset that keeps them defined when nothing is observed. Velocities and wrenches pass
/// the same first-order low-pass filter, so the filtered equations still hold exactly (a linear
/// filter commutes with the linear regression) while the differenced accelerations lose their
/// noise. The estimate is clamped to [mass_min, mass_max] x the nominal mass and |c| <= max_com_offset.
///
/// A disturbance on the payload itself is not measured and biases the estimate; the time constant
/// (seconds) keeps a push of a fraction of a second from moving it much. Pushes on the robots reach
/// the payload only through the hands, which are measured: they do not bias it.
///
/// Lifecycle: constructor (validates, allocates nothing later), Reset() with the first state, then
/// Update() once per plant step. Allocation-free.
#include <string>
#include <vector>

#include "caravan/model/team.hpp"

namespace caravan {

/// Options of PayloadEstimator (scenario keys `mpc.payload_estimation.*`).
struct PayloadEstimatorSettings {
  bool enabled = false;          ///< the closed loop estimates and feeds Mpc::SetPayload
  double time_constant = 2.0;    ///< T of the forgetting factor lambda = exp(-h / T) [s]
  double filter_time_constant = 0.03;  ///< tau of the low-pass on velocities and wrenches [s]
  double mass_min = 0.25;        ///< lower bound of the estimate, fraction of the nominal mass
  double mass_max = 4.0;         ///< upper bound, fraction of the nominal mass
  double max_com_offset = 0.5;   ///< bound on |c| [m]
  /// Weight of the prior (nominal mass, zero offset) relative to the data's steady-state weight.
  double prior_weight = 1e-3;
  /// Angular acceleration at which a sample's torque equation counts half [rad/s^2].
  double still_angular_acceleration = 0.5;
  /// Empty when valid, else a message naming the key (`mpc.payload_estimation.<key>`).
  std::string Validate() const;
};

/// The estimate and its confidence.
struct PayloadEstimate {
  double mass = 0.0;               ///< m^0 [kg]
  Vec3 com_B = Vec3::Zero();       ///< c, CoM in B0 from its origin [m]
  double mass_std = 0.0;           ///< 1-sigma of the mass from the residuals and the information [kg]
  Vec3 com_std = Vec3::Zero();     ///< 1-sigma per axis of c [m] (large along the unobservable axis)
  double samples = 0.0;            ///< effective number of samples in the window, sum of lambda^k
  /// Share of the information on m, and on each axis of c, that came from the data rather than the
  /// prior, in [0, 1]: near 1 once observed; the axis of c along gravity stays near 0 while level.
  double mass_observed = 0.0;
  /// See mass_observed: per axis of c, B0 axes.
  Vec3 com_observed = Vec3::Zero();
};

/// The payload mass and CoM estimator described at the top of this file.
class PayloadEstimator {
 public:
  /// `nominal`: the controller's payload (mass, inertia, handles p_B0 from O, one per robot);
  /// `gravity` world [m/s^2]; `h` the sample period [s]. Throws std::invalid_argument on bad settings.
  PayloadEstimator(const PayloadDescription& nominal, const Vec3& gravity, double h, PayloadEstimatorSettings settings);

  /// Starts afresh from the prior with the payload frame's state at the first sample.
  void Reset(const BodyState& payload_O);
  /// One sample: `payload_O` the payload frame's state at the end of a step of length h, `hands`
  /// [robot-1] the hand wrenches that acted over that step as TeamInput has them (f_h, tau_h on the
  /// robot, at the handle; the payload receives -f_h, -tau_h). Non-finite samples are skipped.
  void Update(const BodyState& payload_O, const TeamInput& hands);

  /// The current estimate (the prior before the first Update).
  const PayloadEstimate& estimate() const { return estimate_; }
  /// The settings it was built with.
  const PayloadEstimatorSettings& settings() const { return settings_; }

 private:
  PayloadDescription nominal_;
  Vec3 g_;
  double h_;
  PayloadEstimatorSettings settings_;
  double lambda_;     ///< forgetting factor per sample
  double alpha_;      ///< low-pass coefficient per sample
  BodyState prev_;    ///< last sample's state (O)
  Vec3 v_f_ = Vec3::Zero(), w_f_ = Vec3::Zero();  ///< filtered pdot_O (world), Omega (body)
  Vec3 F_f_ = Vec3::Zero();   ///< filtered sum of the hand forces on the payload, world [N]
  Vec3 F_Bf_ = Vec3::Zero();  ///< the same in B0 [N]
  Vec3 M_Bf_ = Vec3::Zero();  ///< filtered moment of the hands about O, B0 [N m]
  Vec3 g_f_ = Vec3::Zero();   ///< filtered gravity (the filters start from zero together) [m/s^2]
  double samples_ = 0.0;
  // Information form of the two least-squares problems and their residual statistics.
  double S_m_ = 0.0, b_m_ = 0.0, res_m_ = 0.0;
  Mat3 S_c_ = Mat3::Zero();
  Vec3 b_c_ = Vec3::Zero();
  double res_c_ = 0.0, weight_c_ = 0.0;
  double prior_m_ = 0.0;      ///< information added per sample by the mass prior
  double prior_c_ = 0.0;      ///< the same for each axis of c
  PayloadEstimate estimate_;
  void Solve();
};

}  // namespace caravan
