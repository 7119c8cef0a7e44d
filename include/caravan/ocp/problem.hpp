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
#include <utility>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/dynamics.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/ocp/term.hpp"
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
  kActuator,      ///< hip-abduction and hand torque limits [N m]
  kCount
};
inline constexpr int kNumConstraintKinds = static_cast<int>(ConstraintKind::kCount);
/// "dynamics", "touchdown", "stance", "leg_reach", "arm_reach", "unilateral", "friction", "ditch", "region",
/// "actuator".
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

/// The problem description (Pinocchio's Model): what does not change while a problem is solved.
/// Const while stages are evaluated, so several workers may read it at once.
struct OcpModel {
  TeamDescription team;
  Terrain terrain;
  OcpSettings settings;
  OcpQpDims dims;
  TermList terms;  ///< every cost and inequality of a stage

  /// Validates nothing (the caller has); sizes dims from the team and horizon; terms = StandardTerms().
  void Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings);
  int horizon() const { return settings.horizon; }
  int num_robots() const { return team.num_robots(); }
};

/// What changes from one MPC step to the next and is read by every stage: the contact schedule and
/// the references. Written before a linearization, read-only during it.
struct OcpSchedule {
  std::vector<TeamContacts> contacts;    ///< [k <= N] s_{k,f}^i
  TeamContacts contacts_before;          ///< s_{-1}
  std::vector<StageReference> refs;      ///< [k <= N]
  void Resize(const OcpModel& model);
};

/// One worker's scratch for evaluating a stage (Pinocchio's Data): sized at setup, never reallocated.
struct StageWorkspace {
  TeamState x_next;                        ///< [body] the step's prediction
  TeamInput u_paper;                       ///< [robot-1] the paper's inputs of the stage
  StepJacobians jac;
  Eigen::Matrix<double, 3, Eigen::Dynamic> rows_scratch;  ///< 3 x max(nx, nu)
  std::vector<Mat3> R_WB;                  ///< [body]
  std::vector<TerrainPoint> foot_terrain;  ///< [4 (robot-1) + foot]
  std::vector<Vec3> p_WF;                  ///< [4 (robot-1) + foot]
  void Resize(const OcpModel& model);
};

/// The paper's inputs (f, r = p_f - p, f_h, tau_h) of stage k (the inputs of N - 1 at k = N).
void PaperInputAt(const OcpModel& model, const OcpIterate& it, int k, TeamInput& u);
/// Cost of stage k (tracking, regularization, penalties) at `it`; with `qp`, also its Gauss-Newton
/// model into qp's stage-k blocks Q, q (and R, S, r for k < N), which the caller has zeroed.
double StageCost(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                 StageWorkspace& ws, OcpQp* qp);
/// Runs every term of stage k into `sink` (the view's cache is filled from `it` first).
void EvaluateTerms(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                   StageWorkspace& ws, ResidualSink& sink);
/// Dynamics of stage k < N linearized into qp's A_k, B_k, b_k (the defect f(x_k, u_k) - x_{k+1}).
void LinearizeDynamics(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                       StageWorkspace& ws, OcpQp& qp);

/// The multiple-shooting problem: a model, the step's schedule and one worker's workspace.
class OcpProblem {
 public:
  void Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings);

  int horizon() const { return model_.settings.horizon; }
  int num_robots() const { return model_.team.num_robots(); }
  const OcpQpDims& dims() const { return model_.dims; }
  const TeamDescription& team() const { return model_.team; }
  const Terrain& terrain() const { return model_.terrain; }
  const OcpSettings& settings() const { return model_.settings; }
  const OcpModel& model() const { return model_; }
  const OcpSchedule& schedule() const { return schedule_; }
  /// Replaces the terrain (a new height map, ditches or regions); sizes do not change.
  void SetTerrain(Terrain terrain) { model_.terrain = std::move(terrain); }
  /// Replaces the payload's mass, inertia and handles (the same number of handles: no allocation).
  void SetPayload(const PayloadDescription& payload) { model_.team.payload = payload; }
  /// Replaces the model's external forces (TeamDescription::external_force_W; same size as the team's:
  /// copied, no allocation once the team has R+1 entries).
  void SetExternalForces(const std::vector<Vec3>& force_W) { model_.team.external_force_W = force_W; }

  /// s_{k,f}^i for k = 0..N, and the flag before stage 0 (s_{-1}).
  std::vector<TeamContacts>& contacts() { return schedule_.contacts; }
  const std::vector<TeamContacts>& contacts() const { return schedule_.contacts; }
  TeamContacts& contacts_before() { return schedule_.contacts_before; }
  std::vector<StageReference>& references() { return schedule_.refs; }
  const std::vector<StageReference>& references() const { return schedule_.refs; }

  /// Exact roll-out of the foot states from stage 0 (the landing map); keeps (6) and (7) exact.
  void RollOutFeet(OcpIterate& it) const;
  /// Builds the QP at `it` (Gauss-Newton Hessians; x_0 is fixed, qp.x0 = 0). Returns the cost.
  double Linearize(const OcpIterate& it, OcpQp& qp);
  /// Rebuilds the cost blocks (Q, q, R, S, r) of `qp`, linearized at `it`, with the inequality rows
  /// that the QP step `step` predicts active: a row inactive at `it` (h <= -eps) whose linear
  /// prediction h + J d is active enters with the penalty's second-order expansion about the
  /// prediction (one semi-smooth Newton update of the active set). A, B, b are not touched. Returns
  /// the number of such rows predicted above trigger[family] (in the family's units): 0 means the
  /// step violates nothing it could not see, so solving again would change little. `model_at_step`
  /// (optional) receives the Gauss-Newton model of the cost at the step with every penalty as it is
  /// there (piecewise): sum w (h + J d)^2 + sum S(h + J d), to compare candidate steps.
  int RefineCostModel(const OcpIterate& it, const OcpQpSolution& step, const double* trigger, OcpQp& qp,
                      double* model_at_step = nullptr);
  /// Ones wherever A_k, B_k may be nonzero for any contact schedule (for sparse back-ends).
  void FillStructure(OcpQp& qp) const;
  /// Cost (tracking + regularization + penalties) at `it`.
  double Cost(const OcpIterate& it);
  /// l1 norm and max norm of the body dynamics defects at `it`.
  void Defects(const OcpIterate& it, double& l1, double& max_abs);
  /// out = it (+) alpha * step; feet rolled out again.
  void Retract(const OcpIterate& it, const OcpQpSolution& step, double alpha, OcpIterate& out) const;
  /// Largest violation of each constraint kind (indexed by ConstraintKind) at `it`, in its units
  /// (m for reach, ditches, regions and (6), (7); N for (9), (10); the state's units for defects).
  /// The inequalities come from the same terms as the cost.
  void Violations(const OcpIterate& it, double* max_violation);

  /// The paper's inputs (f, r = p_f - p, f_h, tau_h) at stage k, and world foot positions.
  void PaperInput(const OcpIterate& it, int k, TeamInput& u) const;
  Vec3 FootWorld(const Vec2& xy) const {
    return Vec3(xy.x(), xy.y(), model_.terrain.height->Height(xy.x(), xy.y()));
  }
  void AllocateIterate(OcpIterate& it) const;

 private:
  OcpModel model_;
  OcpSchedule schedule_;
  StageWorkspace ws_;
};

/// The inequality family a constraint kind reports, or kCount for the equality kinds.
PenaltyFamily FamilyOf(ConstraintKind kind);
/// The constraint kind of a family's violations.
ConstraintKind KindOf(PenaltyFamily family);

/// d(x, y, z_g(x, y)) / d(x, y) of a foot state.
inline Mat32 FootTangent(const TerrainPoint& tp) {
  Mat32 t;
  t << 1.0, 0.0, 0.0, 1.0, tp.dz.x(), tp.dz.y();
  return t;
}

/// Tangent layout of one body: [dp, dtheta (body frame), dpdot, dOmega].
inline constexpr int kTangentP = 0, kTangentTheta = 3, kTangentV = 6, kTangentOmega = 9;
inline int BodyStateOffset(int body) { return body == 0 ? 0 : kBodyTangentDim + kRobotStateDim * (body - 1); }
inline int RobotStateOffset(int robot) { return kBodyTangentDim + kRobotStateDim * (robot - 1); }
inline int RobotFootStateOffset(int robot, int foot) { return RobotStateOffset(robot) + kBodyTangentDim + 2 * foot; }
inline int RobotInputOffset(int robot) { return kRobotOcpInputDim * (robot - 1); }

}  // namespace caravan
