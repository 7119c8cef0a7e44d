#pragma once
/// Parameters of the optimal-control problem: Table I of the paper is the default set.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "caravan/model/lie.hpp"

namespace caravan {

/// Weights of the cost (12a)-(12d), (13a)-(13b); diagonal matrices given by their diagonals.
struct CostWeights {
  Vec3 W_p = Vec3(10.0, 10.0, 42.0);     ///< (12a) position
  double w_q = 36.0;                     ///< (12b) orientation
  Vec3 W_pdot = Vec3(1.0, 1.0, 1.0);     ///< (12c) linear velocity
  Vec3 W_omega = Vec3(1.0, 1.0, 1.0);    ///< (12d) angular velocity
  Vec3 W_r = Vec3(10.0, 10.0, 10.0);     ///< (13a) footholds
  Vec3 W_f = Vec3::Constant(1e-8);       ///< (13a), (13b) forces
  Vec3 W_tau = Vec3::Constant(1e-8);     ///< (13b) hand torques
  double w0 = 10.0;                      ///< payload priority w^0
  double wN = 10.0;                      ///< terminal weight w_N
  /// Internal squeeze between the hands (not in the paper; issue 10): w |P F|^2 on the part of the hand
  /// forces with zero net wrench on the payload [1/N^2]; 0: off.
  double w_squeeze = 0.0;
};

/// The C2 penalty (15) as corrected in DESIGN §2: stiffness K [cost / unit^2], blend width eps [unit],
/// in the units of the constraint it enforces.
struct PenaltySettings {
  /// K: the quadratic branch's curvature [cost / unit^2].
  double K = 42.0;
  /// eps: width of the cubic blend below the bound [unit]; > 0.
  double eps = 1e-4;
};

/// The inequality families of the problem, each enforced through (15) with its own settings.
enum class PenaltyFamily : int {
  kLegReach = 0,  ///< (8a), metres
  kArmReach,      ///< (8b), metres
  kUnilateral,    ///< (9), newtons
  kFriction,      ///< (10), newtons
  kDitch,         ///< (11), metres
  kRegion,        ///< convex allowed regions, metres
  kActuator,      ///< joint-torque and hand-torque limits, newton metres (not in the paper)
  kCount
};
/// The number of PenaltyFamily values.
inline constexpr int kNumPenaltyFamilies = static_cast<int>(PenaltyFamily::kCount);
/// "leg_reach", "arm_reach", "unilateral", "friction", "ditch", "region", "actuator" (the scenario keys).
const char* ToString(PenaltyFamily family);

/// (K, eps) per family, in the family's units. Default: Table I's K = 42, eps = 1e-4 for every family.
struct PenaltyFamilies {
  /// Indexed by PenaltyFamily.
  std::array<PenaltySettings, kNumPenaltyFamilies> family = {PenaltySettings{}, PenaltySettings{}, PenaltySettings{},
                                                             PenaltySettings{}, PenaltySettings{}, PenaltySettings{}};
  /// The family's settings.
  PenaltySettings& operator[](PenaltyFamily f) { return family[static_cast<size_t>(f)]; }
  /// The family's settings.
  const PenaltySettings& operator[](PenaltyFamily f) const { return family[static_cast<size_t>(f)]; }
  /// Every family to the same (K, eps): the meaning of the deprecated single `mpc.penalty: {K, eps}`.
  void SetAll(const PenaltySettings& s) { family.fill(s); }
};

/// Which inequality families are enforced (all by default).
struct ConstraintSwitches {
  bool leg_reach = true;   ///< (8a)
  bool arm_reach = true;   ///< (8b)
  bool unilateral = true;  ///< (9)
  bool friction = true;    ///< (10)
  bool ditches = true;     ///< (11)
  bool regions = true;     ///< convex allowed regions
  /// Actuator limits (not in the paper): each stance leg's three joint torques (closed-form leg, model/
  /// leg_kinematics.hpp) within the robot's leg_torque_limit and each axis of each hand torque within its
  /// hand_torque_limit. Off by default: the paper's plans assume unlimited hands and legs.
  bool actuator = false;
  /// Arm joint limits (not in the paper): each arm joint's load from the hand wrench and the arm's own
  /// weight at the nominal arm pose within its effort (RobotDescription::arm_joints; penalty family
  /// kActuator). Off by default; README "Actuator limits" recommends mpc.sqp.rti_line_search with it.
  bool arm_joints = false;
};

/// Capture-point foothold references (not in the paper; issue 10, push recovery): every reference
/// foothold of robot i at stage k moves horizontally by
///   d = gain * sqrt(h_i / g) * e,  e = (1 - payload_weight) (v_i - v_i*) + payload_weight (v_0 - v_0*),
/// the instantaneous capture point offset (Raibert's heuristic) of the velocity error e (world x, y),
/// v_i the robot's and v_0 the payload's velocity (measured; with use_plan, the warm start's at stages
/// k >= 1), v* their references (14b) at stage k, h_i the robot's nominal height, g gravity; its length
/// is capped at max_shift. A push then moves the feet's references (and the landings planned towards
/// them) in the direction the body is being pushed. gain = 0 (the default) turns it off.
struct CapturePointSettings {
  double gain = 0.0;            ///< k_cp (1: the capture point itself)
  double payload_weight = 0.0;  ///< in [0, 1]: share of the payload's velocity error in e
  double max_shift = 0.15;      ///< cap on |d| [m]
  /// Stages k >= 1 take their velocity from the warm start (true) or hold the measured one (false, the
  /// default: the warm start does not know the push and predicts it dying out, and lost the push
  /// sweep's margin; README, push recovery).
  bool use_plan = false;
};

/// How (10) approximates the friction cone |f_t| <= mu f_n of the plants (srbd projects onto the
/// cone; MuJoCo's contacts are cones too).
enum class FrictionModel {
  /// The paper's (10): |f . t_xz| <= mu f . n and |f . t_yz| <= mu f . n, four faces. Its corners lie
  /// sqrt(2) mu f_n from the normal, outside the cone: a plan there asks for up to 41 % more
  /// tangential force than friction gives, which the plant cuts.
  kPyramid,
  /// Eight faces inscribed in the cone (vertices on it, faces at mu cos(pi/8) = 0.924 mu): a plan
  /// that satisfies them is inside the real cone, at the price of at most 7.6 % of the tangential
  /// force along the faces' normals (every 45 degrees, starting at t_xz).
  kInnerOctagon,
};
const char* ToString(FrictionModel model);  ///< "pyramid", "inner_octagon" (the scenario values)

/// The optimal-control problem's parameters (Table I by default; scenario keys `mpc.*`).
struct OcpSettings {
  int horizon = 15;             ///< N
  double dt = 1.0 / 30.0;       ///< shooting interval [s]
  double mu = 0.8;              ///< friction coefficient of (10)
  /// The inner octagon by default: the plants' friction is a cone, and a plan at the pyramid's corners
  /// had its forces cut by the plant (measured: the push's only cut, 2.1 N s, gone with the octagon).
  FrictionModel friction_model = FrictionModel::kInnerOctagon;
  /// (12), (13) and the payload and terminal weights.
  CostWeights weights;
  PenaltyFamilies penalty;  ///< (15) per inequality family
  /// Which inequality families are enforced.
  ConstraintSwitches constraints;
  /// Cap on how far the payload reference may run ahead of the measured payload [m]; <= 0: no cap.
  double reference_leash = 0.3;
  /// Threads that evaluate the stages of a linearization (derivatives and cost blocks) in parallel,
  /// the caller included; 1: none started. Results do not depend on it (each stage writes its own
  /// blocks; the cost is summed in stage order). Scenario key mpc.threads.
  int threads = 1;
  /// (11) keeps stance feet this much farther from every ditch than its half width [m] (not in the
  /// paper): room for a real foot's landing error and the rolling of its sphere in stance.
  double ditch_margin = 0.0;
  CapturePointSettings capture_point;  ///< foothold references at the capture point (off by default)
  std::string Validate() const;  ///< empty when valid, else a message naming the field
};

/// A planar velocity command for the payload, in its heading (yaw) frame: forward, left, yaw rate.
struct VelocityCommand {
  double vx = 0.0;        ///< [m/s]
  double vy = 0.0;        ///< [m/s]
  double yaw_rate = 0.0;  ///< [rad/s]
};

/// Commands over time: each holds from its start time to the next one's.
struct CommandSegment {
  /// From when the command holds [s] (absolute time).
  double start_time = 0.0;
  /// The payload velocity command.
  VelocityCommand command;
};
/// Command segments sorted by start_time (CommandAt's lookup).
using CommandSchedule = std::vector<CommandSegment>;

/// The command in force at `time` (zero before the first segment).
VelocityCommand CommandAt(const CommandSchedule& schedule, double time);

}  // namespace caravan
