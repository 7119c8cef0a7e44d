#pragma once
/// The MuJoCo model of a whole team (issue 9): every robot articulated from its preset's URDFs (the
/// quadruped, with the arm mounted at the preset's shoulder), the payload as a free box, each hand
/// welded to its handle, and the terrain as a plane or a height field with the ditches cut out.
///
/// Naming (what MujocoPlant and a user's own scripts look up): robot i's bodies, joints, actuators and
/// sites carry the prefix "r<i>/" and their URDF names ("r1/FL_calf_joint", "r2/joint3"); the foot
/// sites are "r<i>/foot_<LF|RF|LH|RH>", the hand site "r<i>/hand", the weld "r<i>/grasp"; the payload
/// body is "payload"; the keyframe "initial" is the start of the run.
#include <array>
#include <string>
#include <vector>

#include "caravan/model/presets.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// One robot as the model holds it.
struct FullBodyRobotInfo {
  /// The preset's name ("laikago", ...).
  std::string preset;
  /// The preset as loaded (URDFs, nominal pose, grasp point).
  RobotPresetDetails details;
  std::array<double, kNumFeet> foot_radius{};  ///< foot sphere radius [m]
  std::vector<std::string> leg_joints;         ///< 12, leg-major in the paper's order LF RF LH RH (hip, thigh, calf)
  std::vector<std::string> arm_joints;         ///< the arm's movable joints, root to hand
};

/// The terrain as a MuJoCo height field (MuJoCo 2.2 reads elevations only from a file or after
/// compiling, so the data travels beside the XML).
struct FullBodyHeightField {
  ///@{
  /// Samples along y (rows) and along x (columns).
  int nrow = 0, ncol = 0;       ///< y samples, x samples
  ///@}
  ///@{
  /// World (x, y) of sample (row 0, column 0) [m].
  double x0 = 0.0, y0 = 0.0;    ///< world position of sample (row 0, column 0) [m]
  ///@}
  double spacing = 0.0;         ///< [m]
  double zmin = 0.0;            ///< lowest sample (the geom's height) [m]
  double zrange = 0.0;          ///< highest minus lowest sample [m]
  std::vector<double> data;     ///< heights [m], row-major (row = y), ditches cut in
  /// True when the ground is a plane (no height field).
  bool empty() const { return data.empty(); }
};

/// A team's MuJoCo model and what was derived to build it.
struct FullBodyModel {
  std::string xml;                          ///< the MJCF document
  std::vector<FullBodyRobotInfo> robots;    ///< [robot-1]
  std::vector<double> initial_qpos;         ///< the keyframe "initial"
  FullBodyHeightField height_field;         ///< empty when the ground is a plane
  /// Things the model changed from the scenario, one line each (e.g. a payload inertia that violates
  /// the triangle inequality replaced by the solid box's). Printed by `caravan model` and `caravan run`.
  std::vector<std::string> notes;
  double payload_mass = 0.0;                ///< [kg]
  Mat3 payload_inertia = Mat3::Zero();      ///< what the model uses [kg m^2]
};

/// Builds the team's model from a resolved configuration: config.gaits/commands are not used; the
/// plant's payload (PlantTeam(config)) is; every robot needs a preset (`config.presets[i-1]`). Legs start
/// by inverse kinematics on the initial feet (InitialTeamState), the arm at the preset's nominal
/// pose, the welds at the initial relative hand-payload pose. Throws std::invalid_argument naming the
/// problem (a robot without a preset, an unreadable URDF, feet out of the legs' reach).
/// Uses config.presets, config.plant (rate, mu) and config.full_body.
FullBodyModel BuildFullBodyModel(const SimulationConfig& config);

/// Each robot's joint names as FullBodyRobotStatus lists them (12 leg joints LF RF LH RH x hip thigh
/// calf, then the arm's movable joints root to hand), from the presets' URDFs without building the model.
std::vector<std::vector<std::string>> FullBodyJointNames(const SimulationConfig& config);

/// Writes `model.xml` to `path` so that MuJoCo's own viewer opens it; a height field goes beside it
/// as `<stem>.hfield` (MuJoCo's binary format: int32 nrow, int32 ncol, float32 data normalized to
/// [0, 1]) and the XML names it. False and a message in `error` when a file cannot be written.
bool WriteFullBodyModel(const FullBodyModel& model, const std::string& path, std::string* error);

}  // namespace caravan
