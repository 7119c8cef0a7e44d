#include "caravan/sim/simulation.hpp"

#include <Eigen/Eigenvalues>
#include <sstream>

#include <cmath>
#include <Eigen/Geometry>

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }

}  // namespace

const char* ToString(RunOutcome outcome) {
  switch (outcome) {
    case RunOutcome::kCompleted: return "completed";
    case RunOutcome::kFailed: return "failed";
    case RunOutcome::kInterrupted: return "interrupted";
  }
  return "unknown";
}

TeamDescription PlantTeam(const SimulationConfig& config) {
  TeamDescription team = config.team;
  if (config.mismatch.payload_mass) team.payload.mass = *config.mismatch.payload_mass;
  if (config.mismatch.payload_inertia) team.payload.inertia = *config.mismatch.payload_inertia;
  const Vec3 c = PlantPayloadCom(config);
  for (HandAttachment& h : team.payload.handles) h.p_B0 -= c;  // the handles seen from the plant's CoM
  return team;
}

Vec3 PlantPayloadCom(const SimulationConfig& config) { return config.mismatch.payload_com.value_or(Vec3::Zero()); }

bool IsPhysicalInertia(const Mat3& inertia) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (inertia + inertia.transpose()));
  const Vec3 d = es.eigenvalues();
  if (!(d.minCoeff() > 0.0)) return false;
  const double tol = 1e-9 * d.maxCoeff();
  return d[0] + d[1] >= d[2] - tol && d[0] + d[2] >= d[1] - tol && d[1] + d[2] >= d[0] - tol;
}

Mat3 SolidBoxInertia(double mass, const Vec3& s) {
  const double k = mass / 12.0;
  return Vec3(k * (s.y() * s.y() + s.z() * s.z()), k * (s.x() * s.x() + s.z() * s.z()),
              k * (s.x() * s.x() + s.y() * s.y()))
      .asDiagonal();
}

std::string UsePhysicalPayloadInertia(SimulationConfig& config) {
  if (config.plant_model != "mujoco") return {};
  PayloadDescription& p = config.team.payload;
  if (IsPhysicalInertia(p.inertia)) return {};
  const Mat3 old = p.inertia;
  p.inertia = SolidBoxInertia(p.mass, p.size);
  if (config.mismatch.payload_inertia && !IsPhysicalInertia(*config.mismatch.payload_inertia)) {
    config.mismatch.payload_inertia = SolidBoxInertia(config.mismatch.payload_mass.value_or(p.mass), p.size);
  }
  std::ostringstream os;
  os << "payload.inertia diag(" << old(0, 0) << ", " << old(1, 1) << ", " << old(2, 2)
     << ") kg m^2 is no rigid body's (triangle inequality); on plant mujoco the controller and the plant use the solid "
     << p.size.x() << " x " << p.size.y() << " x " << p.size.z() << " m box's diag(" << p.inertia(0, 0) << ", "
     << p.inertia(1, 1) << ", " << p.inertia(2, 2) << ")";
  return os.str();
}

std::string SimulationConfig::Validate() const {
  if (auto e = ValidateTeam(team); !e.empty()) return e;
  if (auto e = ValidateTeam(PlantTeam(*this)); !e.empty()) return "mismatch: " + e;
  if (mismatch.payload_com) {
    const Vec3& c = *mismatch.payload_com;
    if (!c.allFinite() || c.norm() > 0.5 * team.payload.size.maxCoeff()) {
      std::ostringstream os;
      os << "mismatch.payload_com must be finite and at most half the payload's largest extent ("
         << 0.5 * team.payload.size.maxCoeff() << " m) from its centre (got |c| = " << c.norm() << " m)";
      return os.str();
    }
    if (plant_model != "srbd" && c != Vec3::Zero()) return "mismatch.payload_com is only simulated on plant srbd";
  }
  if (plant_model != "srbd" && plant_model != "mujoco") {
    return "plant.model must be \"srbd\" or \"mujoco\" (got \"" + plant_model + "\")";
  }
  if (plant_model == "mujoco") {
    if (presets.size() != team.robots.size()) return "plant mujoco needs a preset for every robot";
    for (size_t i = 0; i < presets.size(); ++i) {
      if (presets[i].empty()) return "plant mujoco: robot " + std::to_string(i + 1) + " has no preset";
    }
    if (auto e = full_body.Validate(); !e.empty()) return e;
  }
  if (solve_time.source != "model" && solve_time.source != "wall_clock") {
    return "mpc.solve_time.source must be \"model\" or \"wall_clock\" (got \"" + solve_time.source + "\")";
  }
  if (!(solve_time.fixed_ms >= 0.0) || !(solve_time.per_iteration_ms >= 0.0) || !std::isfinite(solve_time.fixed_ms) ||
      !std::isfinite(solve_time.per_iteration_ms)) {
    return "mpc.solve_time: fixed_ms and per_iteration_ms must be finite and not negative";
  }
  const int R = team.num_robots();
  if (static_cast<int>(gaits.size()) != R) {
    return "gaits: one schedule per robot is needed (got " + std::to_string(gaits.size()) + " for " +
           std::to_string(R) + " robots)";
  }
  if (!(mpc_rate > 0.0) || !std::isfinite(mpc_rate)) return "mpc.rate must be positive and finite";
  if (!(duration > 0.0) || !std::isfinite(duration)) return "duration must be positive and finite";
  if (auto e = plant.Validate(); !e.empty()) return e;
  if (mpc_rate > plant.rate) return "mpc.rate must not exceed plant_rate";
  if (auto e = failures.Validate(); !e.empty()) return e;
  for (size_t d = 0; d < disturbances.size(); ++d) {
    if (disturbances[d].body < 0 || disturbances[d].body > R) {
      return "disturbances[" + std::to_string(d) + "].body is not a body of the team";
    }
  }
  for (size_t c = 1; c < commands.size(); ++c) {
    if (commands[c].start_time < commands[c - 1].start_time) return "commands must be sorted by time";
  }
  if (!payload_initial_position.allFinite() || !std::isfinite(payload_initial_yaw)) {
    return "payload.initial_position / initial_yaw must be finite";
  }
  if (!(velocity_error_from >= 0.0)) return "velocity_error_from must be non-negative";
  return {};
}

void InitialTeamState(const SimulationConfig& config, TeamState& x, std::vector<std::array<Vec3, kNumFeet>>& feet_W,
                      TeamInput& u) {
  const TeamDescription& team = config.team;
  const int R = team.num_robots();
  TeamState x_local;
  NominalStandingState(team, Vec3::Zero(), 0.0, x_local, u);
  const Mat3 Rz = Eigen::AngleAxisd(config.payload_initial_yaw, Vec3::UnitZ()).toRotationMatrix();
  const Quat qz(Rz);
  const Vec3& p0 = config.payload_initial_position;
  x.assign(Z(R + 1), BodyState{});
  feet_W.assign(Z(R), ZeroVec3s());
  for (int b = 0; b <= R; ++b) {
    x[Z(b)].p = p0 + Rz * x_local[Z(b)].p;
    x[Z(b)].q = qz * x_local[Z(b)].q;
  }
  for (int i = 1; i <= R; ++i) {
    RobotInput& ui = u[Z(i - 1)];
    for (int f = 0; f < kNumFeet; ++f) {
      Vec3 foot = p0 + Rz * (x_local[Z(i)].p + ui.r_W[Z(f)]);
      foot.z() = config.terrain.height->Height(foot.x(), foot.y());
      feet_W[Z(i - 1)][Z(f)] = foot;
      ui.r_W[Z(f)] = foot - x[Z(i)].p;
      ui.f_W[Z(f)] = Rz * ui.f_W[Z(f)];
    }
    ui.f_h = Rz * ui.f_h;
    ui.tau_h = Rz * ui.tau_h;
  }
}

}  // namespace caravan
