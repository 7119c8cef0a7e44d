#pragma once
/// A URDF file read into plain data (tinyxml2): links with their inertial and collision primitives,
/// joints with their frames, axes, limits and dynamics. The presets lump it (presets.hpp); the
/// full-body plant turns it into MuJoCo bodies (sim/mujoco_model.hpp).
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "caravan/model/lie.hpp"

namespace caravan {

/// A link's `inertial` element: mass, the inertial frame's pose and the inertia about the CoM.
struct UrdfInertial {
  double mass = 0.0;                                  ///< [kg]
  Eigen::Isometry3d X_LI = Eigen::Isometry3d::Identity();  ///< inertial frame I in the link frame L
  Mat3 inertia_I = Mat3::Zero();                      ///< about the link's CoM, I axes [kg m^2]
};

/// The collision primitives read (meshes are skipped).
enum class UrdfShape { kBox, kCylinder, kSphere };

/// One `<collision>` primitive (meshes are skipped).
struct UrdfCollision {
  /// Which primitive; `size` below says how its numbers are read.
  UrdfShape shape = UrdfShape::kBox;
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();  ///< geometry frame in the link frame
  /// box: full extents x, y, z; cylinder: radius, length (along the geometry's z), 0; sphere: radius, 0, 0 [m]
  Vec3 size = Vec3::Zero();
};

/// One `link` element.
struct UrdfLink {
  /// The link's name (unique in the tree).
  std::string name;
  /// Its inertial, if the URDF gives one (a massless link has none).
  std::optional<UrdfInertial> inertial;
  std::optional<Vec3> box_size;  ///< the first collision box, if any [m]
  /// Every collision primitive, in file order.
  std::vector<UrdfCollision> collisions;
};

/// Continuous joints are kRevolute with `continuous` set; floating and planar joints are read as fixed.
enum class JointType { kFixed, kRevolute, kPrismatic };

/// One `joint` element.
struct UrdfJoint {
  /// The joint's name (unique in the tree).
  std::string name;
  /// How the child moves relative to the parent.
  JointType type = JointType::kFixed;
  /// True for a URDF `continuous` joint (revolute without position limits).
  bool continuous = false;
  /// The parent link's name.
  std::string parent;
  /// The child link's name.
  std::string child;
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  ///< joint frame (= child link frame at zero) in the parent frame
  Vec3 axis = Vec3::UnitX();                                ///< unit, joint frame
  bool limited = false;   ///< has a position range (lower < upper)
  double lower = 0.0;     ///< [rad] or [m]
  double upper = 0.0;     ///< [rad] or [m]
  double effort = 0.0;    ///< torque or force limit [N m] or [N]; 0: none given
  double velocity = 0.0;  ///< [rad/s] or [m/s]; 0: none given
  double damping = 0.0;   ///< viscous [N m s/rad]
  double friction = 0.0;  ///< dry [N m]
};

/// A whole URDF file: the robot's name, its links and its joints in file order.
struct UrdfTree {
  /// The URDF's robot name.
  std::string robot_name;
  /// Every link, in file order.
  std::vector<UrdfLink> links;
  /// Every joint, in file order.
  std::vector<UrdfJoint> joints;
};

/// Reads a URDF file. nullopt and a message naming the file and element in `error` when the file is
/// missing or malformed (a missing attribute, a number that does not parse, an unknown joint type).
std::optional<UrdfTree> ReadUrdf(const std::string& path, std::string* error);

}  // namespace caravan
