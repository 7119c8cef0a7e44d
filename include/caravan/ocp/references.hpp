#pragma once
/// Reference trajectories (paper §III-C, DESIGN §2): the payload's from integrating the planar
/// velocity command, lifted onto the terrain; each robot's from (14) as if rigidly attached to the
/// payload at its default relative pose; reference footholds from the reference hips projected onto
/// the terrain.
#include <vector>

#include "caravan/ocp/problem.hpp"
#include "caravan/ocp/settings.hpp"

namespace caravan {

/// The planar part of the payload reference: position in the ground plane and heading.
struct PlanarPose {
  /// Position in the ground plane, world (x, y) [m].
  Vec2 xy = Vec2::Zero();
  /// Heading (rotation about world z) [rad].
  double yaw = 0.0;
};

/// Advances a planar pose by `duration` under the command in force at `time` (heading-frame velocity).
PlanarPose IntegrateCommand(const PlanarPose& pose, const VelocityCommand& command, double duration);

/// The payload pose for a planar pose: height and tilt from a plane fitted to the terrain under the
/// robots' default stance positions, so that every robot stands near its nominal height.
BodyState PayloadPoseOnTerrain(const TeamDescription& team, const Terrain& terrain, const PlanarPose& pose);

/// Fills refs[k] for k = 0..N at times t0 + k dt, starting from `anchor` at t0.
void ComputeReferences(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings,
                       const CommandSchedule& commands, double t0, const PlanarPose& anchor,
                       std::vector<StageReference>& refs);

/// The capture-point shift of robot `robot`'s (1..R) reference footholds (CapturePointSettings): the
/// horizontal offset d = gain sqrt(h / g) e [m, world x y, z = 0], e the blend of the robot's and the
/// payload's velocity errors of `x` against `ref.x`, h the robot's nominal height, g = |gravity|;
/// |d| capped at max_shift. Zero when `x` moves as the reference does.
Vec3 CapturePointShift(const TeamDescription& team, const CapturePointSettings& settings, int robot,
                       const TeamState& x, const StageReference& ref);

/// Moves every reference foothold of `ref` by its robot's CapturePointShift for the team state `x`
/// estimated at that stage (size R+1), back onto the terrain. Nothing when settings.gain is 0.
/// Allocation-free.
void ShiftFootholdsToCapturePoint(const TeamDescription& team, const Terrain& terrain,
                                  const CapturePointSettings& settings, const TeamState& x, StageReference& ref);

/// (14a)-(14c): robot i's reference from the payload's.
BodyState RobotReference(const TeamDescription& team, int robot, const BodyState& payload_ref);

}  // namespace caravan
