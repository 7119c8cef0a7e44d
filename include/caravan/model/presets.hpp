#pragma once
/// Robot presets built from the shipped URDFs (data/robots) and the preset files (data/presets):
/// lumped mass, CoM and composite inertia at the nominal stance, hips and leg reach.
#include <Eigen/Geometry>
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "caravan/model/team.hpp"
#include "caravan/model/urdf.hpp"

namespace caravan {

/// Every link of a URDF tree lumped into one rigid body at a given joint configuration.
struct UrdfBody {
  /// The URDF's robot name (its `robot` element's `name` attribute).
  std::string robot_name;
  std::string root_link;                           ///< the one link that is no joint's child; its frame is R
  double total_mass = 0.0;                         ///< [kg]
  Vec3 com_R = Vec3::Zero();                       ///< CoM in the root frame [m]
  Mat3 inertia = Mat3::Zero();                     ///< composite inertia about the CoM, R axes [kg m^2]
  std::map<std::string, Eigen::Isometry3d> X_RL;   ///< pose of every link frame L in R
  std::map<std::string, std::string> parent_link;  ///< link -> parent link (the root has none)
  std::map<std::string, std::string> joint_child;  ///< joint name -> child link (frame of the joint)
  std::map<std::string, Vec3> box_size;            ///< links whose first collision is a box [m]
};

/// Reads a URDF with tinyxml2 and lumps every link's `<inertial>` at the given joint positions
/// (revolute/continuous: angle [rad] about the joint axis; prismatic: displacement [m]; fixed
/// joints are rigid; joints not listed are at zero). Composite inertia by rotating each link's
/// inertia into R and the parallel-axis theorem. nullopt and a message in `error` when the file
/// is missing or malformed, the links do not form one tree, a listed joint is unknown or not
/// movable, or the total mass is not positive.
std::optional<UrdfBody> LumpUrdf(const std::string& path,
                                 const std::map<std::string, double>& joint_positions, std::string* error);

/// Mass properties of a URDF's links lumped into one body at a given joint configuration.
struct UrdfLumped {
  /// The URDF's robot name (its `robot` element's `name` attribute).
  std::string robot_name;
  double total_mass = 0.0;      ///< [kg]
  Vec3 com_T = Vec3::Zero();    ///< CoM in the trunk frame T (the hip joints' parent link) [m]
  Mat3 inertia = Mat3::Zero();  ///< composite inertia about the CoM, trunk-frame axes [kg m^2]
  std::array<Vec3, kNumFeet> hip_T = ZeroVec3s();   ///< hip joints (LF RF LH RH) in the trunk frame
  std::array<Vec3, kNumFeet> foot_T = ZeroVec3s();  ///< feet at the configuration, trunk frame
  double thigh_length = 0.0;                        ///< thigh joint to calf joint [m]
  double calf_length = 0.0;                         ///< calf joint to foot [m]
  double hip_offset = 0.0;                          ///< lateral hip-to-thigh offset [m]
  Vec3 trunk_box = Vec3::Zero();                    ///< the trunk's collision box (zero when it has none) [m]
};

/// One leg of a quadruped URDF: its three movable joints (hip abduction, hip flexion, knee) and the
/// link whose frame origin is the foot's contact point (the foot sphere's centre).
struct UrdfLegNames {
  std::string hip_joint;    ///< the hip abduction joint (about the trunk's x axis); empty: by convention
  std::string thigh_joint;  ///< the hip flexion joint (about y); empty: by convention
  std::string calf_joint;   ///< the knee (about y); empty: by convention
  std::string foot_link;    ///< the link at the foot's contact point; empty: by convention
};
/// The legs in the paper's order LF RF LH RH.
using QuadrupedLegNames = std::array<UrdfLegNames, kNumFeet>;

/// The Unitree names (FL/FR/RL/RR_{hip,thigh,calf}_joint, foot link *_foot) of the shipped URDFs.
QuadrupedLegNames UnitreeLegNames();

/// Fills the empty names of `given` by the naming convention of FindQuadrupedLegs in `tree` (see
/// docs/scenario.md, robots[].legs): a movable joint whose name, split at every character that is not a
/// letter or digit, has exactly one leg token (LF: FL or LF; RF: FR or RF; LH: RL, HL or LH; RH: RR, HR
/// or RH) and one part token (hip or haa; thigh or hfe; calf, knee or kfe), case-insensitive; the foot:
/// the link below the calf joint, reached through fixed joints only, whose name has a `foot` or `toe`
/// token, else the only such leaf link. Given names must exist (the joints movable). nullopt with a
/// message naming the leg, the part and the missing joint or link, and in `key` the scenario key to set
/// ("legs.LF.foot_link"), otherwise.
std::optional<QuadrupedLegNames> FindQuadrupedLegs(const UrdfTree& tree, const QuadrupedLegNames& given,
                                                   std::string* error, std::string* key = nullptr);

/// The leg geometry the closed-form leg model (leg_kinematics.hpp) assumes, measured at zero joint
/// angles in the trunk frame (the hip joints' common parent link).
struct QuadrupedLegGeometry {
  std::string trunk_link;     ///< the hip joints' common parent link, whose frame is the trunk frame
  double hip_offset = 0.0;    ///< d [m], the mean over the legs
  double thigh_length = 0.0;  ///< l1 [m]
  double calf_length = 0.0;   ///< l2 [m]
  std::array<Vec3, kNumFeet> hip_T = ZeroVec3s();  ///< hip joints LF RF LH RH, trunk frame [m]
};

/// Checks that every leg of `tree` named by `legs` is the 3-joint leg of leg_kinematics.hpp: the four hip
/// joints share one parent link (the trunk); each leg's joints and foot are one chain hip -> thigh ->
/// calf -> foot; at zero angles, in the trunk frame, the hip turns about +x, thigh and knee about +y, the
/// thigh joint sits beside the hip joint along y (outwards: +y on the left legs, -y on the right ones),
/// the knee straight below the thigh joint and the foot straight below the knee (within 1 mm and 1e-3 in
/// the axes); all four legs have the same d, l1, l2 within 1 mm. nullopt and a message naming the leg,
/// the joint and what differs otherwise: torques of the closed-form model would be wrong for such a leg.
std::optional<QuadrupedLegGeometry> CheckClosedFormLegs(const UrdfTree& tree, const QuadrupedLegNames& legs,
                                                        std::string* error);

/// Reads a quadruped URDF (Unitree naming: FL/FR/RL/RR_{hip,thigh,calf}_joint and *_foot_fixed,
/// mapped to LF RF LH RH) with tinyxml2 and lumps every link at the given joint angles [rad]:
/// thigh and calf the same on all legs, the hip mirrored (+hip_angle on the left legs, -hip_angle
/// on the right ones, so that the stance stays symmetric). The trunk frame T is the frame of the
/// hip joints' parent link. The foot is the origin of the *_foot_fixed joint (the sphere center).
/// nullopt and a message in `error` when the file cannot be read or lacks the expected joints.
std::optional<UrdfLumped> LumpQuadrupedUrdf(const std::string& path, double hip_angle, double thigh_angle,
                                            double calf_angle, std::string* error);
/// The same with the legs named by `legs` (the foot: the origin of legs[f].foot_link).
std::optional<UrdfLumped> LumpQuadrupedUrdf(const std::string& path, const QuadrupedLegNames& legs,
                                            double hip_angle, double thigh_angle, double calf_angle,
                                            std::string* error);

/// Directory that holds robots/ and presets/, looked up at every call, first found wins:
/// $CARAVAN_DATA_DIR; else PREFIX/share/caravan with PREFIX the directory of the program or shared
/// library that holds this code or one of its three parents (so an install works wherever its prefix
/// is moved); else, for a program inside the build tree, the source tree's data/, and for any other,
/// PREFIX/share/caravan of the prefix the library was configured with (CMAKE_INSTALL_PREFIX). A
/// program outside a moved prefix, or installed with another --prefix, sets $CARAVAN_DATA_DIR.
std::string DataDirectory();

/// Names of the preset files in DataDirectory()/presets, sorted ("a1", "aliengo", "laikago"; each
/// a quadruped with a Z1 arm).
std::vector<std::string> RobotPresetNames();

/// Loads a preset by name (case-insensitive): reads `presets/<name>.yaml` and the URDFs it names,
/// lumps quadruped and arm at their nominal poses, applies the file's overrides and validates the
/// result (positive mass, positive definite inertia, nominal feet within leg_reach of the hips,
/// hand within arm_reach of the shoulder). Positions are relative to the lumped CoM, trunk axes.
/// nullopt with a message naming the file and the key otherwise.
std::optional<RobotDescription> LoadRobotPreset(const std::string& name, std::string* error);

/// A loaded preset together with what went into it (for tests, drawing and reports).
struct RobotPresetDetails {
  RobotDescription robot;                           ///< what LoadRobotPreset returns
  std::string file;                                 ///< the preset file that was read
  std::array<Vec3, kNumFeet> foot_B = ZeroVec3s();  ///< URDF feet at the nominal stance, rel. CoM, body frame
  double lumped_mass = 0.0;                         ///< quadruped + arm before overrides [kg]
  Mat3 lumped_inertia = Mat3::Zero();               ///< about the lumped CoM, before overrides [kg m^2]
  double arm_stretched_length = 0.0;                ///< shoulder to hand point with the arm straight [m]
  // What the full-body plant needs to rebuild the articulated robot (sim/mujoco_model.hpp).
  std::string urdf;                                 ///< the quadruped's URDF (resolved path)
  ///@{
  /// Nominal leg angles (hip abduction, hip flexion, knee) of every leg at the stance [rad].
  double stance_hip = 0.0, stance_thigh = 0.0, stance_calf = 0.0;  ///< nominal leg angles [rad]
  ///@}
  std::string arm_urdf;                             ///< the arm's URDF (resolved path)
  Eigen::Isometry3d arm_mount = Eigen::Isometry3d::Identity();  ///< arm root frame in the trunk frame
  std::map<std::string, double> arm_joints;         ///< nominal arm angles [rad]
  std::string hand_link;                            ///< the arm link that holds the handle
  Vec3 hand_point = Vec3::Zero();                   ///< grasp point in hand_link [m]
  Vec3 com_T = Vec3::Zero();                        ///< lumped CoM (legs and arm at their nominal pose), trunk frame [m]
  QuadrupedLegNames legs = UnitreeLegNames();       ///< the leg joints and foot links the lumping used
  std::string trunk_link;                           ///< the hip joints' parent link (frame T)
};

/// LoadRobotPreset, keeping the intermediate results.
std::optional<RobotPresetDetails> LoadRobotPresetDetails(const std::string& name, std::string* error);

/// A robot described by its own URDF instead of a preset (scenario key robots[].urdf): the preset is
/// derived from the file as the shipped ones are from theirs.
struct UrdfRobotSpec {
  std::string urdf;           ///< the quadruped's URDF (a path that opens as given)
  QuadrupedLegNames legs;     ///< empty names: found by FindQuadrupedLegs' convention
  /// Nominal leg angles [rad] (hip mirrored on the right legs); empty: the feet straight under the thigh
  /// joints at kDefaultStanceExtension of the stretched leg (thigh + calf length).
  std::optional<Vec3> stance;
  double leg_reach_margin = 0.9;  ///< l_f = margin (thigh + calf length), as the shipped presets
  std::string arm = "z1";         ///< "z1" (the shipped Z1 at its presets' nominal pose) or "none"
  /// The Z1's root frame (link00) in the trunk frame [m]; empty: on top of the trunk's collision box,
  /// at its centre.
  std::optional<Vec3> arm_mount;
};
/// The default stance's hip-to-foot distance, as a fraction of the stretched leg (thigh + calf length).
inline constexpr double kDefaultStanceExtension = 0.8;

/// The preset of `spec`: LoadPresetFile's lumping and checks (the quadruped at its stance, the arm at its
/// nominal pose, one body, positions relative to its CoM, efforts from the URDFs, nominal feet within
/// leg_reach) after FindQuadrupedLegs and CheckClosedFormLegs; details.legs holds the names used. With
/// arm "none" the body is the quadruped alone and the shoulder, hand offset and arm reach keep
/// RobotDescription's defaults (a massless grasp point for the scenario to place). nullopt with a
/// message, and in `key` the scenario key at fault ("urdf", "legs.RH.foot_link", "stance", "arm",
/// "arm_mount"), otherwise.
std::optional<RobotPresetDetails> LoadRobotFromUrdf(const UrdfRobotSpec& spec, std::string* error,
                                                    std::string* key = nullptr);

}  // namespace caravan
