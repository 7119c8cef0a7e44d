#include "caravan/ocp/references.hpp"

#include <cmath>

namespace caravan {
namespace {
inline size_t Z(int i) { return static_cast<size_t>(i); }
Quat YawQuat(double yaw) { return Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())); }
}  // namespace

PlanarPose IntegrateCommand(const PlanarPose& pose, const VelocityCommand& c, double duration) {
  // Exact integration of a constant body-frame twist in the plane (arc).
  PlanarPose out;
  const double w = c.yaw_rate;
  const double th = w * duration;
  Vec2 d_local;
  if (std::abs(th) < 1e-9) {
    d_local = Vec2(c.vx, c.vy) * duration;
  } else {
    const double s = std::sin(th) / w, cm = (1.0 - std::cos(th)) / w;
    d_local = Vec2(s * c.vx - cm * c.vy, cm * c.vx + s * c.vy);
  }
  const double cy = std::cos(pose.yaw), sy = std::sin(pose.yaw);
  out.xy = pose.xy + Vec2(cy * d_local.x() - sy * d_local.y(), sy * d_local.x() + cy * d_local.y());
  out.yaw = pose.yaw + th;
  return out;
}

BodyState PayloadPoseOnTerrain(const TeamDescription& team, const Terrain& terrain, const PlanarPose& pose) {
  // Tilt: a least-squares plane z = c0 + cx dx + cy dy through the ground under each robot's CoM
  // (dx, dy in the heading frame, relative to the payload centre); a small ridge keeps the tilt
  // defined when the robots stand on a line. Height: the payload centre is placed so that the robots'
  // reference CoMs stand, on average, at their nominal height above the ground below them. Two
  // passes: the second fits the robot positions of the tilted pose of the first.
  const int R = team.num_robots();
  const Quat yaw_q = YawQuat(pose.yaw);
  BodyState b;
  b.q = yaw_q;
  b.p = Vec3(pose.xy.x(), pose.xy.y(), 0.0);
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Vec3 rhs = Vec3::Zero();
    for (int i = 1; i <= R; ++i) {
      const Vec3 p_W = RobotReference(team, i, b).p;
      const Vec3 rel = yaw_q.conjugate() * (p_W - b.p);
      const Vec3 phi(1.0, rel.x(), rel.y());
      normal += phi * phi.transpose();
      rhs += phi * terrain.height->Height(p_W.x(), p_W.y());
    }
    normal(1, 1) += 1e-6;
    normal(2, 2) += 1e-6;
    const Vec3 c = normal.ldlt().solve(rhs);
    const double pitch = -std::atan(c.y()), roll = std::atan(c.z());
    b.q = yaw_q * Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) * Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    // Robot heights are affine in the payload height with unit slope: one correction is exact.
    b.p.z() = 0.0;
    double correction = 0.0;
    for (int i = 1; i <= R; ++i) {
      const Vec3 p_W = RobotReference(team, i, b).p;
      correction += team.robots[Z(i - 1)].nominal_height - (p_W.z() - terrain.height->Height(p_W.x(), p_W.y()));
    }
    b.p.z() = correction / R;
  }
  return b;
}

BodyState RobotReference(const TeamDescription& team, int robot, const BodyState& x0) {
  const RobotDescription& r = team.robots[Z(robot - 1)];
  const HandAttachment& h = team.payload.handles[Z(robot - 1)];
  BodyState xi;
  xi.q = x0.q * h.q_B0;                                  // q^i* = q_h^i* (hand orientation on the payload)
  xi.p = x0.p + x0.q * h.p_B0 - xi.q * r.hand_offset_B;  // (14a)
  const Vec3 w0_W = x0.q * x0.w;
  xi.v = x0.v + w0_W.cross(xi.p - x0.p);                 // (14b), frame-consistent form
  xi.w = xi.q.conjugate() * w0_W;                        // (14c)
  return xi;
}

void ComputeReferences(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings,
                       const CommandSchedule& commands, double t0, const PlanarPose& anchor,
                       std::vector<StageReference>& refs) {
  const int N = settings.horizon, R = team.num_robots();
  const double dt = settings.dt;
  PlanarPose pose = anchor;
  BodyState next = PayloadPoseOnTerrain(team, terrain, pose);
  for (int k = 0; k <= N; ++k) {
    const double t = t0 + k * dt;
    const VelocityCommand c = CommandAt(commands, t);
    BodyState x0 = next;
    pose = IntegrateCommand(pose, c, dt);
    next = PayloadPoseOnTerrain(team, terrain, pose);
    // Velocities of the command lifted onto the terrain: finite difference of the lifted poses.
    x0.v = (next.p - x0.p) / dt;
    x0.w = x0.q.conjugate() * Vec3(0.0, 0.0, c.yaw_rate);
    StageReference& ref = refs[Z(k)];
    ref.x[0] = x0;
    for (int i = 1; i <= R; ++i) {
      ref.x[Z(i)] = RobotReference(team, i, x0);
      const RobotDescription& robot = team.robots[Z(i - 1)];
      for (int f = 0; f < kNumFeet; ++f) {
        const Vec3 hip = ref.x[Z(i)].p + ref.x[Z(i)].q * robot.hip_B[Z(f)];
        ref.foothold[Z(i - 1)][Z(f)] = Vec3(hip.x(), hip.y(), terrain.height->Height(hip.x(), hip.y()));
      }
    }
  }
}

Vec3 CapturePointShift(const TeamDescription& team, const CapturePointSettings& settings, int robot,
                       const TeamState& x, const StageReference& ref) {
  const double w = settings.payload_weight;
  const Vec3 e_i = x[Z(robot)].v - ref.x[Z(robot)].v;
  const Vec3 e_0 = x[0].v - ref.x[0].v;
  const Vec3 e = (1.0 - w) * e_i + w * e_0;
  const double g = team.gravity.norm();
  const double h = team.robots[Z(robot - 1)].nominal_height;
  Vec3 d(e.x(), e.y(), 0.0);
  d *= settings.gain * std::sqrt(h / g);  // capture point offset xi - p = v sqrt(h / g) of the velocity error
  const double len = d.norm();
  if (len > settings.max_shift) d *= settings.max_shift / len;
  return d;
}

void ShiftFootholdsToCapturePoint(const TeamDescription& team, const Terrain& terrain,
                                  const CapturePointSettings& settings, const TeamState& x, StageReference& ref) {
  if (!(settings.gain > 0.0)) return;
  for (int i = 1; i <= team.num_robots(); ++i) {
    const Vec3 d = CapturePointShift(team, settings, i, x, ref);
    for (Vec3& p : ref.foothold[Z(i - 1)]) {
      p.x() += d.x();
      p.y() += d.y();
      p.z() = terrain.height->Height(p.x(), p.y());
    }
  }
}

}  // namespace caravan
