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
#include <memory>
#include <utility>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/dynamics.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/ocp/stage_pool.hpp"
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
/// The number of ConstraintKind values (the size of the violation arrays).
inline constexpr int kNumConstraintKinds = static_cast<int>(ConstraintKind::kCount);
/// "dynamics", "touchdown", "stance", "leg_reach", "arm_reach", "unilateral", "friction", "ditch", "region",
/// "actuator".
const char* ToString(ConstraintKind kind);

/// Tangent size of one robot in the OCP state: its body (12) and its four feet's (x, y) (8): 20.
inline constexpr int kRobotStateDim = kBodyTangentDim + 2 * kNumFeet;  // 20
/// Inputs of one robot in the OCP: forces 4 x 3, landings 4 x 2, f_h 3, tau_h 3: 26.
inline constexpr int kRobotOcpInputDim = 3 * kNumFeet + 2 * kNumFeet + 6;  // 26
/// Offset of foot f's ground force in a robot's OCP input: kOcpForce + 3 f (world [N]).
inline constexpr int kOcpForce = 0;    // + 3 f
/// Offset of foot f's landing (x, y) in a robot's OCP input: kOcpLanding + 2 f (world [m]).
inline constexpr int kOcpLanding = 12; // + 2 f
/// Offset of the hand force f_h in a robot's OCP input (world [N], on the robot).
inline constexpr int kOcpHandForce = 20;
/// Offset of the hand torque tau_h in a robot's OCP input (world [N m], on the robot).
inline constexpr int kOcpHandTorque = 23;

/// One robot's decision inputs at a stage.
struct RobotOcpInput {
  std::array<Vec3, kNumFeet> f_W = ZeroVec3s();    ///< ground reaction forces, world
  std::array<Vec2, kNumFeet> land_W{Vec2::Zero(), Vec2::Zero(), Vec2::Zero(), Vec2::Zero()};  ///< touchdown (x, y)
  /// Hand force on the robot, world [N]; the payload receives -f_h.
  Vec3 f_h = Vec3::Zero();
  /// Hand torque on the robot, world [N m]; the payload receives -tau_h.
  Vec3 tau_h = Vec3::Zero();
};
/// The four feet's world (x, y) [m] of one robot, LF RF LH RH (z = z_g(x, y)).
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
  /// The controller's team (payload and external forces as last set).
  TeamDescription team;
  /// The terrain the constraints and references use.
  Terrain terrain;
  /// The problem's parameters (horizon, dt, weights, penalties, switches).
  OcpSettings settings;
  /// Stage sizes of the QP: nx = 12 + 20 R at every stage, nu = 26 R for k < N.
  OcpQpDims dims;
  TermList terms;  ///< every cost and inequality of a stage

  /// Validates nothing (the caller has); sizes dims from the team and horizon; terms = StandardTerms().
  void Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings);
  /// N.
  int horizon() const { return settings.horizon; }
  /// R.
  int num_robots() const { return team.num_robots(); }
};

/// What changes from one MPC step to the next and is read by every stage: the contact schedule and
/// the references. Written before a linearization, read-only during it.
struct OcpSchedule {
  std::vector<TeamContacts> contacts;    ///< [k <= N] s_{k,f}^i
  TeamContacts contacts_before;          ///< s_{-1}
  std::vector<StageReference> refs;      ///< [k <= N]
  /// Sizes every vector for the model's horizon and team (allocates).
  void Resize(const OcpModel& model);
};

/// One worker's scratch for evaluating a stage (Pinocchio's Data): sized at setup, never reallocated.
struct StageWorkspace {
  TeamState x_next;                        ///< [body] the step's prediction
  TeamInput u_paper;                       ///< [robot-1] the paper's inputs of the stage
  /// Jacobians of the step, sized for the team.
  StepJacobians jac;
  Eigen::Matrix<double, 3, Eigen::Dynamic> rows_scratch;  ///< 3 x max(nx, nu)
  std::vector<Mat3> R_WB;                  ///< [body]
  std::vector<TerrainPoint> foot_terrain;  ///< [4 (robot-1) + foot]
  std::vector<Vec3> p_WF;                  ///< [4 (robot-1) + foot]
  /// Sizes every member for the model (allocates).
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
/// `zero_all` false: A_k and B_k are known to be zero outside the blocks this writes (a QP this
/// function wrote before), which are then not zeroed again.
void LinearizeDynamics(const OcpModel& model, const OcpSchedule& schedule, const OcpIterate& it, int k,
                       StageWorkspace& ws, OcpQp& qp, bool zero_all = true);

/// The multiple-shooting problem: a model, the step's schedule and one worker's workspace.
class OcpProblem {
 public:
  /// Copies the team, terrain and settings and sizes the schedule, workspace and dims (allocates; the only
  /// setup call).
  void Setup(const TeamDescription& team, const Terrain& terrain, const OcpSettings& settings);

  /// N.
  int horizon() const { return model_.settings.horizon; }
  /// R.
  int num_robots() const { return model_.team.num_robots(); }
  /// The QP's stage sizes.
  const OcpQpDims& dims() const { return model_.dims; }
  /// The team modelled.
  const TeamDescription& team() const { return model_.team; }
  /// The terrain in use.
  const Terrain& terrain() const { return model_.terrain; }
  /// The problem's parameters.
  const OcpSettings& settings() const { return model_.settings; }
  /// The whole constant description.
  const OcpModel& model() const { return model_; }
  /// The contacts and references of the current step.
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
  /// s_{k,f}^i for k = 0..N, [k][robot-1][foot].
  const std::vector<TeamContacts>& contacts() const { return schedule_.contacts; }
  /// s_{-1}: the flags before stage 0, [robot-1][foot].
  TeamContacts& contacts_before() { return schedule_.contacts_before; }
  /// The references of stages k = 0..N (ComputeReferences fills them).
  std::vector<StageReference>& references() { return schedule_.refs; }
  /// The references of stages k = 0..N.
  const std::vector<StageReference>& references() const { return schedule_.refs; }

  /// Exact roll-out of the foot states from stage 0 (the landing map); keeps (6) and (7) exact.
  void RollOutFeet(OcpIterate& it) const;
  /// Builds the QP at `it` (Gauss-Newton Hessians; x_0 is fixed, qp.x0 = 0). Returns the cost. With
  /// settings().threads > 1 the stages are shared out over the problem's StagePool (copies of the
  /// problem share it: do not linearize two copies at once).
  double Linearize(const OcpIterate& it, OcpQp& qp);
  /// The Gauss-Newton cost blocks (Q, q, R, S, r) of the QP at `it`, as Linearize writes them, without
  /// the dynamics (A, B, b untouched): undoes a RefineCostModel. Returns the cost at `it`.
  double LinearizeCost(const OcpIterate& it, OcpQp& qp);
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
  /// The world point (x, y, z_g(x, y)) of a foot state [m].
  Vec3 FootWorld(const Vec2& xy) const {
    return Vec3(xy.x(), xy.y(), model_.terrain.height->Height(xy.x(), xy.y()));
  }
  /// Sizes `it` for the horizon and team (allocates).
  void AllocateIterate(OcpIterate& it) const;

 private:
  OcpModel model_;
  OcpSchedule schedule_;
  StageWorkspace ws_;
  std::shared_ptr<StagePool> pool_;          ///< settings.threads > 1: the other threads
  std::vector<StageWorkspace> worker_ws_;    ///< [worker - 1]: their scratch
  std::vector<double> stage_cost_;           ///< [k <= N]: summed in stage order
  const OcpQp* last_qp_ = nullptr;           ///< the QP Linearize wrote last (its A, B need no zeroing)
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
///@{
/// Offsets of dtheta (body frame [rad]), dpdot (world [m/s]) and dOmega (body [rad/s]) in a body's 12.
inline constexpr int kTangentP = 0, kTangentTheta = 3, kTangentV = 6, kTangentOmega = 9;
///@}
/// Offset of body `body` (0 the payload, i robot i) in the OCP's tangent state.
inline int BodyStateOffset(int body) { return body == 0 ? 0 : kBodyTangentDim + kRobotStateDim * (body - 1); }
/// Offset of robot `robot` (1..R) in the OCP's tangent state: its body's 12, then its feet's 8.
inline int RobotStateOffset(int robot) { return kBodyTangentDim + kRobotStateDim * (robot - 1); }
/// Offset of foot `foot`'s (x, y) of robot `robot` in the OCP's tangent state.
inline int RobotFootStateOffset(int robot, int foot) { return RobotStateOffset(robot) + kBodyTangentDim + 2 * foot; }
/// Offset of robot `robot`'s (1..R) 26 inputs in the OCP's input vector.
inline int RobotInputOffset(int robot) { return kRobotOcpInputDim * (robot - 1); }

}  // namespace caravan
