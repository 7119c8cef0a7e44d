// Every registered term against numerical differentiation (Crocoddyl's test_actions, MuJoCo's
// derivative tests): residual Jacobians at every stage including 0 and N, the Gauss-Newton blocks
// against J' W J and J' S''(h) J built from finite-difference Jacobians, and the dynamics rows A, B
// of every stage against central differences of the defect map.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <string>

#include "caravan/model/leg_kinematics.hpp"
#include "caravan/ocp/penalty.hpp"
#include "caravan/ocp/problem.hpp"
#include "caravan/ocp/references.hpp"
#include "testing/fixtures.hpp"

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }
constexpr int kN = 5;
constexpr int kR = 2;

struct Problem {
  OcpProblem ocp;
  OcpIterate it;
};

// A ramp with a ditch and a stepping stone under the feet, trotting with a turn; blends so wide that
// every ditch and region face writes residuals (their Jacobians do not depend on eps).
void Build(Problem& pb, unsigned seed, double ditch_margin = 0.0,
           FrictionModel friction_model = FrictionModel::kPyramid) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  TeamDescription team = testing::BeamTeam(kR);
  for (RobotDescription& r : team.robots) {  // actuator limits on: their term writes residuals too
    r.leg_torque_limit = Vec3(20.0, 55.0, 55.0);
    r.hip_offset = 0.04;
    r.hand_torque_limit = 30.0;
    // Four arm joints: two blocks of rows (3 + 1), axes not along the body axes.
    // Their links' weight too (mass moments not along the axes), so that its rotation with the body
    // enters the Jacobians checked below.
    r.arm_joints = {{"j1", Vec3(0.0, 0.0, 1.0), Vec3(0.2, 0.0, 0.1), 30.0, Vec3(0.4, 0.05, 0.3)},
                    {"j2", Vec3(0.0, 1.0, 0.0), Vec3(0.2, 0.0, 0.15), 60.0, Vec3(0.35, -0.02, 0.25)},
                    {"j3", Vec3(0.0, 0.6, 0.8), Vec3(-0.1, 0.02, 0.4), 30.0, Vec3(0.3, 0.1, -0.05)},
                    {"j4", Vec3(0.8, 0.0, 0.6), Vec3(0.15, 0.0, 0.35), 30.0, Vec3(0.1, 0.02, 0.08)}};
  }
  Terrain terrain;
  terrain.height = std::make_shared<RampTerrain>(0.6, 0.4, 0.5);
  terrain.ditches.push_back(Ditch{1.0, 0.2, -1.3, 0.1});
  ConvexRegion stone;
  stone.faces = {HalfSpace{Vec3(1.0, 0.1, 0.0), -2.0}, HalfSpace{Vec3(-1.0, 0.0, 0.2), -2.0},
                 HalfSpace{Vec3(0.0, 1.0, 0.0), -0.5}, HalfSpace{Vec3(0.1, -1.0, 0.0), -0.5}};
  terrain.allowed_regions.push_back(stone);
  OcpSettings settings;
  settings.horizon = kN;
  settings.penalty[PenaltyFamily::kDitch].eps = 10.0;
  settings.penalty[PenaltyFamily::kRegion].eps = 10.0;
  settings.constraints.actuator = true;
  settings.constraints.arm_joints = true;
  settings.weights.w_squeeze = 1e-3;  // the internal-squeeze cost writes residuals too
  settings.ditch_margin = ditch_margin;
  settings.friction_model = friction_model;
  pb.ocp.Setup(team, terrain, settings);
  std::vector<GaitSchedule> gaits{GaitSchedule(Gait::Trot()), GaitSchedule(Gait::Crawl(), 0.3)};
  std::vector<ContactFlags> samples(kN + 2);
  for (int i = 0; i < kR; ++i) {
    gaits[Z(i)].Sample(0.1 * seed, settings.dt, kN + 2, samples);
    pb.ocp.contacts_before()[Z(i)] = samples[0];
    for (int k = 0; k <= kN; ++k) pb.ocp.contacts()[Z(k)][Z(i)] = samples[Z(k + 1)];
  }
  ComputeReferences(team, terrain, settings, {{0.0, {0.3, 0.1, 0.2}}}, 0.0, PlanarPose{}, pb.ocp.references());
  pb.ocp.AllocateIterate(pb.it);
  for (int k = 0; k <= kN; ++k) {
    for (int b = 0; b <= kR; ++b) {
      BodyState& x = pb.it.x[Z(k)][Z(b)];
      x = pb.ocp.references()[Z(k)].x[Z(b)];
      x.p += 0.05 * Vec3(u(rng), u(rng), u(rng));
      x.q = x.q * QuatExp(0.1 * Vec3(u(rng), u(rng), u(rng)));
      x.v += 0.2 * Vec3(u(rng), u(rng), u(rng));
      x.w += 0.2 * Vec3(u(rng), u(rng), u(rng));
    }
    for (int i = 0; i < kR; ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        pb.it.feet[Z(k)][Z(i)][Z(f)] = pb.ocp.references()[Z(k)].foothold[Z(i)][Z(f)].head<2>() + 0.2 * Vec2(u(rng), u(rng));
      }
    }
  }
  for (int k = 0; k < kN; ++k) {
    for (int i = 0; i < kR; ++i) {
      RobotOcpInput& ui = pb.it.u[Z(k)][Z(i)];
      for (int f = 0; f < kNumFeet; ++f) {
        ui.f_W[Z(f)] = Vec3(60 * u(rng), 60 * u(rng), 40 + 60 * u(rng));
        ui.land_W[Z(f)] = Vec2(u(rng), u(rng));
      }
      ui.f_h = 50 * Vec3(u(rng), u(rng), u(rng));
      ui.tau_h = 5 * Vec3(u(rng), u(rng), u(rng));
    }
  }
}

// it (+) (dx, du) at stage k only: bodies through the exponential map, feet and inputs additively.
OcpIterate Perturbed(const OcpIterate& it, int k, const Eigen::VectorXd& dx, const Eigen::VectorXd& du) {
  OcpIterate out = it;
  for (int b = 0; b <= kR; ++b) {
    BodyState& x = out.x[Z(k)][Z(b)];
    const int o = BodyStateOffset(b);
    x.p += dx.segment<3>(o + kTangentP);
    x.q = x.q * QuatExp(dx.segment<3>(o + kTangentTheta));
    x.v += dx.segment<3>(o + kTangentV);
    x.w += dx.segment<3>(o + kTangentOmega);
  }
  for (int i = 1; i <= kR; ++i) {
    for (int f = 0; f < kNumFeet; ++f) out.feet[Z(k)][Z(i - 1)][Z(f)] += dx.segment<2>(RobotFootStateOffset(i, f));
  }
  if (k == kN || du.size() == 0) return out;
  for (int i = 1; i <= kR; ++i) {
    RobotOcpInput& u = out.u[Z(k)][Z(i - 1)];
    const int o = RobotInputOffset(i);
    for (int f = 0; f < kNumFeet; ++f) {
      u.f_W[Z(f)] += du.segment<3>(o + kOcpForce + 3 * f);
      u.land_W[Z(f)] += du.segment<2>(o + kOcpLanding + 2 * f);
    }
    u.f_h += du.segment<3>(o + kOcpHandForce);
    u.tau_h += du.segment<3>(o + kOcpHandTorque);
  }
  return out;
}

// What one term wrote at one stage: each block with its kind, values and dense Jacobian [x_k | u_k].
struct Block {
  bool inequality = false;
  PenaltyFamily family = PenaltyFamily::kCount;
  int rows = 0;
  Eigen::VectorXd h, weight;
  Eigen::MatrixXd J;  // rows x (nx + nu)
};

class RecordingSink final : public ResidualSink {
 public:
  RecordingSink(int nx, int nu) : nx_(nx), nu_(nu) {}
  void LeastSquares(const Residual& r) override { Record(r, false, PenaltyFamily::kCount); }
  void Inequality(PenaltyFamily family, const Residual& r) override { Record(r, true, family); }
  std::vector<Block> blocks;

 private:
  void Record(const Residual& r, bool inequality, PenaltyFamily family) {
    Block b;
    b.inequality = inequality;
    b.family = family;
    b.rows = r.rows;
    b.h = r.h.head(r.rows);
    b.weight = r.weight.head(r.rows);
    b.J = Eigen::MatrixXd::Zero(r.rows, nx_ + nu_);
    for (int v = 0; v < r.vars; ++v) {
      const VarBlock& var = r.var[Z(v)];
      b.J.block(0, (var.input ? nx_ : 0) + var.offset, r.rows, var.size) +=
          r.J[Z(v)].topLeftCorner(r.rows, var.size);
    }
    blocks.push_back(b);
  }
  int nx_, nu_;
};

std::vector<Block> Record(const OcpProblem& ocp, const StageTerm& term, const OcpIterate& it, int k) {
  const int nx = ocp.dims().nx[Z(k)], nu = ocp.dims().nu[0];
  StageWorkspace ws;
  ws.Resize(ocp.model());
  RecordingSink sink(nx, nu);
  // The whole stage fills the view's cache (into a sink that drops it), then the one term is recorded.
  struct Null final : ResidualSink {
    void LeastSquares(const Residual&) override {}
    void Inequality(PenaltyFamily, const Residual&) override {}
  } null;
  EvaluateTerms(ocp.model(), ocp.schedule(), it, k, ws, null);
  const StageView view{ocp.model(),         it, k, k == ocp.horizon(), ocp.schedule().contacts[Z(k)],
                       ocp.schedule().refs[Z(k)], k < ocp.horizon() ? &ocp.schedule().refs[Z(k + 1)] : nullptr,
                       ws.R_WB.data(),      ws.foot_terrain.data(), ws.p_WF.data()};
  term.Evaluate(view, sink);
  return sink.blocks;
}

// Dense finite-difference Jacobian of every block a term writes at stage k, in [x_k | u_k].
std::vector<Eigen::MatrixXd> FiniteDifferenceJacobians(const OcpProblem& ocp, const StageTerm& term,
                                                       const OcpIterate& it, int k, size_t num_blocks) {
  const int nx = ocp.dims().nx[Z(k)], nu = ocp.dims().nu[0];
  const int n = k == ocp.horizon() ? nx : nx + nu;
  const double h = 1e-6;
  std::vector<Eigen::MatrixXd> J(num_blocks);
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(nx), du = Eigen::VectorXd::Zero(nu);
    (j < nx ? dx[j] : du[j - nx]) = h;
    const std::vector<Block> plus = Record(ocp, term, Perturbed(it, k, dx, du), k);
    const std::vector<Block> minus = Record(ocp, term, Perturbed(it, k, -dx, -du), k);
    EXPECT_EQ(plus.size(), num_blocks) << term.name() << ": the perturbation changed the blocks written";
    EXPECT_EQ(minus.size(), num_blocks) << term.name();
    if (plus.size() != num_blocks || minus.size() != num_blocks) return {};
    for (size_t b = 0; b < num_blocks; ++b) {
      if (J[b].size() == 0) J[b] = Eigen::MatrixXd::Zero(plus[b].rows, nx + nu);
      J[b].col(j) = (plus[b].h - minus[b].h) / (2 * h);
    }
  }
  return J;
}

TEST(Terms, StandardListNamesEveryTermOnceWithItsEquation) {
  const TermList terms = StandardTerms();
  std::set<std::string> names;
  for (const auto& t : terms) {
    EXPECT_TRUE(names.insert(t->name()).second) << t->name() << " appears twice";
    EXPECT_GT(std::string(t->equation()).size(), 0u) << t->name();
  }
  for (const char* expected : {"body_tracking", "foothold_tracking", "foot_force_regularization",
                               "landing_regularization", "hand_wrench_regularization", "arm_reach", "leg_reach",
                               "ditch_avoidance", "allowed_regions", "unilateral", "friction_pyramid", "actuator_limits",
                               "internal_squeeze"}) {
    EXPECT_EQ(names.count(expected), 1u) << expected;
  }
}

// Every term, every stage (0..N), three random points: the analytic Jacobian over all of [x_k | u_k]
// (so a dependence a term forgot to declare shows as a mismatch) against central differences.
void CheckEveryTermsJacobian(FrictionModel friction_model) {
  std::set<std::string> written;
  long compared = 0, differing_bits = 0;
  for (unsigned seed : {1u, 2u, 3u}) {
    Problem pb;
    Build(pb, seed, 0.0, friction_model);
    for (const auto& term : pb.ocp.model().terms) {
      for (int k = 0; k <= kN; ++k) {
        const std::vector<Block> blocks = Record(pb.ocp, *term, pb.it, k);
        if (blocks.empty()) continue;
        written.insert(term->name());
        const std::vector<Eigen::MatrixXd> fd = FiniteDifferenceJacobians(pb.ocp, *term, pb.it, k, blocks.size());
        ASSERT_EQ(fd.size(), blocks.size());
        for (size_t b = 0; b < blocks.size(); ++b) {
          // The violation report skips cost terms: a constraint writes inequalities only, a cost none.
          EXPECT_EQ(blocks[b].inequality, term->is_constraint()) << term->name();
          for (int r = 0; r < blocks[b].rows; ++r) {
            for (int c = 0; c < fd[b].cols(); ++c) {
              const double an = blocks[b].J(r, c), num = fd[b](r, c);
              if (an != 0.0) {
                ++compared;
                if (an != num) ++differing_bits;
              }
              // Central differences with h = 1e-6: truncation ~1e-12 |h'''|, rounding ~1e-10 |h| / 1e-6.
              const double tol = 1e-6 * std::max(1.0, std::abs(an)) + 1e-9 * std::max(1.0, blocks[b].h.norm());
              ASSERT_NEAR(an, num, tol) << term->name() << " stage " << k << " block " << b << " row " << r
                                        << " column " << c << " (" << (c < pb.ocp.dims().nx[Z(k)] ? "x" : "u") << ")";
            }
          }
        }
      }
    }
  }
  // The two computations are genuinely different (not the same code compared with itself) ...
  EXPECT_GT(differing_bits, compared / 2) << "of " << compared << " nonzero entries";
  // ... and every term was exercised.
  for (const auto& term : StandardTerms()) EXPECT_EQ(written.count(term->name()), 1u) << term->name() << " wrote nothing";
}

TEST(Terms, EveryTermsJacobianMatchesCentralDifferencesAtEveryStage) { CheckEveryTermsJacobian(FrictionModel::kPyramid); }

// The inner octagon's faces move with the terrain normal and tangents under the foot (the fixture's ramp).
TEST(Terms, EveryTermsJacobianMatchesCentralDifferencesWithTheInnerOctagon) {
  CheckEveryTermsJacobian(FrictionModel::kInnerOctagon);
}

// OcpProblem::RefineCostModel's model of the cost at a step d, sum w (h + J d)^2 + sum S(h + J d) (what
// the SQP's active-set refinement compares steps by), is the cost at it (+) d to second order: it is the
// cost at d = 0, and its error shrinks 4x when the step halves. The step satisfies the linearized
// dynamics (as a QP's does), so that the feet the retraction rolls out are the ones the model predicts.
TEST(Terms, RefinedModelAtAStepIsTheCostToSecondOrder) {
  Problem pb;
  Build(pb, 2);
  pb.ocp.RollOutFeet(pb.it);  // the fixture's feet, as the retraction writes them
  const OcpQpDims& dims = pb.ocp.dims();
  OcpQp qp;
  qp.Resize(dims);
  const double cost = pb.ocp.Linearize(pb.it, qp);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  OcpQpSolution d, zero;
  d.Resize(dims);
  zero.Resize(dims);
  for (auto& v : zero.x) v.setZero();
  for (auto& v : zero.u) v.setZero();
  d.x[0].setZero();
  for (int k = 0; k < kN; ++k) {
    for (int i = 0; i < d.u[Z(k)].size(); ++i) d.u[Z(k)][i] = 5.0 * u(rng);  // newtons, and metres for landings
    for (int i = 1; i <= kR; ++i) d.u[Z(k)].segment<8>(RobotInputOffset(i) + kOcpLanding) *= 0.02;
    d.x[Z(k + 1)] = qp.A[Z(k)] * d.x[Z(k)] + qp.B[Z(k)] * d.u[Z(k)];
  }
  std::array<double, kNumPenaltyFamilies> trigger{};
  OcpQp scratch = qp;
  double at_zero = 0.0;
  pb.ocp.RefineCostModel(pb.it, zero, trigger.data(), scratch, &at_zero);
  EXPECT_NEAR(at_zero, cost, 1e-12 * cost);
  auto error = [&](double t) {
    OcpQpSolution step = d;
    for (auto& v : step.x) v *= t;
    for (auto& v : step.u) v *= t;
    double model = 0.0;
    pb.ocp.RefineCostModel(pb.it, step, trigger.data(), scratch, &model);
    OcpIterate out = pb.it;
    pb.ocp.Retract(pb.it, d, t, out);
    return std::abs(model - pb.ocp.Cost(out));
  };
  const double e1 = error(0.02), e2 = error(0.01), e3 = error(0.005);
  EXPECT_GT(e1, 1e-9 * cost) << "the step should be large enough to see the model's error";
  EXPECT_NEAR(e1 / e2, 4.0, 0.6);
  EXPECT_NEAR(e2 / e3, 4.0, 0.6);
}

// FrictionModel::kInnerOctagon lies inside the cone |f_t| <= mu f_n that the plants use, and leaves out
// at most the sliver between the cone and its inscribed octagon: every force that meets all eight rows
// is inside the cone, every force with |f_t| <= mu cos(pi/8) f_n meets them, and the paper's pyramid
// admits forces outside the cone (its corners). On the ramp, so the terrain normal is tilted.
TEST(Terms, InnerOctagonLiesInsideTheFrictionCone) {
  for (const FrictionModel model : {FrictionModel::kInnerOctagon, FrictionModel::kPyramid}) {
    Problem pb;
    Build(pb, 4, 0.0, model);
    const StageTerm* friction = nullptr;
    for (const auto& t : pb.ocp.model().terms) {
      if (std::string(t->name()) == "friction_pyramid") friction = t.get();
    }
    ASSERT_NE(friction, nullptr);
    const double mu = pb.ocp.model().settings.mu;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int k = 0, foot = -1;  // the first stance foot of robot 1 at some stage
    for (; k < kN && foot < 0; ++k) {
      for (int f = 0; f < kNumFeet && foot < 0; ++f) {
        if (pb.ocp.schedule().contacts[Z(k)][0][Z(f)]) foot = f;
      }
    }
    --k;
    ASSERT_GE(foot, 0);
    pb.it.feet[Z(k)][0][Z(foot)] = Vec2(0.5, 0.3);  // on the ramp's slope
    StageWorkspace ws;
    ws.Resize(pb.ocp.model());
    struct Null final : ResidualSink {
      void LeastSquares(const Residual&) override {}
      void Inequality(PenaltyFamily, const Residual&) override {}
    } null;
    EvaluateTerms(pb.ocp.model(), pb.ocp.schedule(), pb.it, k, ws, null);
    const Vec3 n = ws.foot_terrain[Z(foot)].normal;
    ASSERT_LT(n.z(), 0.99) << "the fixture's foot should stand on the slope";
    int inside_rows = 0, outside_cone_admitted = 0, near_edge = 0;
    for (int trial = 0; trial < 4000; ++trial) {
      const Vec3 f(150 * u(rng), 150 * u(rng), 100 + 50 * u(rng));
      pb.it.u[Z(k)][0].f_W[Z(foot)] = f;
      const std::vector<Block> blocks = Record(pb.ocp, *friction, pb.it, k);
      const size_t per_foot = model == FrictionModel::kInnerOctagon ? 2 : 1;
      ASSERT_GE(blocks.size(), per_foot);
      double worst = -std::numeric_limits<double>::infinity();
      for (size_t b = 0; b < per_foot; ++b) worst = std::max(worst, blocks[b].h.maxCoeff());
      const double fn = f.dot(n), ft = (f - fn * n).norm();
      if (worst <= 0.0) {
        ++inside_rows;
        if (ft > mu * fn * (1.0 + 1e-12)) ++outside_cone_admitted;
      }
      if (model == FrictionModel::kInnerOctagon && ft <= mu * std::cos(std::numbers::pi / 8.0) * fn) {
        EXPECT_LE(worst, 1e-9 * f.norm()) << "a force inside the octagon's inscribed circle violates a face";
        ++near_edge;
      }
    }
    EXPECT_GT(inside_rows, 400);
    if (model == FrictionModel::kInnerOctagon) {
      EXPECT_EQ(outside_cone_admitted, 0) << "the inner octagon admitted forces outside the cone";
      EXPECT_GT(near_edge, 400);
    } else {
      EXPECT_GT(outside_cone_admitted, 20) << "the paper's pyramid should reach outside the cone at its corners";
    }
  }
}

// The squeeze of two hands is the equal and opposite pair along the line between the handles: it costs
// w |f|^2 per hand, and a pair that only moves the payload (equal forces) costs nothing.
TEST(Terms, InternalSqueezeIsTheEqualAndOppositePairAlongTheHandles) {
  Problem pb;
  Build(pb, 1);
  const StageTerm* squeeze = nullptr;
  for (const auto& t : pb.ocp.model().terms) {
    if (std::string(t->name()) == "internal_squeeze") squeeze = t.get();
  }
  ASSERT_NE(squeeze, nullptr);
  const double w = pb.ocp.model().settings.weights.w_squeeze;
  const auto cost = [&](const Vec3& f1, const Vec3& f2) {
    pb.it.u[0][0].f_h = f1;
    pb.it.u[0][1].f_h = f2;
    double c = 0.0;
    for (const Block& b : Record(pb.ocp, *squeeze, pb.it, 0)) c += (b.weight.array() * b.h.array().square()).sum();
    return c;
  };
  const Quat& q0 = pb.ocp.references()[0].x[0].q;
  const auto& handles = pb.ocp.model().team.payload.handles;
  const Vec3 e = (q0 * (handles[0].p_B0 - handles[1].p_B0)).normalized();
  EXPECT_NEAR(cost(120.0 * e, -120.0 * e), w * 2.0 * 120.0 * 120.0, 1e-9);
  EXPECT_NEAR(cost(Vec3(30.0, -40.0, 150.0), Vec3(30.0, -40.0, 150.0)), 0.0, 1e-12);
  // A lift with a twist (opposite vertical forces make a moment, not a squeeze) adds nothing either.
  const Vec3 lift(0.0, 0.0, 80.0), twist = 20.0 * e.unitOrthogonal();
  EXPECT_NEAR(cost(lift + twist, lift - twist), 0.0, 1e-12);
  // Squeeze on top of a lift: only the squeeze costs.
  EXPECT_NEAR(cost(lift + twist + 50.0 * e, lift - twist - 50.0 * e), w * 2.0 * 2500.0, 1e-9);
}

// The actuator rows of a stance leg are +-tau - limit with tau the leg's joint torques.
TEST(Terms, ActuatorRowsAreTheStanceLegsJointTorques) {
  Problem pb;
  Build(pb, 2);
  const OcpModel& model = pb.ocp.model();
  const StageTerm* actuator = nullptr;
  for (const auto& t : model.terms) {
    if (std::string(t->name()) == "actuator_limits") actuator = t.get();
  }
  ASSERT_NE(actuator, nullptr);
  const int k = 1;
  StageWorkspace ws;
  ws.Resize(model);
  struct Null final : ResidualSink {
    void LeastSquares(const Residual&) override {}
    void Inequality(PenaltyFamily, const Residual&) override {}
  } null;
  EvaluateTerms(model, pb.ocp.schedule(), pb.it, k, ws, null);
  const std::vector<Block> blocks = Record(pb.ocp, *actuator, pb.it, k);
  size_t b = 0;
  int legs = 0;
  for (int i = 1; i <= kR; ++i) {
    const RobotDescription& robot = model.team.robots[Z(i - 1)];
    const BodyState& x = pb.it.x[Z(k)][Z(i)];
    for (int f = 0; f < kNumFeet; ++f) {
      if (!pb.ocp.schedule().contacts[Z(k)][Z(i - 1)][Z(f)]) continue;
      Vec3 tau;
      const Vec3 r_W = ws.p_WF[Z(4 * (i - 1) + f)] - x.p;
      ASSERT_EQ(StanceLegTorques(robot, f, x.q.toRotationMatrix(), r_W, pb.it.u[Z(k)][Z(i - 1)].f_W[Z(f)], &tau),
                LegIkStatus::kOk);
      ASSERT_LT(b + 1, blocks.size());
      ASSERT_EQ(blocks[b].rows, 3);
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(blocks[b].h(j), tau(j) - robot.leg_torque_limit(j), 1e-9);
        EXPECT_NEAR(blocks[b + 1].h(j), -tau(j) - robot.leg_torque_limit(j), 1e-9);
      }
      b += 2;
      ++legs;
    }
    b += 2 + 4;  // the hand-torque box (+-) and the four arm joints in two blocks (+-)
  }
  EXPECT_EQ(b, blocks.size());
  EXPECT_GT(legs, 0);
}

// mpc.ditch_margin widens every ditch on both sides: each ditch residual grows by exactly the margin,
// with the same Jacobian (the fixture's blend is wide enough that every ditch writes at every stance).
TEST(Terms, DitchMarginShiftsEveryDitchResidualByTheMargin) {
  Problem plain, widened;
  Build(plain, 5);
  Build(widened, 5, 0.05);
  const StageTerm* a = nullptr;
  const StageTerm* b = nullptr;
  for (const auto& t : plain.ocp.model().terms) {
    if (std::string(t->name()) == "ditch_avoidance") a = t.get();
  }
  for (const auto& t : widened.ocp.model().terms) {
    if (std::string(t->name()) == "ditch_avoidance") b = t.get();
  }
  ASSERT_TRUE(a && b);
  int compared = 0;
  for (int k = 0; k <= kN; ++k) {
    const auto x = Record(plain.ocp, *a, plain.it, k);
    const auto y = Record(widened.ocp, *b, widened.it, k);
    ASSERT_EQ(x.size(), y.size()) << "stage " << k;
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(y[i].h(0) - x[i].h(0), 0.05, 1e-12);
      EXPECT_TRUE(y[i].J.isApprox(x[i].J, 0.0) || (y[i].J - x[i].J).norm() == 0.0);
      ++compared;
    }
  }
  EXPECT_GT(compared, 10);
}

// The QP's Hessian blocks are the Gauss-Newton model: sum over least-squares blocks of 2 J' W J and
// over penalized rows of S''(h) J_r' J_r, with J from finite differences, placed as Q (x x), R (u u)
// and S (u x). Its gradient blocks are 2 J' W h and S'(h) J_r'.
TEST(Terms, GaussNewtonBlocksEqualJtWJAndJtSppJFromFiniteDifferenceJacobians) {
  Problem pb;
  Build(pb, 4);
  OcpQp qp;
  qp.Resize(pb.ocp.dims());
  pb.ocp.Linearize(pb.it, qp);
  const PenaltyFamilies& pen = pb.ocp.settings().penalty;
  for (int k = 0; k <= kN; ++k) {
    const int nx = pb.ocp.dims().nx[Z(k)], nu = pb.ocp.dims().nu[0];
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nx + nu, nx + nu);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(nx + nu);
    for (const auto& term : pb.ocp.model().terms) {
      const std::vector<Block> blocks = Record(pb.ocp, *term, pb.it, k);
      if (blocks.empty()) continue;
      const std::vector<Eigen::MatrixXd> fd = FiniteDifferenceJacobians(pb.ocp, *term, pb.it, k, blocks.size());
      ASSERT_EQ(fd.size(), blocks.size());
      for (size_t b = 0; b < blocks.size(); ++b) {
        const Block& blk = blocks[b];
        if (!blk.inequality) {
          H += 2.0 * fd[b].transpose() * blk.weight.asDiagonal() * fd[b];
          g += 2.0 * fd[b].transpose() * blk.weight.cwiseProduct(blk.h);
        } else {
          for (int r = 0; r < blk.rows; ++r) {
            const PenaltyValue s = Penalty(blk.h[r], pen[blk.family]);
            H += s.d2 * fd[b].row(r).transpose() * fd[b].row(r);
            g += s.d1 * fd[b].row(r).transpose();
          }
        }
      }
    }
    auto near = [](const Eigen::MatrixXd& an, const Eigen::MatrixXd& ex, const std::string& what) {
      const double scale = std::max(1.0, ex.cwiseAbs().maxCoeff());
      EXPECT_LT((an - ex).cwiseAbs().maxCoeff(), 1e-5 * scale) << what;
    };
    const std::string at = " at stage " + std::to_string(k);
    near(qp.Q[Z(k)], H.topLeftCorner(nx, nx), "Q" + at);
    near(qp.q[Z(k)], g.head(nx), "q" + at);
    if (k < kN) {
      near(qp.R[Z(k)], H.bottomRightCorner(nu, nu), "R" + at);
      near(qp.S[Z(k)], H.bottomLeftCorner(nu, nx), "S" + at);
      near(qp.r[Z(k)], g.tail(nu), "r" + at);
    }
  }
}

// The defect map of stage k in the QP's tangent coordinates: f(x_k, u_k) (-) x_{k+1} for the bodies
// (BoxMinus on the orientation), and the landing map minus the next foot state for the feet.
Eigen::VectorXd Defect(const OcpProblem& ocp, const OcpIterate& it, int k) {
  TeamInput u(Z(kR));
  ocp.PaperInput(it, k, u);
  TeamState next(Z(kR + 1));
  DiscreteStep(ocp.team(), ocp.settings().dt, it.x[Z(k)], u, ocp.contacts()[Z(k)], next);
  Eigen::VectorXd d(ocp.dims().nx[Z(k + 1)]);
  for (int b = 0; b <= kR; ++b) {
    const BodyState& x1 = it.x[Z(k + 1)][Z(b)];
    d.segment<12>(BodyStateOffset(b)) << next[Z(b)].p - x1.p, BoxMinus(next[Z(b)].q, x1.q), next[Z(b)].v - x1.v,
        next[Z(b)].w - x1.w;
  }
  for (int i = 1; i <= kR; ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      const bool touchdown = !ocp.contacts()[Z(k)][Z(i - 1)][Z(f)] && ocp.contacts()[Z(k + 1)][Z(i - 1)][Z(f)];
      const Vec2 landed = touchdown ? it.u[Z(k)][Z(i - 1)].land_W[Z(f)] : it.feet[Z(k)][Z(i - 1)][Z(f)];
      d.segment<2>(RobotFootStateOffset(i, f)) = landed - it.feet[Z(k + 1)][Z(i - 1)][Z(f)];
    }
  }
  return d;
}

TEST(Terms, DynamicsRowsAAndBMatchCentralDifferencesAtEveryStage) {
  Problem pb;
  Build(pb, 6);
  pb.ocp.RollOutFeet(pb.it);  // foot states consistent with the landing map, as on every iterate
  OcpQp qp;
  qp.Resize(pb.ocp.dims());
  pb.ocp.Linearize(pb.it, qp);
  const double h = 1e-6;
  for (int k = 0; k < kN; ++k) {
    const int nx = pb.ocp.dims().nx[Z(k)], nu = pb.ocp.dims().nu[Z(k)];
    const Eigen::VectorXd d0 = Defect(pb.ocp, pb.it, k);
    EXPECT_LT((qp.b[Z(k)] - d0).cwiseAbs().maxCoeff(), 1e-12) << "b at stage " << k;
    for (int j = 0; j < nx + nu; ++j) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(nx), du = Eigen::VectorXd::Zero(nu);
      (j < nx ? dx[j] : du[j - nx]) = h;
      const Eigen::VectorXd fd =
          (Defect(pb.ocp, Perturbed(pb.it, k, dx, du), k) - Defect(pb.ocp, Perturbed(pb.it, k, -dx, -du), k)) / (2 * h);
      const Eigen::VectorXd an = j < nx ? Eigen::VectorXd(qp.A[Z(k)].col(j)) : Eigen::VectorXd(qp.B[Z(k)].col(j - nx));
      for (int row = 0; row < fd.size(); ++row) {
        ASSERT_NEAR(an[row], fd[row], 1e-6 * std::max(1.0, std::abs(an[row])))
            << (j < nx ? "A" : "B") << " stage " << k << " row " << row << " column " << (j < nx ? j : j - nx);
      }
    }
  }
}

}  // namespace
}  // namespace caravan
