#pragma once
/// Residual terms of the optimal-control problem (issue 8), in the spirit of Crocoddyl's residual
/// models: every cost and every inequality of a stage is a small term with a name that writes
/// residuals h(x_k, u_k) and their Jacobians. One generic accumulator turns them into the cost, its
/// gradient and Gauss-Newton blocks (for penalties J' S''(h) J), and the violation report reads the
/// same residuals.
///
/// A term writes residual blocks of up to kMaxRows rows over up to kMaxVars variable groups of the
/// stage (a group: up to 3 consecutive coordinates of the tangent state x_k or of the input u_k, see
/// the layout in problem.hpp). A block is either
///   - least squares: cost sum_r w_r h_r^2 (tracking (12), regularization (13)), or
///   - an inequality family: each row h_r <= 0 enforced through the penalty (15) with that family's
///     (K, eps) (DESIGN §2), reported as a violation max(h_r, 0) in the family's units.
///
/// Adding a term: one new file in src/ocp/terms/ that defines a StageTerm and its factory, and one
/// line in StandardTerms() (src/ocp/terms/standard_terms.cpp).
#include <array>
#include <memory>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/model/team.hpp"
#include "caravan/ocp/settings.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

struct OcpModel;
struct OcpIterate;
struct StageReference;

/// Consecutive coordinates of the stage's tangent state (input == false) or input (input == true).
struct VarBlock {
  /// True: a group of u_k; false: of the tangent state x_k.
  bool input = false;
  int offset = 0;  ///< into x_k's tangent vector (nx) or u_k (nu)
  int size = 3;    ///< 1..3
  bool identity = false;  ///< dh / d var = I (rows == size): the accumulator adds diagonals directly
};

/// Up to kMaxRows residuals and their Jacobian with respect to up to kMaxVars variable groups.
struct Residual {
  /// Residual rows per block, at most.
  static constexpr int kMaxRows = 4;
  /// Variable groups per block, at most.
  static constexpr int kMaxVars = 4;
  /// Fixed-size storage of the rows.
  using RowVector = Eigen::Matrix<double, kMaxRows, 1>;
  /// Fixed-size storage of one group's Jacobian block (rows x up to 3).
  using Jacobian = Eigen::Matrix<double, kMaxRows, 3>;

  /// Rows in use.
  int rows = 0;
  RowVector h = RowVector::Zero();       ///< h[0..rows)
  RowVector weight = RowVector::Zero();  ///< least squares: w[0..rows); unused by inequalities
  /// Variable groups in use.
  int vars = 0;
  /// var[0..vars): the groups J is taken with respect to.
  std::array<VarBlock, kMaxVars> var{};
  std::array<Jacobian, kMaxVars> J{};    ///< J[v].topLeftCorner(rows, var[v].size) = dh / d var[v]

  /// Starts a block of `num_rows` rows with no variables (rows past num_rows stay zero, so that the
  /// accumulator may work on the fixed-size blocks).
  void Reset(int num_rows) {
    rows = num_rows;
    vars = 0;
    h.setZero();
    weight.setZero();
  }
  /// Adds a variable group and returns its Jacobian block (rows x size, zeroed) to fill in.
  Eigen::Block<Jacobian> AddVar(bool input, int offset, int size) {
    var[static_cast<size_t>(vars)] = VarBlock{input, offset, size, false};
    Jacobian& j = J[static_cast<size_t>(vars)];
    ++vars;
    j.setZero();
    return j.block(0, 0, rows, size);
  }
  /// Adds a variable group on which h depends with the identity (h = var - constant; rows == size).
  void AddIdentityVar(bool input, int offset) {
    AddVar(input, offset, rows).setIdentity();
    var[static_cast<size_t>(vars - 1)].identity = true;
  }
};

/// Where a term's residuals go: the cost, the Gauss-Newton model, the violation report, a test.
class ResidualSink {
 public:
  virtual ~ResidualSink() = default;
  /// Cost sum_r w_r h_r^2.
  virtual void LeastSquares(const Residual& r) = 0;
  /// Each row h_r <= 0, through (15) with `family`'s settings.
  virtual void Inequality(PenaltyFamily family, const Residual& r) = 0;
  /// False when the sink needs no Jacobians (cost and violations): a term may then skip AddVar.
  virtual bool wants_jacobians() const { return true; }
  /// False when the sink reads only inequalities (the violation report): cost terms are skipped.
  virtual bool wants_costs() const { return true; }
};

/// What every term reads at stage k, computed once per stage before the terms run (Crocoddyl's
/// calc cache). Valid during one stage evaluation only.
struct StageView {
  /// The problem description.
  const OcpModel& model;
  /// The iterate being evaluated.
  const OcpIterate& it;
  /// The stage, 0..N.
  int k = 0;
  bool terminal = false;                          ///< k == N: no inputs
  const TeamContacts& contacts;                   ///< s_k [robot-1]
  const StageReference& ref;                      ///< references at k
  const StageReference* next_ref = nullptr;       ///< references at k + 1 (nullptr at k = N)
  const Mat3* R_WB = nullptr;                     ///< [body] rotation of each body at x_k
  const TerrainPoint* foot_terrain = nullptr;     ///< [4 (robot-1) + foot] ground under each foot state
  const Vec3* p_WF = nullptr;                     ///< [4 (robot-1) + foot] foot position, world

  /// The terrain under robot `robot`'s (1..R) foot `foot`.
  const TerrainPoint& FootTerrain(int robot, int foot) const { return foot_terrain[4 * (robot - 1) + foot]; }
  /// Robot `robot`'s (1..R) foot `foot` in the world [m].
  const Vec3& FootWorld(int robot, int foot) const { return p_WF[4 * (robot - 1) + foot]; }
  /// R_WB of body `body` (0 the payload, i robot i) at x_k.
  const Mat3& Rotation(int body) const { return R_WB[body]; }
  /// s_{k,f} of robot `robot` (1..R), foot `foot`.
  bool InStance(int robot, int foot) const {
    return contacts[static_cast<size_t>(robot - 1)][static_cast<size_t>(foot)];
  }
};

/// One cost or constraint of the stage-wise problem.
class StageTerm {
 public:
  virtual ~StageTerm() = default;
  /// A short snake_case name ("leg_reach", "body_tracking", ...), unique in a term list.
  virtual const char* name() const = 0;
  /// Where the term comes from: "(8a)", "(12a)-(12d)", or "not in the paper".
  virtual const char* equation() const = 0;
  /// True for a term that writes only inequalities (a constraint), false for a cost term.
  virtual bool is_constraint() const = 0;
  /// Writes every residual block of stage `view.k` into `sink`. Must not allocate.
  virtual void Evaluate(const StageView& view, ResidualSink& sink) const = 0;
};

/// Every term of a problem, evaluated in order.
using TermList = std::vector<std::unique_ptr<const StageTerm>>;

/// The terms of the paper's problem (DESIGN §2) in evaluation order.
TermList StandardTerms();

}  // namespace caravan
