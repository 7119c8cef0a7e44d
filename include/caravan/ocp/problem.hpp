#pragma once
/// The multiple-shooting optimal-control problem (paper (1), §III-B, §III-C) in the stage-wise form
/// the QP back-ends take.
///
/// Reformulation (DESIGN §4): each foot's world position is carried in the state as (x, y) with
/// z = z_g(x, y), constant while the foot is in stance and set by a landing input at touchdown. The
/// paper's r_f is then p_f - p, so (6) holds by construction and (7) is the foot state's
/// identity dynamics; foot states are rolled out exactly after every update, so both hold on every
/// iterate, not only at convergence. The cross-stage coupling of (7) disappears.
///
/// Tangent layout of a stage: state [payload 12 | robot i: body 12, feet 4 x 2]; input per robot
/// [f_LF..f_RH 4 x 3 | landing (x, y) 4 x 2 | f_h 3 | tau_h 3].
#include <array>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/dynamics.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/qp/ocp_qp.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

/// Kinds of constraints whose largest violation is reported.
enum class ConstraintKind : int {
  kDynamics = 0,  ///< (1c) multiple-shooting defects
  kTouchdown,     ///< (6)
  kStance,        ///< (7)
  kLegReach,      ///< (8a)
  kArmReach,      ///< (8b)
  kUnilateral,    ///< (9)
  kFriction,      ///< (10)
  kDitch,         ///< (11)
  kRegion,        ///< convex allowed regions
  kCount
};
inline constexpr int kNumConstraintKinds = static_cast<int>(ConstraintKind::kCount);
/// "dynamics", "touchdown", "stance", "leg_reach", "arm_reach", "unilateral", "friction", "ditch", "region".
const char* ToString(ConstraintKind kind);

inline constexpr int kRobotStateDim = kBodyTangentDim + 2 * kNumFeet;  // 20
inline constexpr int kRobotOcpInputDim = 3 * kNumFeet + 2 * kNumFeet + 6;  // 26
inline constexpr int kOcpForce = 0;    // + 3 f
inline constexpr int kOcpLanding = 12; // + 2 f
inline constexpr int kOcpHandForce = 20;
inline constexpr int kOcpHandTorque = 23;

/// One robot's decision inputs at a stage.
struct RobotOcpInput {
  std::array<Vec3, kNumFeet> f_W = ZeroVec3s();    ///< ground reaction forces, world
  std::array<Vec2, kNumFeet> land_W{Vec2::Zero(), Vec2::Zero(), Vec2::Zero(), Vec2::Zero()};  ///< touchdown (x, y)
  Vec3 f_h = Vec3::Zero();
  Vec3 tau_h = Vec3::Zero();
};
using FeetXY = std::array<Vec2, kNumFeet>;

/// The NLP variables: states x_k (k <= N), foot states, inputs u_k (k < N).
struct OcpIterate {
  std::vector<TeamState> x;                          ///< [k][body]
  std::vector<std::vector<FeetXY>> feet;             ///< [k][robot-1]
  std::vector<std::vector<RobotOcpInput>> u;         ///< [k][robot-1]
};

/// References of one stage (DESIGN §2, (14)).
struct StageReference {
  TeamState x;                                       ///< [body] x^{i*}
  std::vector<std::array<Vec3, kNumFeet>> foothold;  ///< [robot-1][foot] hip projected on the terrain, world
};

class OcpProblem {
 public:
  void Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings);

  int horizon() const { return settings_.horizon; }
  int num_robots() const { return team_.num_robots(); }
  const OcpQpDims& dims() const { return dims_; }
  const TeamDescription& team() const { return team_; }
  const Terrain& terrain() const { return terrain_; }
  const OcpSettings& settings() const { return settings_; }

  /// s_{k,f}^i for k = 0..N, and the flag before stage 0 (s_{-1}).
  std::vector<TeamContacts>& contacts() { return contacts_; }
  TeamContacts& contacts_before() { return contacts_before_; }
  std::vector<StageReference>& references() { return refs_; }
  const std::vector<StageReference>& references() const { return refs_; }

  /// Exact roll-out of the foot states from stage 0 (the landing map); keeps (6) and (7) exact.
  void RollOutFeet(OcpIterate& it) const;
  /// Builds the QP at `it` (Gauss-Newton Hessians; x_0 is fixed, qp.x0 = 0). Returns the cost.
  double Linearize(const OcpIterate& it, OcpQp& qp);
  /// Ones wherever A_k, B_k may be nonzero for any contact schedule (for sparse back-ends).
  void FillStructure(OcpQp& qp) const;
  /// Cost (tracking + regularization + penalties) at `it`.
  double Cost(const OcpIterate& it);
  /// l1 norm and max norm of the body dynamics defects at `it`.
  void Defects(const OcpIterate& it, double& l1, double& max_abs);
  /// out = it (+) alpha * step; feet rolled out again.
  void Retract(const OcpIterate& it, const OcpQpSolution& step, double alpha, OcpIterate& out) const;
  /// Largest violation of each constraint kind (indexed by ConstraintKind) at `it`.
  void Violations(const OcpIterate& it, double* max_violation);

  /// The paper's inputs (f, r = p_f - p, f_h, tau_h) at stage k, and world foot positions.
  void PaperInput(const OcpIterate& it, int k, TeamInput& u) const;
  Vec3 FootWorld(const Vec2& xy) const { return Vec3(xy.x(), xy.y(), terrain_.height->Height(xy.x(), xy.y())); }
  void AllocateIterate(OcpIterate& it) const;

 private:
  // Stage cost (and, when qp != nullptr, its Gauss-Newton model into qp's stage k blocks).
  double StageCost(const OcpIterate& it, int k, OcpQp* qp);

  TeamDescription team_;
  Terrain terrain_;
  OcpSettings settings_;
  OcpQpDims dims_;
  std::vector<TeamContacts> contacts_;
  TeamContacts contacts_before_;
  std::vector<StageReference> refs_;
  // Workspace.
  TeamState x_next_;
  TeamInput u_paper_;
  StepJacobians jac_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> rows_scratch_;  // 3 x max(nx, nu)
};

inline int RobotStateOffset(int robot) { return kBodyTangentDim + kRobotStateDim * (robot - 1); }
inline int RobotFootStateOffset(int robot, int foot) { return RobotStateOffset(robot) + kBodyTangentDim + 2 * foot; }
inline int RobotInputOffset(int robot) { return kRobotOcpInputDim * (robot - 1); }

}  // namespace caravan
