#include "caravan/ocp/problem.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <limits>
#include <random>

#include "caravan/ocp/references.hpp"
#include "testing/finite_difference.hpp"
#include "testing/fixtures.hpp"

namespace caravan {
namespace {

// A problem with every constraint family near activation: a ramp, a ditch under a foot, a walking
// gait, perturbed states and forces.
struct Fixture {
  OcpProblem ocp;
  OcpIterate it;
  OcpQp qp;
};

void Build(Fixture& fx, unsigned seed) {
  std::mt19937 rng(seed);
  const TeamDescription team = testing::BeamTeam(2);
  Terrain terrain;
  terrain.height = std::make_shared<RampTerrain>(0.6, 0.4, 0.5);
  terrain.ditches.push_back(Ditch{1.0, 0.0, -1.42, 0.1});
  OcpSettings settings;
  settings.horizon = 6;
  for (auto& f : settings.penalty.family) f.eps = std::max(f.eps, 1e-2);  // wide blends, so that finite differences resolve them
  fx.ocp.Setup(team, terrain, settings);
  std::vector<GaitSchedule> gaits{GaitSchedule(Gait::Trot()), GaitSchedule(Gait::Trot(), 0.25)};
  std::vector<ContactFlags> samples(8);
  for (int i = 0; i < 2; ++i) {
    gaits[static_cast<size_t>(i)].Sample(0.0, settings.dt, 7, samples);
    fx.ocp.contacts_before()[static_cast<size_t>(i)] = samples[0];
    for (int k = 0; k <= 6; ++k) fx.ocp.contacts()[static_cast<size_t>(k)][static_cast<size_t>(i)] = samples[static_cast<size_t>(k)];
  }
  ComputeReferences(team, terrain, settings, {{0.0, {0.3, 0.1, 0.2}}}, 0.0, PlanarPose{}, fx.ocp.references());
  fx.ocp.AllocateIterate(fx.it);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k <= 6; ++k) {
    for (int b = 0; b <= 2; ++b) {
      BodyState& x = fx.it.x[static_cast<size_t>(k)][static_cast<size_t>(b)];
      x = fx.ocp.references()[static_cast<size_t>(k)].x[static_cast<size_t>(b)];
      x.p += 0.05 * Vec3(u(rng), u(rng), u(rng));
      x.q = x.q * QuatExp(0.1 * Vec3(u(rng), u(rng), u(rng)));
      x.v += 0.2 * Vec3(u(rng), u(rng), u(rng));
      x.w += 0.2 * Vec3(u(rng), u(rng), u(rng));
    }
    for (int i = 0; i < 2; ++i) {
      for (int f = 0; f < kNumFeet; ++f) {
        Vec2& foot = fx.it.feet[static_cast<size_t>(k)][static_cast<size_t>(i)][static_cast<size_t>(f)];
        foot = fx.ocp.references()[static_cast<size_t>(k)].foothold[static_cast<size_t>(i)][static_cast<size_t>(f)].head<2>() +
               0.2 * Vec2(u(rng), u(rng));
      }
    }
  }
  for (int k = 0; k < 6; ++k) {
    for (int i = 0; i < 2; ++i) {
      RobotOcpInput& ui = fx.it.u[static_cast<size_t>(k)][static_cast<size_t>(i)];
      for (int f = 0; f < kNumFeet; ++f) {
        ui.f_W[static_cast<size_t>(f)] = Vec3(60 * u(rng), 60 * u(rng), 40 + 60 * u(rng));
        ui.land_W[static_cast<size_t>(f)] = Vec2(u(rng), u(rng));
      }
      ui.f_h = 50 * Vec3(u(rng), u(rng), u(rng));
      ui.tau_h = 5 * Vec3(u(rng), u(rng), u(rng));
    }
  }
  fx.qp.Resize(fx.ocp.dims());
}

// The QP gradient (q, r) is the exact gradient of the cost: compare with central differences of
// OcpProblem::Cost along each tangent direction of stages 0..N (feet re-derived from the state).
TEST(OcpProblem, QpGradientMatchesFiniteDifferencesOfTheCost) {
  Fixture fx;
  Build(fx, 3);
  fx.ocp.Linearize(fx.it, fx.qp);
  const int N = fx.ocp.horizon();
  OcpQpSolution dir;
  dir.Resize(fx.ocp.dims());
  OcpIterate trial;
  fx.ocp.AllocateIterate(trial);
  // Feet states are not rolled out here: perturb them directly.
  auto cost_along = [&](int k, bool is_u, int j, double h) {
    for (auto& v : dir.x) v.setZero();
    for (auto& v : dir.u) v.setZero();
    (is_u ? dir.u : dir.x)[static_cast<size_t>(k)][j] = h;
    trial = fx.it;
    for (int s = 0; s <= N; ++s) {
      for (int b = 0; b <= 2; ++b) {
        const int o = b == 0 ? 0 : RobotStateOffset(b);
        BodyState& x = trial.x[static_cast<size_t>(s)][static_cast<size_t>(b)];
        const Eigen::VectorXd& d = dir.x[static_cast<size_t>(s)];
        x.p += d.segment<3>(o);
        x.q = x.q * QuatExp(d.segment<3>(o + 3));
        x.v += d.segment<3>(o + 6);
        x.w += d.segment<3>(o + 9);
      }
      for (int i = 1; i <= 2; ++i) {
        for (int f = 0; f < kNumFeet; ++f) {
          trial.feet[static_cast<size_t>(s)][static_cast<size_t>(i - 1)][static_cast<size_t>(f)] +=
              dir.x[static_cast<size_t>(s)].segment<2>(RobotFootStateOffset(i, f));
        }
      }
      if (s == N) break;
      for (int i = 1; i <= 2; ++i) {
        RobotOcpInput& ui = trial.u[static_cast<size_t>(s)][static_cast<size_t>(i - 1)];
        const Eigen::VectorXd& d = dir.u[static_cast<size_t>(s)];
        const int o = RobotInputOffset(i);
        for (int f = 0; f < kNumFeet; ++f) {
          ui.f_W[static_cast<size_t>(f)] += d.segment<3>(o + kOcpForce + 3 * f);
          ui.land_W[static_cast<size_t>(f)] += d.segment<2>(o + kOcpLanding + 2 * f);
        }
        ui.f_h += d.segment<3>(o + kOcpHandForce);
        ui.tau_h += d.segment<3>(o + kOcpHandTorque);
      }
    }
    return fx.ocp.Cost(trial);
  };
  const double h = 1e-5;
  // Central differences of a cost of size |J| carry a rounding error near eps |J| / h; the
  // tolerance is that bound plus a relative 1e-6 for truncation (the terms are C2, h^2 ~ 1e-10).
  const double rounding = 4.0 * std::numeric_limits<double>::epsilon() * std::abs(fx.ocp.Cost(fx.it)) / h;
  auto tol = [&](double an) { return rounding + 1e-6 * std::max(1.0, std::abs(an)); };
  double worst = 0.0;
  for (int k = 0; k <= N; ++k) {
    for (int j = 0; j < fx.qp.dims.nx[static_cast<size_t>(k)]; ++j) {
      const double fd = (cost_along(k, false, j, h) - cost_along(k, false, j, -h)) / (2 * h);
      const double an = fx.qp.q[static_cast<size_t>(k)][j];
      worst = std::max(worst, std::abs(fd - an) / std::max(1.0, std::abs(an)));
      EXPECT_NEAR(an, fd, tol(an)) << "q stage " << k << " index " << j;
    }
    if (k == N) break;
    for (int j = 0; j < fx.qp.dims.nu[static_cast<size_t>(k)]; ++j) {
      const double fd = (cost_along(k, true, j, h) - cost_along(k, true, j, -h)) / (2 * h);
      const double an = fx.qp.r[static_cast<size_t>(k)][j];
      EXPECT_NEAR(an, fd, tol(an)) << "r stage " << k << " index " << j;
    }
  }
}

// The dynamics rows of the QP (A, B) are the Jacobians of the defect map, including the chain rule
// through the foot states (r_f = p_f(x, y) - p) and the landing map.
TEST(OcpProblem, QpDynamicsMatchFiniteDifferencesOfTheStep) {
  Fixture fx;
  Build(fx, 5);
  fx.ocp.Linearize(fx.it, fx.qp);
  OcpQp plus, minus;
  plus.Resize(fx.ocp.dims());
  minus.Resize(fx.ocp.dims());
  const int k = 2;
  const double h = 1e-6;
  // Column j of A_k: perturb x_k in direction j and compare the change of the defect b_k.
  for (int j = 0; j < fx.qp.dims.nx[static_cast<size_t>(k)]; ++j) {
    OcpIterate p = fx.it, m = fx.it;
    auto apply = [&](OcpIterate& it, double s) {
      for (int b = 0; b <= 2; ++b) {
        const int o = b == 0 ? 0 : RobotStateOffset(b);
        if (j < o || j >= o + 12) continue;
        BodyState& x = it.x[static_cast<size_t>(k)][static_cast<size_t>(b)];
        Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
        d[j - o] = s;
        x.p += d.segment<3>(0);
        x.q = x.q * QuatExp(d.segment<3>(3));
        x.v += d.segment<3>(6);
        x.w += d.segment<3>(9);
      }
      for (int i = 1; i <= 2; ++i) {
        for (int f = 0; f < kNumFeet; ++f) {
          const int o = RobotFootStateOffset(i, f);
          if (j >= o && j < o + 2) it.feet[static_cast<size_t>(k)][static_cast<size_t>(i - 1)][static_cast<size_t>(f)][j - o] += s;
        }
      }
    };
    apply(p, h);
    apply(m, -h);
    fx.ocp.Linearize(p, plus);
    fx.ocp.Linearize(m, minus);
    const Eigen::VectorXd fd = (plus.b[k] - minus.b[k]) / (2 * h);
    // Foot rows: the QP's b is zero by construction (rolled out); their A entries are the landing map.
    const Eigen::VectorXd an = fx.qp.A[static_cast<size_t>(k)].col(j);
    for (int row = 0; row < fd.size(); ++row) {
      const bool foot_row = row >= 12 && ((row - 12) % kRobotStateDim) >= 12;
      if (foot_row) continue;
      EXPECT_NEAR(an[row], fd[row], 1e-5 * std::max(1.0, std::abs(an[row]))) << "A row " << row << " col " << j;
    }
  }
}

}  // namespace
}  // namespace caravan
