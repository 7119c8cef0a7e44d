#include "caravan/mpc/payload_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace caravan {
namespace {

inline Mat3 Hat(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

bool Finite(const BodyState& x) {
  return x.p.allFinite() && x.q.coeffs().allFinite() && x.v.allFinite() && x.w.allFinite();
}

}  // namespace

std::string PayloadEstimatorSettings::Validate() const {
  const std::string k = "mpc.payload_estimation.";
  if (!(time_constant > 0.0) || !std::isfinite(time_constant)) return k + "time_constant must be positive and finite";
  if (!(filter_time_constant >= 0.0) || !std::isfinite(filter_time_constant)) {
    return k + "filter_time_constant must be non-negative and finite";
  }
  if (!(mass_min > 0.0) || !(mass_max >= 1.0) || !std::isfinite(mass_max) || !(mass_min <= 1.0)) {
    return k + "mass_min must lie in (0, 1] and mass_max in [1, inf) (fractions of the nominal mass)";
  }
  if (!(max_com_offset >= 0.0) || !std::isfinite(max_com_offset)) return k + "max_com_offset must be non-negative and finite";
  if (!(prior_weight > 0.0) || !std::isfinite(prior_weight)) return k + "prior_weight must be positive and finite";
  if (!(still_angular_acceleration > 0.0)) return k + "still_angular_acceleration must be positive";
  return {};
}

PayloadEstimator::PayloadEstimator(const PayloadDescription& nominal, const Vec3& gravity, double h,
                                   PayloadEstimatorSettings settings)
    : nominal_(nominal), g_(gravity), h_(h), settings_(std::move(settings)) {
  if (auto e = settings_.Validate(); !e.empty()) throw std::invalid_argument(e);
  if (!(h_ > 0.0) || !std::isfinite(h_)) throw std::invalid_argument("payload estimator: the sample period must be positive");
  if (!(nominal_.mass > 0.0) || !std::isfinite(nominal_.mass)) {
    throw std::invalid_argument("payload estimator: the nominal payload mass must be positive");
  }
  if (!gravity.allFinite() || !(gravity.norm() > 0.0)) throw std::invalid_argument("payload estimator: gravity must be non-zero");
  lambda_ = std::exp(-h_ / settings_.time_constant);  // forgetting factor: weights decay with e^(-t/T)
  alpha_ = settings_.filter_time_constant > 0.0 ? 1.0 - std::exp(-h_ / settings_.filter_time_constant) : 1.0;
  // The prior adds per sample prior_weight times what one still sample adds, so that at steady state
  // it holds prior_weight of the information of the data.
  const double g2 = g_.squaredNorm();
  prior_m_ = settings_.prior_weight * g2;
  prior_c_ = settings_.prior_weight * nominal_.mass * nominal_.mass * g2;
  Reset(BodyState{});
}

void PayloadEstimator::Reset(const BodyState& payload_O) {
  prev_ = payload_O;
  // Every filter starts from rest at zero (the velocities at their first value, i.e. a zero filtered
  // acceleration), so that the filtered equations hold from the first sample on.
  v_f_ = payload_O.v;
  w_f_ = payload_O.w;
  F_f_.setZero();
  F_Bf_.setZero();
  M_Bf_.setZero();
  g_f_.setZero();
  // The prior at its steady-state weight: the nominal mass and a zero offset.
  S_m_ = prior_m_ / (1.0 - lambda_);
  b_m_ = S_m_ * nominal_.mass;
  res_m_ = 0.0;
  S_c_ = (prior_c_ / (1.0 - lambda_)) * Mat3::Identity();
  b_c_.setZero();
  res_c_ = weight_c_ = 0.0;
  samples_ = 0.0;
  estimate_ = PayloadEstimate{};
  estimate_.mass = nominal_.mass;
  Solve();
}

void PayloadEstimator::Update(const BodyState& payload_O, const TeamInput& hands) {
  if (!Finite(payload_O) || hands.size() != nominal_.handles.size()) return;
  // The hands' wrench on the payload over the step, the lever arms at the step's start.
  const Mat3 R = prev_.q.toRotationMatrix();
  Vec3 F = Vec3::Zero(), M_O = Vec3::Zero();
  for (size_t i = 0; i < hands.size(); ++i) {
    const Vec3 f_i = -hands[i].f_h;  // the payload receives the reaction of the hand wrench
    F += f_i;
    M_O += (R * nominal_.handles[i].p_B0).cross(f_i) - hands[i].tau_h;  // moment about O
  }
  if (!F.allFinite() || !M_O.allFinite()) return;

  // One low-pass step on every signal; differences of filtered velocities are filtered accelerations.
  const double a = alpha_;
  const Vec3 v_f = v_f_ + a * (payload_O.v - v_f_);
  const Vec3 w_f = w_f_ + a * (payload_O.w - w_f_);
  const Vec3 acc_O = (v_f - v_f_) / h_;   // filtered pddot_O, world
  const Vec3 wdot = (w_f - w_f_) / h_;    // filtered Omegadot, body
  F_f_ += a * (F - F_f_);
  F_Bf_ += a * (R.transpose() * F - F_Bf_);
  M_Bf_ += a * (R.transpose() * M_O - M_Bf_);
  g_f_ += a * (g_ - g_f_);
  v_f_ = v_f;
  w_f_ = w_f;
  prev_ = payload_O;

  const double lam = lambda_;
  const double m_hat = estimate_.mass;
  const Vec3& c_hat = estimate_.com_B;
  // Mass: the CoM's acceleration from O's with the current offset, a_C = a_O + Omegadot x r + Omega x (Omega x r).
  const Vec3 r_W = R * c_hat, w_W = R * w_f_, wdot_W = R * wdot;
  const Vec3 phi = acc_O + wdot_W.cross(r_W) + w_W.cross(w_W.cross(r_W)) - g_f_;
  const Vec3 e_m = F_f_ - m_hat * phi;                   // residual of m (a_C - g) = F
  S_m_ = lam * S_m_ + phi.squaredNorm() + prior_m_;      // information of m, with forgetting
  b_m_ = lam * b_m_ + phi.dot(F_f_) + prior_m_ * nominal_.mass;
  res_m_ = lam * res_m_ + e_m.squaredNorm();

  // Offset: c x F_B = M_B - (I Omegadot + Omega x I Omega), i.e. A c = y with A = -[F_B]x.
  const Mat3 I = nominal_.inertia * (m_hat / nominal_.mass);
  const Vec3 y = M_Bf_ - (I * wdot + w_f_.cross(I * w_f_));
  const Mat3 A = -Hat(F_Bf_);
  const double ws = wdot.norm() / settings_.still_angular_acceleration;
  const double w = 1.0 / (1.0 + ws * ws);  // a turning payload's torques hold the inertia's error too
  const Vec3 e_c = y - A * c_hat;
  S_c_ = lam * S_c_ + w * A.transpose() * A + prior_c_ * Mat3::Identity();
  b_c_ = lam * b_c_ + w * A.transpose() * y;
  res_c_ = lam * res_c_ + w * e_c.squaredNorm();
  weight_c_ = lam * weight_c_ + w;
  samples_ = lam * samples_ + 1.0;
  Solve();
}

void PayloadEstimator::Solve() {
  PayloadEstimate& e = estimate_;
  const double m = b_m_ / S_m_;  // least-squares mass
  e.mass = std::clamp(m, settings_.mass_min * nominal_.mass, settings_.mass_max * nominal_.mass);
  Vec3 c = S_c_.ldlt().solve(b_c_);  // least-squares offset
  const double n = c.norm();
  if (n > settings_.max_com_offset) c *= settings_.max_com_offset / n;
  e.com_B = c;
  e.samples = samples_;
  // Confidence: residual variance per component times the inverse information.
  const double var_m = samples_ > 0.0 ? res_m_ / (3.0 * samples_) : 0.0;
  e.mass_std = std::sqrt(var_m / S_m_);
  const double var_c = weight_c_ > 0.0 ? res_c_ / (3.0 * weight_c_) : 0.0;
  const Mat3 cov = S_c_.inverse();
  for (int k = 0; k < 3; ++k) e.com_std[k] = std::sqrt(var_c * cov(k, k));
  // Share of each unknown's information that came from the data (0: prior only).
  const double prior_m_total = prior_m_ / (1.0 - lambda_);
  e.mass_observed = std::max(0.0, 1.0 - prior_m_total / S_m_);
  const double prior_c_total = prior_c_ / (1.0 - lambda_);
  for (int k = 0; k < 3; ++k) e.com_observed[k] = std::max(0.0, 1.0 - prior_c_total * cov(k, k));
}

}  // namespace caravan
