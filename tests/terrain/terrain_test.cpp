#include "caravan/terrain/terrain.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <memory>
#include <new>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

constexpr double kStep = 1e-6;  // central-difference step [m]

/// Forwards Height() and counts calls of both entry points, to prove what a computation uses.
class CountingHeightMap final : public HeightMap {
 public:
  explicit CountingHeightMap(const HeightMap& map) : map_(map) {}
  double Height(double x, double y) const override {
    ++height_calls;
    return map_.Height(x, y);
  }
  void Evaluate(double x, double y, TerrainPoint& out) const override {
    ++evaluate_calls;
    map_.Evaluate(x, y, out);
  }
  std::string Kind() const override { return map_.Kind(); }
  mutable int height_calls = 0, evaluate_calls = 0;

 private:
  const HeightMap& map_;
};

/// Central differences of Height() only.
Vec2 FdGradient(const HeightMap& map, double x, double y) {
  return Vec2((map.Height(x + kStep, y) - map.Height(x - kStep, y)) / (2.0 * kStep),
              (map.Height(x, y + kStep) - map.Height(x, y - kStep)) / (2.0 * kStep));
}

/// Central differences of a vector field of (x, y).
Mat32 FdJacobian(const std::function<Vec3(double, double)>& f, double x, double y) {
  Mat32 jacobian;
  jacobian.col(0) = (f(x + kStep, y) - f(x - kStep, y)) / (2.0 * kStep);
  jacobian.col(1) = (f(x, y + kStep) - f(x, y - kStep)) / (2.0 * kStep);
  return jacobian;
}

std::shared_ptr<HeightFieldTerrain> RandomHeightField(std::mt19937& rng) {
  std::uniform_real_distribution<double> height(-0.3, 0.3);
  const int nx = 7, ny = 5;
  std::vector<double> heights(nx * ny);
  for (double& h : heights) h = height(rng);
  return std::make_shared<HeightFieldTerrain>(Vec2(-0.8, -0.6), 0.25, nx, ny, heights);
}

/// One map of every kind.
std::vector<std::shared_ptr<const HeightMap>> AllKinds(std::mt19937& rng) {
  return {std::make_shared<FlatTerrain>(0.3), std::make_shared<RampTerrain>(1.6, 0.8, 0.4, -0.1),
          RandomHeightField(rng)};
}

/// Random points covering each map's interesting part (and, for the height field, its outside).
/// Points within 1e-4 of a height-field grid line are skipped: there z is only C1, so the FD of
/// the normal's derivative would straddle a jump in the second derivative.
std::vector<Vec2> RandomPoints(const HeightMap& map, std::mt19937& rng, int count = 200) {
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  const auto* field = dynamic_cast<const HeightFieldTerrain*>(&map);
  std::vector<Vec2> points;
  while (static_cast<int>(points.size()) < count) {
    const Vec2 p(coordinate(rng), coordinate(rng));
    if (field != nullptr) {
      const Vec2 u = (p - field->origin()) / field->spacing();
      if (std::abs(u.x() - std::round(u.x())) < 1e-4 / field->spacing() ||
          std::abs(u.y() - std::round(u.y())) < 1e-4 / field->spacing()) {
        continue;
      }
    }
    points.push_back(p);
  }
  return points;
}

TerrainPoint Evaluated(const HeightMap& map, double x, double y) {
  TerrainPoint point;
  map.Evaluate(x, y, point);
  return point;
}

TEST(Terrain, FiniteDifferencesUseOnlyHeight) {
  std::mt19937 rng(1);
  for (const auto& map : AllKinds(rng)) {
    const CountingHeightMap counting(*map);
    FdGradient(counting, 0.3, -0.2);
    EXPECT_EQ(counting.height_calls, 4) << map->Kind();
    EXPECT_EQ(counting.evaluate_calls, 0) << map->Kind();
  }
}

TEST(Terrain, GradientMatchesFiniteDifferencesOfHeight) {
  std::mt19937 rng(2);
  for (const auto& map : AllKinds(rng)) {
    double max_error = 0.0;
    for (const Vec2& p : RandomPoints(*map, rng)) {
      const TerrainPoint point = Evaluated(*map, p.x(), p.y());
      EXPECT_NEAR(point.z, map->Height(p.x(), p.y()), 1e-12) << map->Kind();
      const double error = (point.dz - FdGradient(*map, p.x(), p.y())).norm();
      EXPECT_LT(error, 1e-7) << map->Kind() << " at " << p.transpose();
      max_error = std::max(max_error, error);
    }
    // Analytic and numerical gradients are different computations (they agree only to rounding).
    if (map->Kind() != "flat") {
      EXPECT_GT(max_error, 0.0) << map->Kind();
    }
  }
}

TEST(Terrain, NormalAndTangentsMatchGeometryOfFiniteDifferenceGradient) {
  std::mt19937 rng(3);
  for (const auto& map : AllKinds(rng)) {
    for (const Vec2& p : RandomPoints(*map, rng)) {
      const Vec2 g = FdGradient(*map, p.x(), p.y());
      // The tangents follow the surface along x and y; the normal is their cross product.
      const Vec3 t_xz = Vec3(1.0, 0.0, g.x()).normalized();
      const Vec3 t_yz = Vec3(0.0, 1.0, g.y()).normalized();
      const Vec3 normal = t_xz.cross(t_yz).normalized();
      const TerrainPoint point = Evaluated(*map, p.x(), p.y());
      EXPECT_LT((point.normal - normal).norm(), 1e-7) << map->Kind() << " at " << p.transpose();
      EXPECT_LT((point.t_xz - t_xz).norm(), 1e-7) << map->Kind() << " at " << p.transpose();
      EXPECT_LT((point.t_yz - t_yz).norm(), 1e-7) << map->Kind() << " at " << p.transpose();
    }
  }
}

TEST(Terrain, NormalAndTangentDerivativesMatchFiniteDifferences) {
  std::mt19937 rng(4);
  for (const auto& map : AllKinds(rng)) {
    const auto normal = [&](double x, double y) { return Evaluated(*map, x, y).normal; };
    const auto t_xz = [&](double x, double y) { return Evaluated(*map, x, y).t_xz; };
    const auto t_yz = [&](double x, double y) { return Evaluated(*map, x, y).t_yz; };
    for (const Vec2& p : RandomPoints(*map, rng)) {
      const TerrainPoint point = Evaluated(*map, p.x(), p.y());
      const double x = p.x(), y = p.y();
      EXPECT_LT((point.dnormal - FdJacobian(normal, x, y)).norm(), 1e-6) << map->Kind() << " " << x;
      EXPECT_LT((point.dt_xz - FdJacobian(t_xz, x, y)).norm(), 1e-6) << map->Kind() << " " << x;
      EXPECT_LT((point.dt_yz - FdJacobian(t_yz, x, y)).norm(), 1e-6) << map->Kind() << " " << x;
    }
  }
}

TEST(Terrain, NormalIsUnitAndOrthogonalToBothTangents) {
  std::mt19937 rng(5);
  for (const auto& map : AllKinds(rng)) {
    for (const Vec2& p : RandomPoints(*map, rng)) {
      const TerrainPoint point = Evaluated(*map, p.x(), p.y());
      EXPECT_NEAR(point.normal.norm(), 1.0, 1e-12) << map->Kind();
      EXPECT_NEAR(point.t_xz.norm(), 1.0, 1e-12) << map->Kind();
      EXPECT_NEAR(point.t_yz.norm(), 1.0, 1e-12) << map->Kind();
      EXPECT_NEAR(point.normal.dot(point.t_xz), 0.0, 1e-12) << map->Kind();
      EXPECT_NEAR(point.normal.dot(point.t_yz), 0.0, 1e-12) << map->Kind();
      EXPECT_GT(point.normal.z(), 0.0) << map->Kind();
    }
  }
}

TEST(RampTerrain, SlopeAtCenterEqualsKappa) {
  for (const double kappa : {0.8, 0.2, 2.5, -0.6}) {
    const RampTerrain ramp(1.6, kappa, 1.3, 0.2);
    const TerrainPoint point = Evaluated(ramp, 1.3, 0.7);
    EXPECT_NEAR(point.dz.x(), kappa, 1e-12);
    EXPECT_NEAR(point.dz.y(), 0.0, 1e-15);
    EXPECT_NEAR(point.z, 0.2 + 0.8, 1e-12);
  }
}

TEST(RampTerrain, HeightTendsToBaseAndBasePlusH) {
  const RampTerrain ramp(1.6, 0.8, 1.0, -0.25);
  EXPECT_NEAR(ramp.Height(-60.0, 0.0), -0.25, 1e-12);
  EXPECT_NEAR(ramp.Height(60.0, 0.0), -0.25 + 1.6, 1e-12);
  // Monotone in between, and bounded by the limits.
  double previous = ramp.Height(-10.0, 0.0);
  for (double x = -9.9; x < 10.0; x += 0.1) {
    const double z = ramp.Height(x, 0.0);
    EXPECT_GT(z, previous);
    EXPECT_GE(z, -0.25);
    EXPECT_LE(z, -0.25 + 1.6);
    previous = z;
  }
}

TEST(RampTerrain, StaysFiniteForHugeX) {
  const RampTerrain ramp(1.6, 0.8, 0.0);
  const double huge = std::numeric_limits<double>::max();
  for (const double x : {-huge, -1e300, -1e10, -1e3, 1e3, 1e10, 1e300, huge}) {
    const TerrainPoint point = Evaluated(ramp, x, 0.0);
    EXPECT_TRUE(std::isfinite(ramp.Height(x, 0.0))) << x;
    EXPECT_NEAR(point.z, x < 0.0 ? 0.0 : 1.6, 1e-12) << x;
    EXPECT_TRUE(point.normal.allFinite() && point.dnormal.allFinite()) << x;
    EXPECT_TRUE(point.t_xz.allFinite() && point.dt_xz.allFinite()) << x;
    EXPECT_EQ(point.normal, Vec3::UnitZ()) << x;
  }
}

TEST(HeightFieldTerrain, ReproducesGridValuesAtNodes) {
  std::mt19937 rng(6);
  const auto field = RandomHeightField(rng);
  for (int iy = 0; iy < field->ny(); ++iy) {
    for (int ix = 0; ix < field->nx(); ++ix) {
      const Vec2 p = field->origin() + field->spacing() * Vec2(ix, iy);
      const double expected = field->heights()[iy * field->nx() + ix];
      EXPECT_NEAR(field->Height(p.x(), p.y()), expected, 1e-12) << ix << ", " << iy;
      EXPECT_NEAR(Evaluated(*field, p.x(), p.y()).z, expected, 1e-12) << ix << ", " << iy;
    }
  }
}

TEST(HeightFieldTerrain, GradientIsContinuousAcrossCellBorders) {
  std::mt19937 rng(7);
  const auto field = RandomHeightField(rng);
  std::uniform_real_distribution<double> along(-1.5, 1.5);
  constexpr double kGap = 1e-9;
  // Every grid line, including the grid's border (beyond which the border value is held).
  for (int i = 0; i < field->nx(); ++i) {
    const double x = field->origin().x() + i * field->spacing();
    for (int k = 0; k < 20; ++k) {
      const double y = along(rng);
      const TerrainPoint left = Evaluated(*field, x - kGap, y);
      const TerrainPoint right = Evaluated(*field, x + kGap, y);
      EXPECT_NEAR(left.z, right.z, 1e-7) << "x line " << i;
      EXPECT_LT((left.dz - right.dz).norm(), 1e-6) << "x line " << i << " y " << y;
    }
  }
  for (int j = 0; j < field->ny(); ++j) {
    const double y = field->origin().y() + j * field->spacing();
    for (int k = 0; k < 20; ++k) {
      const double x = along(rng);
      const TerrainPoint below = Evaluated(*field, x, y - kGap);
      const TerrainPoint above = Evaluated(*field, x, y + kGap);
      EXPECT_NEAR(below.z, above.z, 1e-7) << "y line " << j;
      EXPECT_LT((below.dz - above.dz).norm(), 1e-6) << "y line " << j << " x " << x;
    }
  }
}

TEST(HeightFieldTerrain, HoldsBorderValueOutsideGrid) {
  std::mt19937 rng(8);
  const auto field = RandomHeightField(rng);
  const Vec2 last = field->origin() + field->spacing() * Vec2(field->nx() - 1, field->ny() - 1);
  const double x_mid = field->origin().x() + 0.37;
  EXPECT_NEAR(field->Height(last.x() + 5.0, last.y() + 9.0), field->heights().back(), 1e-12);
  EXPECT_NEAR(field->Height(-1e300, -1e300), field->heights().front(), 1e-12);
  EXPECT_NEAR(field->Height(x_mid, last.y() + 3.0), field->Height(x_mid, last.y()), 1e-12);
  const TerrainPoint outside = Evaluated(*field, x_mid, field->origin().y() - 2.0);
  EXPECT_EQ(outside.dz.y(), 0.0);
  EXPECT_NEAR(outside.dz.x(), Evaluated(*field, x_mid, field->origin().y()).dz.x(), 1e-12);
}

TEST(Terrain, EvaluateDoesNotAllocate) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  std::mt19937 rng(9);
  const auto maps = AllKinds(rng);
  TerrainPoint point;
  double sum = 0.0;
  const caravan::testing::AllocationCounter counter;
  for (const auto& map : maps) {
    for (double x = -2.0; x < 2.0; x += 0.05) {
      map->Evaluate(x, 0.3 * x, point);
      sum += point.z + map->Height(x, -x);
    }
  }
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(std::isfinite(sum));
}

/// Distance from p to the line a x + b y + c = 0 by brute force over sampled points of the line,
/// refined around the nearest sample.
double BruteForceLineDistance(const Ditch& ditch, const Vec2& p) {
  const Vec2 normal(ditch.a, ditch.b);
  const Vec2 on_line = -ditch.c / normal.squaredNorm() * normal;
  const Vec2 direction = Vec2(-ditch.b, ditch.a).normalized();
  double best_s = 0.0, best = std::numeric_limits<double>::infinity();
  const auto scan = [&](double from, double step, int count) {
    for (int k = 0; k < count; ++k) {
      const double s = from + k * step;
      const double distance = (on_line + s * direction - p).norm();
      if (distance < best) best = distance, best_s = s;
    }
  };
  scan(-8.0, 1e-3, 16001);
  scan(best_s - 2e-3, 1e-7, 40001);
  return best;
}

std::vector<Ditch> RandomDitches(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi), scale(0.5, 3.0), offset(-1.0, 1.0),
      width(0.05, 0.4);
  std::vector<Ditch> ditches = {{1.0, 0.0, -0.4, 0.32}, {0.0, -2.0, 0.5, 0.1}};  // axis-aligned
  for (int k = 0; k < 6; ++k) {
    const double theta = angle(rng), r = scale(rng);
    ditches.push_back({r * std::cos(theta), r * std::sin(theta), offset(rng), width(rng)});
  }
  return ditches;
}

TEST(Ditch, ConstraintMatchesBruteForceDistanceToCenterLine) {
  std::mt19937 rng(10);
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  for (const Ditch& ditch : RandomDitches(rng)) {
    ditch.Validate();
    int inside = 0;
    const Vec2 normal = Vec2(ditch.a, ditch.b).normalized(), direction(-normal.y(), normal.x());
    const Vec2 on_line = -ditch.c / std::hypot(ditch.a, ditch.b) * normal;
    for (int k = 0; k < 40; ++k) {
      // Mostly within 1.5 widths of the centre line, so that both signs occur; some far away.
      const double along = coordinate(rng);
      const double across = (k % 4 == 0 ? 1.0 : 0.75 * ditch.width) * coordinate(rng);
      const Vec2 p = on_line + along * direction + across * normal;
      const double expected = 0.5 * ditch.width - BruteForceLineDistance(ditch, p);
      EXPECT_NEAR(ditch.Constraint(p.x(), p.y()), expected, 1e-6)
          << ditch.a << " " << ditch.b << " " << ditch.c << " at " << p.transpose();
      EXPECT_EQ(ditch.Contains(p.x(), p.y()), expected > 0.0);
      inside += expected > 0.0;
    }
    EXPECT_GT(inside, 0);
    EXPECT_LT(inside, 40);
  }
  // The paper's y-aligned ditch (after (11)): d/2 - |x - x_j|.
  const Ditch aligned{1.0, 0.0, -0.7, 0.3};
  EXPECT_NEAR(aligned.Constraint(0.9, 5.0), 0.15 - 0.2, 1e-15);
}

TEST(Ditch, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  for (const Ditch& ditch : RandomDitches(rng)) {
    for (int k = 0; k < 40; ++k) {
      const Vec2 p(coordinate(rng), coordinate(rng));
      if (std::abs(ditch.a * p.x() + ditch.b * p.y() + ditch.c) < 1e-3) continue;  // the kink
      const Vec2 fd((ditch.Constraint(p.x() + kStep, p.y()) - ditch.Constraint(p.x() - kStep, p.y())),
                    (ditch.Constraint(p.x(), p.y() + kStep) - ditch.Constraint(p.x(), p.y() - kStep)));
      EXPECT_LT((ditch.ConstraintGradient(p.x(), p.y()) - fd / (2.0 * kStep)).norm(), 1e-8);
    }
  }
}

/// The unit square [0, 1]^2 (any z), with deliberately non-unit face normals.
ConvexRegion UnitSquare() {
  return ConvexRegion{{{Vec3(-2.0, 0.0, 0.0), 0.0},
                       {Vec3(3.0, 0.0, 0.0), -3.0},
                       {Vec3(0.0, -0.5, 0.0), 0.0},
                       {Vec3(0.0, 1.0, 0.0), -1.0}}};
}

TEST(ConvexRegion, UnitSquareContainsInsideAndExcludesOutside) {
  const ConvexRegion square = UnitSquare();
  square.Validate();
  EXPECT_NEAR(square.SignedDistance(Vec3(0.5, 0.5, 2.0)), -0.5, 1e-15);
  EXPECT_NEAR(square.SignedDistance(Vec3(0.9, 0.3, 0.0)), -0.1, 1e-15);
  EXPECT_NEAR(square.SignedDistance(Vec3(1.4, 0.5, 0.0)), 0.4, 1e-15);
  EXPECT_NEAR(square.SignedDistance(Vec3(0.5, -0.25, 0.0)), 0.25, 1e-15);
  EXPECT_TRUE(square.Contains(Vec3(0.5, 0.5, -3.0)));
  EXPECT_TRUE(square.Contains(Vec3(1.0, 1.0, 0.0)));
  EXPECT_FALSE(square.Contains(Vec3(1.01, 0.5, 0.0)));
  EXPECT_FALSE(square.Contains(Vec3(0.5, -0.01, 0.0)));
  EXPECT_FALSE(square.Contains(Vec3(-0.5, 2.0, 0.0)));
  EXPECT_EQ(ConvexRegion{}.SignedDistance(Vec3::Zero()), -std::numeric_limits<double>::infinity());
}

TEST(ConvexRegion, GradientMatchesFiniteDifferences) {
  const ConvexRegion square = UnitSquare();
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> coordinate(-1.0, 2.0);
  int checked = 0;
  while (checked < 200) {
    const Vec3 p(coordinate(rng), coordinate(rng), coordinate(rng));
    // Skip points where two faces are (nearly) tied: the max is not differentiable there.
    std::vector<double> d = {-p.x(), p.x() - 1.0, -p.y(), p.y() - 1.0};
    std::sort(d.begin(), d.end());
    if (d[3] - d[2] < 1e-3) continue;
    Vec3 fd;
    for (int i = 0; i < 3; ++i) {
      const Vec3 e = kStep * Vec3::Unit(i);
      fd[i] = (square.SignedDistance(p + e) - square.SignedDistance(p - e)) / (2.0 * kStep);
    }
    EXPECT_LT((square.SignedDistanceGradient(p) - fd).norm(), 1e-8) << p.transpose();
    ++checked;
  }
}

TEST(Terrain, HelpersFindDitchesAndRegions) {
  Terrain terrain;
  EXPECT_FALSE(terrain.InsideAnyDitch(0.0, 0.0));
  EXPECT_TRUE(terrain.InsideAllowedRegion(Vec3(5.0, 5.0, 0.0)));
  EXPECT_EQ(terrain.NearestRegion(Vec3::Zero()), -1);

  terrain.ditches = {{1.0, 0.0, -1.0, 0.2}, {1.0, 1.0, 0.0, 0.1}};
  EXPECT_TRUE(terrain.InsideAnyDitch(1.05, 3.0));
  EXPECT_TRUE(terrain.InsideAnyDitch(2.0, -2.0));
  EXPECT_FALSE(terrain.InsideAnyDitch(0.5, 0.2));

  ConvexRegion shifted = UnitSquare();
  for (HalfSpace& face : shifted.faces) face.b -= face.a.x() * 3.0;  // moved by +3 in x
  terrain.allowed_regions = {UnitSquare(), shifted};
  EXPECT_TRUE(terrain.InsideAllowedRegion(Vec3(0.5, 0.5, 0.0)));
  EXPECT_TRUE(terrain.InsideAllowedRegion(Vec3(3.5, 0.5, 0.0)));
  EXPECT_FALSE(terrain.InsideAllowedRegion(Vec3(2.0, 0.5, 0.0)));
  EXPECT_EQ(terrain.NearestRegion(Vec3(1.4, 0.5, 0.0)), 0);
  EXPECT_EQ(terrain.NearestRegion(Vec3(2.6, 0.5, 0.0)), 1);
  EXPECT_EQ(terrain.NearestRegion(Vec3(3.5, 0.5, 0.0)), 1);
  terrain.Validate();
}

void ExpectThrowNaming(const std::function<void()>& build, const std::string& field) {
  try {
    build();
    ADD_FAILURE() << "no exception for " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(Terrain, InvalidConstructionThrowsNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  ExpectThrowNaming([&] { FlatTerrain{nan}; }, "height");
  ExpectThrowNaming([] { RampTerrain(0.0, 0.8, 0.0); }, "height_H");
  ExpectThrowNaming([] { RampTerrain(-1.6, 0.8, 0.0); }, "height_H");
  ExpectThrowNaming([&] { RampTerrain(1.6, nan, 0.0); }, "slope_kappa");
  ExpectThrowNaming([&] { RampTerrain(1.6, 0.8, inf); }, "center_x_g");
  ExpectThrowNaming([&] { RampTerrain(1.6, 0.8, 0.0, nan); }, "base");
  const std::vector<double> six(6, 0.0);
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), 0.0, 3, 2, six); }, "spacing");
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), -0.1, 3, 2, six); }, "spacing");
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), 0.1, 1, 6, six); }, "nx");
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), 0.1, 6, 1, six); }, "ny");
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), 0.1, 3, 3, six); }, "heights.size()");
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2(nan, 0.0), 0.1, 3, 2, six); }, "origin.x");
  std::vector<double> bad = six;
  bad[4] = inf;
  ExpectThrowNaming([&] { HeightFieldTerrain(Vec2::Zero(), 0.1, 3, 2, bad); }, "heights[4]");
  ExpectThrowNaming([] { Ditch{0.0, 0.0, 1.0, 0.1}.Validate(); }, "(a, b)");
  ExpectThrowNaming([] { Ditch{1.0, 0.0, 1.0, 0.0}.Validate(); }, "width");
  ExpectThrowNaming([&] { Ditch{1.0, 0.0, nan, 0.1}.Validate(); }, "c");
  ExpectThrowNaming([] { ConvexRegion{}.Validate(); }, "faces");
  ExpectThrowNaming([] { ConvexRegion{{{Vec3::Zero(), 1.0}}}.Validate(); }, "faces[0].a");
  Terrain terrain;
  terrain.ditches = {{1.0, 0.0, 0.0, 0.1}, {0.0, 0.0, 0.0, 0.1}};
  ExpectThrowNaming([&] { terrain.Validate(); }, "ditches[1]");
  terrain.height = nullptr;
  ExpectThrowNaming([&] { terrain.Validate(); }, "height");
}

}  // namespace
}  // namespace caravan
