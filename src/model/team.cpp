#include "caravan/model/team.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

namespace caravan {
namespace {

bool IsFinite(const Vec3& v) { return v.allFinite(); }

std::string CheckInertia(const Mat3& inertia, const std::string& who) {
  if (!inertia.allFinite()) return who + ".inertia has a non-finite entry";
  if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + inertia.norm())) {
    return who + ".inertia is not symmetric";
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  if (eig.eigenvalues().minCoeff() <= 0.0) {
    std::ostringstream os;
    os << who << ".inertia is not positive definite (smallest eigenvalue " << eig.eigenvalues().minCoeff()
       << ")";
    return os.str();
  }
  return {};
}

}  // namespace

std::string ValidateTeam(const TeamDescription& team) {
  if (team.robots.empty()) return "team.robots is empty: a team needs at least one robot";
  for (size_t i = 0; i < team.robots.size(); ++i) {
    const RobotDescription& r = team.robots[i];
    if (!(r.leg_torque_limit.minCoeff() > 0.0) || !(r.hand_torque_limit > 0.0)) {
      return "robots[" + std::to_string(i) + "]: leg_torque_limit and hand_torque_limit must be positive";
    }
  }
  if (!IsFinite(team.gravity)) return "team.gravity is not finite";
  if (!team.external_force_W.empty()) {
    if (static_cast<int>(team.external_force_W.size()) != team.num_robots() + 1) {
      return "team.external_force_W has " + std::to_string(team.external_force_W.size()) + " entries for " +
             std::to_string(team.num_robots() + 1) + " bodies (payload and robots)";
    }
    for (const Vec3& f : team.external_force_W) {
      if (!IsFinite(f)) return "team.external_force_W has a non-finite entry";
    }
  }
  const auto& pl = team.payload;
  if (!(pl.mass > 0.0) || !std::isfinite(pl.mass)) return "payload.mass must be positive and finite";
  if (auto e = CheckInertia(pl.inertia, "payload"); !e.empty()) return e;
  if (static_cast<int>(pl.handles.size()) != team.num_robots()) {
    std::ostringstream os;
    os << "payload.handles has " << pl.handles.size() << " entries for " << team.num_robots() << " robots";
    return os.str();
  }
  for (int i = 0; i < team.num_robots(); ++i) {
    const auto& r = team.robots[static_cast<size_t>(i)];
    const std::string who = "robots[" + std::to_string(i) + "] (" + r.name + ")";
    if (!(r.mass > 0.0) || !std::isfinite(r.mass)) return who + ".mass must be positive and finite";
    if (auto e = CheckInertia(r.inertia, who); !e.empty()) return e;
    if (!(r.leg_reach > 0.0) || !std::isfinite(r.leg_reach)) return who + ".leg_reach must be positive";
    if (!(r.arm_reach > 0.0) || !std::isfinite(r.arm_reach)) return who + ".arm_reach must be positive";
    if (!(r.nominal_height > 0.0)) return who + ".nominal_height must be positive";
    for (const auto& h : r.hip_B) {
      if (!IsFinite(h)) return who + ".hips has a non-finite entry";
    }
    if (!IsFinite(r.shoulder_B) || !IsFinite(r.hand_offset_B))
      return who + ".shoulder/hand_offset not finite";
    if ((r.hand_offset_B - r.shoulder_B).norm() > r.arm_reach) {
      return who + ".hand_offset is farther from the shoulder than arm_reach";
    }
    const auto& h = pl.handles[static_cast<size_t>(i)];
    if (!IsFinite(h.p_B0) || !h.q_B0.coeffs().allFinite() || std::abs(h.q_B0.norm() - 1.0) > 1e-6) {
      return "payload.handles[" + std::to_string(i) + "] needs a finite position and a unit quaternion";
    }
  }
  return {};
}

void NominalStandingState(const TeamDescription& team, const Vec3& p0_W, double ground_z, TeamState& x,
                          TeamInput& u) {
  const int num_robots = team.num_robots();
  x.assign(static_cast<size_t>(num_robots) + 1, BodyState{});
  u.assign(static_cast<size_t>(num_robots), RobotInput{});
  x[0].p = p0_W;
  const double g = -team.gravity.z();
  // The payload's weight is shared equally by the hands; each robot's feet carry its share too.
  const double payload_share = team.payload.mass * g / num_robots;
  for (int i = 1; i <= num_robots; ++i) {
    const auto& robot = team.robots[static_cast<size_t>(i - 1)];
    const auto& handle = team.payload.handles[static_cast<size_t>(i - 1)];
    BodyState& xi = x[static_cast<size_t>(i)];
    xi.q = handle.q_B0;  // q^i* = q^0 q_B0 with q^0 = identity
    const Vec3 p_hand_W = p0_W + handle.p_B0;
    xi.p = p_hand_W - xi.q * robot.hand_offset_B;  // (14a)
    RobotInput& ui = u[static_cast<size_t>(i - 1)];
    ui.f_h = Vec3(0.0, 0.0, -payload_share);  // acts on the robot; the payload receives +share
    const double foot_load = (robot.mass * g + payload_share) / kNumFeet;
    for (int f = 0; f < kNumFeet; ++f) {
      Vec3 foot_W = xi.p + xi.q * robot.hip_B[static_cast<size_t>(f)];
      foot_W.z() = ground_z;
      ui.r_W[static_cast<size_t>(f)] = foot_W - xi.p;
      ui.f_W[static_cast<size_t>(f)] = Vec3(0.0, 0.0, foot_load);
    }
  }
}

}  // namespace caravan
