#pragma once
// MuJoCo plumbing shared by the model builder and the full-body plant (not installed).
#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <vector>

#include "caravan/sim/mujoco_model.hpp"

namespace caravan {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

struct CompiledModel {
  MjModelPtr model;
  MjDataPtr data;
};

/// Compiles an MJCF text (through a virtual file) and fills the height field "terrain" when
/// `hf` is not empty. Throws std::runtime_error with MuJoCo's message.
CompiledModel CompileMjcf(const std::string& xml, const FullBodyHeightField& hf);

/// Sets d->qpos to the team's initial configuration: trunks and payload at their XML poses, legs by
/// inverse kinematics on `feet_W` (contact points; the sphere centres sit a radius above along the
/// terrain normal), arms from the presets' nominal angles by inverse kinematics onto the handles
/// (x0[0] and `handles`). Runs mj_kinematics. Throws
/// std::invalid_argument when a foot cannot be reached within 1 mm.
void InitialPose(const mjModel* m, mjData* d, const FullBodyModel& model, const TeamState& x0,
                 const std::vector<HandAttachment>& handles,
                 const std::vector<std::array<Vec3, kNumFeet>>& feet_W, const Terrain& terrain);

/// "r<i>/", the prefix of robot i's names in the model (built without operator+ on a literal, which
/// trips GCC 12's -Wrestrict).
inline std::string RobotPrefix(int i) {
  std::string s = "r";
  s += std::to_string(i);
  s += '/';
  return s;
}

/// World pose helpers on MuJoCo's row-major arrays.
inline Vec3 MjVec3(const mjtNum* p) { return Vec3(p[0], p[1], p[2]); }
inline Quat MjQuat(const mjtNum* q) { return Quat(q[0], q[1], q[2], q[3]); }
inline Mat3 MjMat3(const mjtNum* R) {
  Mat3 out;
  out << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
  return out;
}

}  // namespace caravan
