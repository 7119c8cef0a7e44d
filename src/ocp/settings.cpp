#include "caravan/ocp/settings.hpp"

#include <cmath>

namespace caravan {

const char* ToString(FrictionModel model) {
  switch (model) {
    case FrictionModel::kPyramid: return "pyramid";
    case FrictionModel::kInnerOctagon: return "inner_octagon";
  }
  return "unknown";
}
namespace {
bool PositiveVec(const Vec3& v) { return v.allFinite() && (v.array() > 0.0).all(); }
}  // namespace

const char* ToString(PenaltyFamily family) {
  switch (family) {
    case PenaltyFamily::kLegReach: return "leg_reach";
    case PenaltyFamily::kArmReach: return "arm_reach";
    case PenaltyFamily::kUnilateral: return "unilateral";
    case PenaltyFamily::kFriction: return "friction";
    case PenaltyFamily::kDitch: return "ditch";
    case PenaltyFamily::kRegion: return "region";
    case PenaltyFamily::kActuator: return "actuator";
    case PenaltyFamily::kCount: break;
  }
  return "unknown";
}

std::string OcpSettings::Validate() const {
  if (horizon < 1) return "mpc.horizon must be at least 1";
  if (threads < 1 || threads > 64) return "mpc.threads must be in [1, 64]";
  if (!(dt > 0.0) || !std::isfinite(dt)) return "mpc.dt must be positive";
  if (!(mu > 0.0) || !std::isfinite(mu)) return "mpc.mu must be positive";
  if (friction_model != FrictionModel::kPyramid && friction_model != FrictionModel::kInnerOctagon) {
    return "mpc.friction_model must be pyramid or inner_octagon";
  }
  const auto& w = weights;
  if (!PositiveVec(w.W_p)) return "mpc.weights.W_p must be positive";
  if (!(w.w_q > 0.0)) return "mpc.weights.w_q must be positive";
  if (!PositiveVec(w.W_pdot)) return "mpc.weights.W_pdot must be positive";
  if (!PositiveVec(w.W_omega)) return "mpc.weights.W_omega must be positive";
  if (!PositiveVec(w.W_r)) return "mpc.weights.W_r must be positive";
  if (!PositiveVec(w.W_f)) return "mpc.weights.W_f must be positive";
  if (!PositiveVec(w.W_tau)) return "mpc.weights.W_tau must be positive";
  if (!(w.w0 > 0.0)) return "mpc.weights.w0 must be positive";
  if (!(w.wN > 0.0)) return "mpc.weights.wN must be positive";
  if (!(w.w_squeeze >= 0.0) || !std::isfinite(w.w_squeeze)) {
    return "mpc.weights.squeeze must be non-negative and finite";
  }
  for (int f = 0; f < kNumPenaltyFamilies; ++f) {
    const PenaltySettings& p = penalty.family[static_cast<size_t>(f)];
    const std::string key = std::string("mpc.penalty.") + ToString(static_cast<PenaltyFamily>(f));
    if (!(p.K > 0.0) || !std::isfinite(p.K)) return key + ".K must be positive";
    if (!(p.eps > 0.0) || !std::isfinite(p.eps)) return key + ".eps must be positive";
  }
  if (!std::isfinite(reference_leash)) return "mpc.reference_leash must be finite";
  if (!(ditch_margin >= 0.0) || !std::isfinite(ditch_margin)) return "mpc.ditch_margin must be non-negative and finite";
  const CapturePointSettings& cp = capture_point;
  if (!(cp.gain >= 0.0) || !std::isfinite(cp.gain)) return "mpc.capture_point.gain must be non-negative and finite";
  if (!(cp.payload_weight >= 0.0 && cp.payload_weight <= 1.0)) return "mpc.capture_point.payload_weight must lie in [0, 1]";
  if (!(cp.max_shift > 0.0) || !std::isfinite(cp.max_shift)) return "mpc.capture_point.max_shift must be positive and finite";
  return {};
}

VelocityCommand CommandAt(const CommandSchedule& schedule, double time) {
  VelocityCommand c;
  for (const auto& seg : schedule) {
    if (seg.start_time <= time) c = seg.command;
  }
  return c;
}

}  // namespace caravan
