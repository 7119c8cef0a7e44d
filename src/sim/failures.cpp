#include "caravan/sim/failures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }

constexpr std::array<const char*, kNumFailureChecks> kCheckNames = {
    "grip_lost", "leg_overextension", "foot_in_ditch", "foot_outside_regions", "fallen", "non_finite", "grasp_torn",
    "friction_cutoff", "swing_force_dropped"};

bool Finite(const BodyState& b) {
  return b.p.allFinite() && b.q.coeffs().allFinite() && b.v.allFinite() && b.w.allFinite();
}

void Fire(FailureReport& report, FailureCheck check, int body, int foot, double time, double value,
          double limit, int detail = 0, double window = 0.0) {
  const auto c = Z(static_cast<int>(check));
  if (report.fired[c]) return;  // keep the first body it fired on
  report.fired[c] = true;
  report.event[c] = FailureEvent{check, body, foot, time, value, limit, detail, window};
}

}  // namespace

const char* ToString(FailureCheck check) {
  const int c = static_cast<int>(check);
  return (c >= 0 && c < kNumFailureChecks) ? kCheckNames[Z(c)] : "unknown";
}

std::optional<FailureCheck> FailureCheckFromString(std::string_view name) {
  for (int c = 0; c < kNumFailureChecks; ++c) {
    if (name == kCheckNames[Z(c)]) return static_cast<FailureCheck>(c);
  }
  return std::nullopt;
}

std::string FailureThresholds::Validate() const {
  if (!(grip_margin >= 0.0) || !std::isfinite(grip_margin)) return "failures.grip_margin must be non-negative";
  if (!(leg_margin >= 0.0) || !std::isfinite(leg_margin)) return "failures.leg_margin must be non-negative";
  if (!(fall_height_fraction >= 0.0 && fall_height_fraction < 1.0)) {
    return "failures.fall_height_fraction must be in [0, 1)";
  }
  if (!(max_tilt > 0.0 && max_tilt <= 3.14159265358979323846)) return "failures.max_tilt must be in (0, 180] degrees";
  if (!(grasp_tolerance > 0.0) || !std::isfinite(grasp_tolerance)) return "failures.grasp_tolerance must be positive";
  if (!(budget_window > 0.0) || !std::isfinite(budget_window)) return "failures.budget_window must be positive";
  if (!(friction_cutoff_budget >= 0.0) || !std::isfinite(friction_cutoff_budget)) {
    return "failures.friction_cutoff_budget must be non-negative";
  }
  if (!(swing_force_budget >= 0.0) || !std::isfinite(swing_force_budget)) {
    return "failures.swing_force_budget must be non-negative";
  }
  return {};
}

std::string BodyName(int body) {
  if (body < 0) return "team";
  return body == 0 ? std::string("payload") : "robot" + std::to_string(body);
}

std::string Describe(const FailureEvent& e) {
  std::string who = BodyName(e.body);
  if (e.foot >= 0 && e.foot < kNumFeet) who += std::string(".") + kFootNames[Z(e.foot)];
  char buf[256];
  switch (e.check) {
    case FailureCheck::kGripLost:
      std::snprintf(buf, sizeof buf, "shoulder-to-handle distance %.3f m exceeds arm_reach + margin %.3f m", e.value,
                    e.limit);
      break;
    case FailureCheck::kLegOverextension:
      std::snprintf(buf, sizeof buf, "stance foot %.3f m from its hip exceeds leg_reach + margin %.3f m", e.value,
                    e.limit);
      break;
    case FailureCheck::kFootInDitch:
      std::snprintf(buf, sizeof buf, "stance foot %.3f m inside ditches[%d]", e.value, e.detail);
      break;
    case FailureCheck::kFootOutsideRegions:
      std::snprintf(buf, sizeof buf, "stance foot %.3f m outside the nearest allowed region (regions[%d])", e.value,
                    e.detail);
      break;
    case FailureCheck::kFallen:
      if (e.detail == 1) {
        std::snprintf(buf, sizeof buf, "trunk tilt %.1f deg exceeds %.1f deg", e.value * 180.0 / 3.14159265358979323846,
                      e.limit * 180.0 / 3.14159265358979323846);
      } else {
        std::snprintf(buf, sizeof buf, "CoM %.3f m above the terrain, below the bound %.3f m", e.value, e.limit);
      }
      break;
    case FailureCheck::kGraspTorn:
      std::snprintf(buf, sizeof buf, "grasp weld violated by %.3f m, beyond grasp_tolerance %.3f m", e.value, e.limit);
      break;
    case FailureCheck::kFrictionCutoff:
    case FailureCheck::kSwingForceDropped: {
      const double w = e.window > 0.0 ? e.window : 1.0;
      std::snprintf(buf, sizeof buf, "%s %.3f N s (mean %.1f N) over the %.3f s window, beyond the budget %.3f N s (mean %.1f N)",
                    e.check == FailureCheck::kFrictionCutoff ? "friction cut-off removed"
                                                             : "planned force on swing feet dropped",
                    e.value, e.value / w, e.window, e.limit, e.limit / w);
      break;
    }
    case FailureCheck::kNonFinite:
    default:
      std::snprintf(buf, sizeof buf, "state is not finite");
      break;
  }
  char when[64];
  std::snprintf(when, sizeof when, " at t = %.3f s", e.time);
  return std::string(ToString(e.check)) + ": " + who + " " + buf + when;
}

bool FailureReport::Any() const {
  return std::any_of(fired.begin(), fired.end(), [](bool b) { return b; });
}

const FailureEvent* FailureReport::FirstFatal(const FailureThresholds& thresholds) const {
  for (int c = 0; c < kNumFailureChecks; ++c) {
    if (fired[Z(c)] && thresholds.fatal[Z(c)]) return &event[Z(c)];
  }
  return nullptr;
}

double TeamWeight(const TeamDescription& team) {
  double m = team.payload.mass;
  for (const RobotDescription& r : team.robots) m += r.mass;
  return m * team.gravity.norm();
}

void CheckBudgets(const FailureThresholds& th, double team_weight, double time, double friction_removed_window,
                  double swing_force_window, FailureReport& report) {
  const double per_fraction = team_weight * th.budget_window;  // [N s] of cut per unit of budget
  const double friction_limit = th.friction_cutoff_budget * per_fraction;
  const double swing_limit = th.swing_force_budget * per_fraction;
  // !(x <= limit): a NaN measure fires too.
  if (!(friction_removed_window <= friction_limit)) {
    Fire(report, FailureCheck::kFrictionCutoff, -1, -1, time, friction_removed_window, friction_limit, 0,
         th.budget_window);
  }
  if (!(swing_force_window <= swing_limit)) {
    Fire(report, FailureCheck::kSwingForceDropped, -1, -1, time, swing_force_window, swing_limit, 0,
         th.budget_window);
  }
}

void CheckFailures(const TeamDescription& team, const Terrain& terrain, const FailureThresholds& th, double time,
                   const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W,
                   const TeamContacts& contacts, FailureReport& report, const std::vector<double>* grasp_errors) {
  report.fired.fill(false);
  const int R = team.num_robots();
  const BodyState& x0 = x[0];
  const bool payload_finite = Finite(x0);
  if (!payload_finite) Fire(report, FailureCheck::kNonFinite, 0, -1, time, 0.0, 0.0);
  for (int i = 1; i <= R; ++i) {
    const RobotDescription& robot = team.robots[Z(i - 1)];
    const BodyState& xi = x[Z(i)];
    if (!Finite(xi)) {
      Fire(report, FailureCheck::kNonFinite, i, -1, time, 0.0, 0.0);
      continue;
    }
    const Mat3 R_WB = xi.q.toRotationMatrix();
    if (payload_finite) {
      // Grip: the handle point must stay within the arm's reach of the shoulder.
      const Vec3 handle_W = x0.p + x0.q * team.payload.handles[Z(i - 1)].p_B0;
      const double d = (handle_W - (xi.p + R_WB * robot.shoulder_B)).norm();
      const double limit = robot.arm_reach + th.grip_margin;
      if (d > limit) Fire(report, FailureCheck::kGripLost, i, -1, time, d, limit);
    }
    // Fallen: CoM too low above the ground under it, or the trunk tilted too far.
    const double height = xi.p.z() - terrain.height->Height(xi.p.x(), xi.p.y());
    const double min_height = th.fall_height_fraction * robot.nominal_height;
    const double tilt = std::acos(std::clamp(R_WB(2, 2), -1.0, 1.0));
    if (height < min_height) {
      Fire(report, FailureCheck::kFallen, i, -1, time, height, min_height);
    } else if (tilt > th.max_tilt) {
      Fire(report, FailureCheck::kFallen, i, -1, time, tilt, th.max_tilt, 1);
    }
    for (int f = 0; f < kNumFeet; ++f) {
      if (!contacts[Z(i - 1)][Z(f)]) continue;
      const Vec3& p_foot = feet_W[Z(i - 1)][Z(f)];
      const Vec3 hip_W = xi.p + R_WB * robot.hip_B[Z(f)];
      const double leg = (p_foot - hip_W).norm();
      const double leg_limit = robot.leg_reach + th.leg_margin;
      if (leg > leg_limit) Fire(report, FailureCheck::kLegOverextension, i, f, time, leg, leg_limit);
      for (size_t j = 0; j < terrain.ditches.size(); ++j) {
        const double depth = terrain.ditches[j].Constraint(p_foot.x(), p_foot.y());
        if (depth > 0.0) {
          Fire(report, FailureCheck::kFootInDitch, i, f, time, depth, 0.0, static_cast<int>(j));
          break;
        }
      }
      if (!terrain.allowed_regions.empty() && !terrain.InsideAllowedRegion(p_foot)) {
        const int r = terrain.NearestRegion(p_foot);
        const double out = r >= 0 ? terrain.allowed_regions[Z(r)].SignedDistance(p_foot) : 0.0;
        Fire(report, FailureCheck::kFootOutsideRegions, i, f, time, out, 0.0, r);
      }
    }
    if (grasp_errors != nullptr && Z(i - 1) < grasp_errors->size()) {
      const double e = (*grasp_errors)[Z(i - 1)];
      if (!(e <= th.grasp_tolerance)) Fire(report, FailureCheck::kGraspTorn, i, -1, time, e, th.grasp_tolerance);
    }
  }
}

}  // namespace caravan
