#pragma once
/// Descriptions of the bodies of a team (paper §III-A): one payload (index 0) and R >= 1 robots
/// (indices 1..R). Descriptions are plain data, validated once by ValidateTeam and then const.
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "caravan/model/lie.hpp"

namespace caravan {

/// Feet in the paper's order (footnote 1).
inline constexpr int kNumFeet = 4;
/// A foot's index 0..3 as a type; arrays over feet use the same order.
enum class Foot : int { kLF = 0, kRF = 1, kLH = 2, kRH = 3 };
/// "LF", "RF", "LH", "RH": left front, right front, left hind, right hind (indexed by Foot).
inline constexpr std::array<const char*, kNumFeet> kFootNames = {"LF", "RF", "LH", "RH"};

/// Eigen vectors are not zeroed by default construction; arrays of them start from this.
inline std::array<Vec3, kNumFeet> ZeroVec3s() {
  return {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
}

/// One arm joint at the arm's nominal pose (body frame, relative to the CoM), for the hand-wrench
/// limit: the wrench (f_h, tau_h) at the hand's default position r^_h loads it with the moment
/// tau_j = a . (tau_h + (r^_h - o) x f_h), which must stay within the joint's effort.
struct ArmJointLimit {
  std::string name;              ///< the URDF joint
  Vec3 axis_B = Vec3::UnitZ();   ///< a: unit axis, body frame
  Vec3 origin_B = Vec3::Zero();  ///< o: a point on the axis, relative to the CoM, body frame [m]
  double effort = 0.0;           ///< [N m]
  /// s: first mass moment of the arm's links beyond the joint about o, sum m_l (c_l - o), body frame,
  /// at the nominal pose [kg m]: their weight loads the joint with a . (s x g_B).
  Vec3 mass_moment_B = Vec3::Zero();
};

/// One one-armed quadruped, lumped into a single rigid body (Assumptions 1 and 2).
struct RobotDescription {
  /// A label for messages, logs and the run folder (the preset's name for presets).
  std::string name = "robot";
  double mass = 25.2;                               ///< m^i [kg]
  Mat3 inertia = Vec3(0.4, 1.0, 1.0).asDiagonal();  ///< I^i, body frame, about the CoM [kg m^2]
  std::array<Vec3, kNumFeet> hip_B = ZeroVec3s();   ///< r_j,f: hips relative to the CoM, body frame [m]
  double leg_reach = 0.4;                           ///< l_f: hip-to-foot limit of (8a) [m]
  Vec3 shoulder_B = Vec3(0.2, 0.0, 0.1);            ///< r_j,h: arm base relative to the CoM, body frame [m]
  double arm_reach = 0.4;                           ///< l_h: shoulder-to-hand limit of (8b) [m]
  Vec3 hand_offset_B = Vec3(0.25, 0.0, 0.35);       ///< r^_h: default hand position, body frame [m]
  double nominal_height = 0.42;                     ///< CoM height over flat ground at nominal stance [m]
  /// Actuator limits (ConstraintSwitches::actuator) [N m]; infinity: none. Presets take them from
  /// their URDFs' efforts. leg_torque_limit: the leg joints (hip abduction, hip flexion, knee), the
  /// same on every leg; hand_torque_limit: each axis of the hand torque.
  Vec3 leg_torque_limit = Vec3::Constant(std::numeric_limits<double>::infinity());
  /// Limit on each axis of the hand torque tau_h [N m]; infinity: none.
  double hand_torque_limit = std::numeric_limits<double>::infinity();
  /// The arm's joints from its base to the hand at the nominal pose (presets: from the arm URDF);
  /// empty: no arm-joint limit, only the box hand_torque_limit.
  std::vector<ArmJointLimit> arm_joints;
  // Leg kinematics (model/leg_kinematics.hpp): drawing, the joint-torque report and the actuator limits.
  double hip_offset = 0.0;                  ///< lateral hip-to-thigh offset [m]
  double thigh_length = 0.25;               ///< [m]
  double calf_length = 0.25;                ///< [m]
  Vec3 body_size = Vec3(0.56, 0.17, 0.19);  ///< trunk box, for drawing [m]
};

/// Pose of robot i's hand in the payload frame B0 (the hand is rigidly fixed to the payload).
struct HandAttachment {
  Vec3 p_B0 = Vec3::Zero();      ///< position in B0 [m]
  Quat q_B0 = Quat::Identity();  ///< orientation in B0; the robot's reference orientation is q0* q_B0
};

/// The payload, body 0: a rigid body that moves only through the hands' wrenches (3a), (3b). Its frame B0 has
/// its origin O at the CoM the model assumes (Mpc::SetPayload moves it).
struct PayloadDescription {
  double mass = 16.0;                                ///< m^0 [kg]
  Mat3 inertia = Vec3(1.6, 24.0, 1.6).asDiagonal();  ///< I^0, body frame [kg m^2] (Table I)
  Vec3 size = Vec3(4.2, 0.15, 0.15);                 ///< box extent, for drawing and reference only [m]
  std::vector<HandAttachment> handles;               ///< one per robot, in robot order
};

/// The whole team: one payload and R >= 1 robots; what the controller (and, with a ModelMismatch, the plant)
/// takes for true.
struct TeamDescription {
  /// Body 0.
  PayloadDescription payload;
  std::vector<RobotDescription> robots;  ///< robots 1..R are robots[0..R-1]
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);  ///< g [m/s^2], world frame
  /// Known external forces on each body's CoM (world frame [N]; [0] the payload, [i] robot i), held
  /// constant over the horizon: the controller's estimate of a disturbance (DisturbanceObserver,
  /// Mpc::SetExternalForces; not in the paper). Empty (the default) or R+1 entries. Only the model's
  /// DiscreteStep adds them; ContinuousDynamics' callers pass their own extra wrenches.
  std::vector<Vec3> external_force_W;

  /// R, the number of robots.
  int num_robots() const { return static_cast<int>(robots.size()); }
};

/// Checks masses, inertias (symmetric positive definite), reaches and that every robot has a
/// handle. Returns an empty string when valid, else a message naming the offending value.
std::string ValidateTeam(const TeamDescription& team);

/// A body's state x^i = [p, q, pdot, Omega]: world-frame position and linear velocity, unit
/// quaternion body-to-world, angular velocity in the body frame.
struct BodyState {
  Vec3 p = Vec3::Zero();      ///< p^i, world [m]
  Quat q = Quat::Identity();  ///< q^i, body to world
  Vec3 v = Vec3::Zero();      ///< pdot^i, world [m/s]
  Vec3 w = Vec3::Zero();      ///< Omega^i, body frame [rad/s]
};
/// Index 0 the payload, i the robot i.
using TeamState = std::vector<BodyState>;
/// The state of the point at `r_B` (body frame, from the body's origin) of a rigid body in state
/// `x`: p + R r, pdot + R (Omega x r); q and Omega are the body's. With r = c (the CoM offset) it
/// turns the payload frame's state into its CoM's, with r = -c back.
inline BodyState BodyPointState(const BodyState& x, const Vec3& r_B) {
  BodyState out = x;
  out.p = x.p + x.q * r_B;             // p_C = p_O + R c
  out.v = x.v + x.q * x.w.cross(r_B);  // pdot_C = pdot_O + R (Omega x c)
  return out;
}


/// Robot i's inputs u^i (30 numbers): per foot the ground reaction force f_f and the foot position
/// r_f relative to the CoM (both world frame), and the hand wrench f_h, tau_h acting on the robot
/// (world frame); the payload receives -f_h, -tau_h.
struct RobotInput {
  std::array<Vec3, kNumFeet> f_W = ZeroVec3s();  ///< f_f [N]
  std::array<Vec3, kNumFeet> r_W = ZeroVec3s();  ///< r_f [m]
  Vec3 f_h = Vec3::Zero();                       ///< [N]
  Vec3 tau_h = Vec3::Zero();                     ///< [N m]
};
/// inputs[i-1] belongs to robot i.
using TeamInput = std::vector<RobotInput>;

/// s_f^i: which feet touch the ground.
using ContactFlags = std::array<bool, kNumFeet>;
/// contacts[i-1] belongs to robot i.
using TeamContacts = std::vector<ContactFlags>;

/// Sizes of the tangent-space layout used by Jacobians and the QP.
inline constexpr int kBodyTangentDim = 12;  ///< [dp, dtheta (body frame), dpdot, dOmega]
inline constexpr int kRobotInputDim = 30;   ///< per foot [f, r] x 4, then f_h, tau_h
/// Index of foot `foot`'s ground reaction force f_f (3 entries, world [N]) in a robot's 30 inputs u^i.
inline constexpr int InputForceIndex(int foot) { return 6 * foot; }
/// Index of foot `foot`'s position r_f relative to the CoM (3 entries, world [m]) in a robot's 30 inputs u^i.
inline constexpr int InputFootIndex(int foot) { return 6 * foot + 3; }
/// Index of the hand force f_h (3 entries, world [N], on the robot) in a robot's 30 inputs u^i.
inline constexpr int kInputHandForceIndex = 24;
/// Index of the hand torque tau_h (3 entries, world [N m], on the robot) in a robot's 30 inputs u^i.
inline constexpr int kInputHandTorqueIndex = 27;

/// Team state and input with every body at rest in a nominal standing pose: the payload at
/// `p0_W`, each robot placed so that its hand sits on its handle with its default offset, feet
/// under the hips at the ground height `ground_z`, and the hands carrying the payload's weight.
/// `p0_W` world [m], `ground_z` [m]; `x` is resized to R+1 bodies, `u` to R robots (allocates).
void NominalStandingState(const TeamDescription& team, const Vec3& p0_W, double ground_z, TeamState& x,
                          TeamInput& u);

}  // namespace caravan
