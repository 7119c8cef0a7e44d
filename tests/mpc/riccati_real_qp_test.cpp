// The Riccati back-end's decoupled-input elimination on the QPs the controller really builds: a
// trotting team whose swing feet (forces and landing inputs) change from stage to stage and from
// step to step. The elimination must find exactly the inputs the contact schedule leaves decoupled
// and give the solution of the all-coupled recursion and of the sparse KKT reference.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <string>

#include "caravan/model/dynamics.hpp"
#include "caravan/mpc/mpc.hpp"
#include "caravan/qp/riccati.hpp"
#include "caravan/qp/sparse_kkt.hpp"
#include "testing/fixtures.hpp"

namespace caravan {
namespace {

using Feet = std::vector<std::array<Vec3, kNumFeet>>;

struct Diff {
  double x = 0.0;   // |dx|_inf / max(1, |x|_inf)
  double bu = 0.0;  // what the inputs do to the dynamics, B_k u_k, relative
  double u = 0.0;
};

// As in mpc_test's RiccatiAndSparseKktAgreeOnQpsFromSqpIterations: the individual foot forces of a
// robot have a null space (internal forces) whose only curvature is W_f = 1e-8, so u itself is
// compared at 1e-5 and the states and B u at 1e-8.
Diff Compare(const OcpQp& qp, const OcpQpSolution& a, const OcpQpSolution& b) {
  double xs = 1.0, bus = 1.0, us = 1.0;
  Diff d;
  for (size_t k = 0; k < a.x.size(); ++k) {
    xs = std::max(xs, b.x[k].lpNorm<Eigen::Infinity>());
    d.x = std::max(d.x, (a.x[k] - b.x[k]).lpNorm<Eigen::Infinity>());
  }
  for (size_t k = 0; k < a.u.size(); ++k) {
    const Eigen::VectorXd bua = qp.B[k] * a.u[k], bub = qp.B[k] * b.u[k];
    bus = std::max(bus, bub.lpNorm<Eigen::Infinity>());
    d.bu = std::max(d.bu, (bua - bub).lpNorm<Eigen::Infinity>());
    us = std::max(us, b.u[k].lpNorm<Eigen::Infinity>());
    d.u = std::max(d.u, (a.u[k] - b.u[k]).lpNorm<Eigen::Infinity>());
  }
  d.x /= xs;
  d.bu /= bus;
  d.u /= us;
  return d;
}

// The inputs of the controller's QP that the contact schedule leaves decoupled (their B column, S row
// and R off-diagonals exactly zero, R_jj > 0), from the plan's contact flags s_{k,f} alone: a foot in
// swing at stage k contributes its 3 forces (they act on nothing), and every landing input (2 per
// foot) except that of a touchdown at k + 1 (which sets the foot state) acts on nothing either; the
// stance forces and the hand wrench act on the bodies.
int DecoupledInputsOfTheSchedule(const MpcPlan& plan) {
  int n = 0;
  for (size_t k = 0; k + 1 < plan.contacts.size(); ++k) {
    for (size_t i = 0; i < plan.contacts[k].size(); ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        const bool stance = plan.contacts[k][i][static_cast<size_t>(f)];
        const bool touchdown = !stance && plan.contacts[k + 1][i][static_cast<size_t>(f)];
        if (!stance) n += 3;
        if (!touchdown) n += 2;
      }
    }
  }
  return n;
}

TEST(RiccatiRealQp, EliminationOnTrottingTeamQpsMatchesTheAllCoupledRecursionAndSparseKkt) {
  const int robots = 2;
  const TeamDescription team = testing::BeamTeam(robots);
  // A 0.4 s trot (12 stages of 1/30 s) under the 15-stage horizon, so that the number of swing
  // stages in the horizon changes from step to step; its phases put every liftoff and touchdown
  // 0.4 or 0.6 of a stage away from the grid. (Trot()'s 0.5 s is the horizon's length, which holds
  // that number constant, and puts the events on the grid, where whether a sample falls before or
  // after an event is decided by rounding: builds with and without fused multiply-adds get
  // different schedules there.)
  std::vector<GaitSchedule> gaits;
  for (int i = 0; i < robots; ++i) gaits.emplace_back(Gait::Trot(0.4, 0.6), 0.05 + 0.5 * i);
  TeamState x;
  Feet feet;
  testing::StandingMeasurement(team, 0.0, 0.0, x, feet);
  Mpc mpc(team, Terrain{}, gaits, {{0.0, {0.3, 0.0, 0.1}}});
  RiccatiSettings all_coupled;
  all_coupled.eliminate_decoupled_inputs = false;
  RiccatiSolver riccati, reference(all_coupled);
  SparseKktSolver kkt;
  std::set<int> counts;
  for (int step = 0; step < 14; ++step) {
    SCOPED_TRACE(step);
    const MpcPlan& plan = mpc.Step(step / 30.0, x, feet);
    const OcpQp& qp = mpc.last_qp();
    if (step == 0) {
      riccati.Setup(qp.dims);
      reference.Setup(qp.dims);
      kkt.Setup(qp.dims);
    }
    // The pattern of this QP's own nonzeros (and in odd steps none): zero columns inside or outside it.
    if (step % 2 == 0) {
      ASSERT_TRUE(riccati.SetSparsity(qp));
    } else {
      riccati.ClearSparsity();
    }
    OcpQpSolution a, ref, b;
    ASSERT_TRUE(Succeeded(riccati.Solve(qp, a)));
    ASSERT_TRUE(Succeeded(reference.Solve(qp, ref)));
    ASSERT_TRUE(Succeeded(kkt.Solve(qp, b)));
    const int decoupled_here = riccati.last_decoupled_inputs();
    EXPECT_EQ(decoupled_here, DecoupledInputsOfTheSchedule(plan));
    counts.insert(decoupled_here);
    for (const auto& [name, other] : {std::pair{"all coupled", &ref}, std::pair{"sparse KKT", &b}}) {
      SCOPED_TRACE(name);
      const Diff d = Compare(qp, a, *other);
      EXPECT_LT(d.x, 1e-8);
      EXPECT_LT(d.bu, 1e-8);
      EXPECT_LT(d.u, 1e-5);
      const double fa = QpObjective(qp, a), fb = QpObjective(qp, *other);
      EXPECT_LT(std::abs(fa - fb), 1e-10 * std::max(1.0, std::abs(fb)));
    }
    if (step == 7) {
      // The same QP through the files `caravan run --export-qp` writes (what the benchmark and
      // the HPIPM anchor read): the import gives the same decoupled set and the same solution.
      const std::filesystem::path dir =
          std::filesystem::temp_directory_path() / ("caravan_real_qp_" + std::to_string(::getpid()));
      std::filesystem::create_directories(dir);
      const std::string prefix = (dir / "qp").string();
      ASSERT_EQ(ExportQpMatrixMarket(qp, prefix), "");
      OcpQp imported;
      ASSERT_EQ(ImportQpMatrixMarket(prefix, imported), "");
      std::filesystem::remove_all(dir);
      OcpQpSolution c, d;
      ASSERT_TRUE(Succeeded(riccati.Solve(imported, c)));
      EXPECT_EQ(riccati.last_decoupled_inputs(), decoupled_here);
      ASSERT_TRUE(Succeeded(kkt.Solve(imported, d)));
      const Diff from_kkt = Compare(imported, c, d), from_memory = Compare(qp, c, a);
      EXPECT_LT(from_kkt.x, 1e-8);
      EXPECT_LT(from_kkt.bu, 1e-8);
      EXPECT_LT(from_memory.x, 1e-12);
      EXPECT_LT(from_memory.bu, 1e-12);
    }
    const KktResidual res = ComputeKktResidual(qp, a);
    EXPECT_LT(res.stationarity, 1e-9);
    EXPECT_LT(res.equality, 1e-12);
    TeamState xn(x.size());
    DiscreteStep(team, plan.dt, x, plan.u[0], plan.contacts[0], xn);
    x = xn;
    for (size_t i = 0; i < feet.size(); ++i) feet[i] = plan.feet_W[1][i];
  }
  EXPECT_GT(counts.size(), 1u);  // the schedule, and with it the decoupled set, changed
}

}  // namespace
}  // namespace caravan
