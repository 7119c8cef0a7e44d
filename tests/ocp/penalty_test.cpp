#include "caravan/ocp/penalty.hpp"

#include <gtest/gtest.h>

namespace caravan {
namespace {

// The corrected (15) is C2: value, slope and curvature agree from both sides of h = -eps and h = 0.
TEST(Penalty, ValueSlopeAndCurvatureAreContinuousAtBothKnots) {
  const PenaltySettings s{42.0, 1e-4};
  for (double knot : {-s.eps, 0.0}) {
    const double d = 1e-12;
    const PenaltyValue lo = Penalty(knot - d, s), hi = Penalty(knot + d, s);
    EXPECT_NEAR(lo.value, hi.value, 1e-12) << knot;
    EXPECT_NEAR(lo.d1, hi.d1, 1e-9) << knot;
    EXPECT_NEAR(lo.d2, hi.d2, 1e-6 * s.K) << knot;
  }
  EXPECT_EQ(Penalty(-2 * s.eps, s).value, 0.0);
  EXPECT_DOUBLE_EQ(Penalty(0.0, s).value, s.K * s.eps * s.eps / 6.0);
  EXPECT_DOUBLE_EQ(Penalty(0.0, s).d1, s.K * s.eps / 2.0);
  EXPECT_DOUBLE_EQ(Penalty(0.0, s).d2, s.K);
  EXPECT_DOUBLE_EQ(Penalty(1.0, s).d2, s.K);  // a quadratic of curvature K once violated
}

TEST(Penalty, DerivativesMatchFiniteDifferences) {
  const PenaltySettings s{42.0, 1e-2};
  for (double h = -0.03; h <= 0.03; h += 0.00137) {
    const double step = 1e-7;
    const PenaltyValue p = Penalty(h, s), pp = Penalty(h + step, s), pm = Penalty(h - step, s);
    EXPECT_NEAR(p.d1, (pp.value - pm.value) / (2 * step), 1e-6) << h;
    EXPECT_NEAR(p.d2, (pp.d1 - pm.d1) / (2 * step), 1e-5 * s.K) << h;
  }
}

}  // namespace
}  // namespace caravan
