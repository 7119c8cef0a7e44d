#include "caravan/mpc/disturbance_observer.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace caravan {

std::string DisturbanceObserverSettings::Validate() const {
  const std::string k = "mpc.disturbance_observer.";
  if (!(time_constant > 0.0) || !std::isfinite(time_constant)) return k + "time_constant must be positive and finite";
  if (!(max_force >= 0.0) || !std::isfinite(max_force)) return k + "max_force must be non-negative and finite";
  return {};
}

DisturbanceObserver::DisturbanceObserver(const TeamDescription& team, double h, DisturbanceObserverSettings settings)
    : g_(team.gravity), h_(h), settings_(std::move(settings)) {
  if (auto e = settings_.Validate(); !e.empty()) throw std::invalid_argument(e);
  if (!(h > 0.0) || !std::isfinite(h)) throw std::invalid_argument("DisturbanceObserver: the sample period must be positive");
  const int R = team.num_robots();
  mass_.resize(static_cast<size_t>(R + 1));
  mass_[0] = team.payload.mass;
  for (int i = 1; i <= R; ++i) mass_[static_cast<size_t>(i)] = team.robots[static_cast<size_t>(i - 1)].mass;
  alpha_ = -std::expm1(-h_ / settings_.time_constant);
  v_prev_.assign(mass_.size(), Vec3::Zero());
  estimate_.assign(mass_.size(), Vec3::Zero());
}

void DisturbanceObserver::SetPayloadMass(double mass) {
  if (!(mass > 0.0) || !std::isfinite(mass)) {
    throw std::invalid_argument("DisturbanceObserver::SetPayloadMass: the mass must be positive and finite");
  }
  mass_[0] = mass;
}

void DisturbanceObserver::Reset(const TeamState& x) {
  for (Vec3& d : estimate_) d.setZero();
  have_prev_ = x.size() == v_prev_.size();
  for (size_t b = 0; have_prev_ && b < x.size(); ++b) {
    if (!x[b].v.allFinite()) have_prev_ = false;
    v_prev_[b] = x[b].v;
  }
}

void DisturbanceObserver::Update(const TeamState& x, const TeamInput& u, const TeamContacts& contacts) {
  const size_t n = v_prev_.size();
  if (x.size() != n || u.size() + 1 != n || contacts.size() + 1 != n) return;
  bool finite = true;
  for (size_t b = 0; b < n; ++b) finite = finite && x[b].v.allFinite();
  for (size_t i = 0; i + 1 < n; ++i) {
    finite = finite && u[i].f_h.allFinite();
    for (int f = 0; f < kNumFeet; ++f) finite = finite && u[i].f_W[static_cast<size_t>(f)].allFinite();
  }
  if (!finite) {
    have_prev_ = false;
    return;
  }
  if (have_prev_) {
    Vec3 hands = Vec3::Zero();  // sum of f_h as the hands apply them to the robots
    for (size_t b = 1; b < n; ++b) {
      const RobotInput& ui = u[b - 1];
      Vec3 f = ui.f_h;
      for (int k = 0; k < kNumFeet; ++k) {
        if (contacts[b - 1][static_cast<size_t>(k)]) f += ui.f_W[static_cast<size_t>(k)];
      }
      hands += ui.f_h;
      const Vec3 d = mass_[b] * ((x[b].v - v_prev_[b]) / h_ - g_) - f;  // what (2a) leaves unexplained
      estimate_[b] += alpha_ * (d - estimate_[b]);
    }
    if (settings_.payload) {
      const Vec3 d = mass_[0] * ((x[0].v - v_prev_[0]) / h_ - g_) + hands;  // what (3a) leaves unexplained
      estimate_[0] += alpha_ * (d - estimate_[0]);
    }
    for (size_t b = 0; b < n; ++b) {
      const double limit = settings_.max_force * mass_[b] * g_.norm();
      const double norm = estimate_[b].norm();
      if (norm > limit) estimate_[b] *= limit / norm;
    }
  }
  for (size_t b = 0; b < n; ++b) v_prev_[b] = x[b].v;
  have_prev_ = true;
}

}  // namespace caravan
