#pragma once
/// The C2 penalty (15) for inequalities h <= 0, as corrected in DESIGN §2:
///   S(h) = 0                                   h <= -eps
///        = K (h + eps)^3 / (6 eps)             -eps < h <= 0
///        = K (h^2 / 2 + eps h / 2 + eps^2 / 6)  h > 0
#include "caravan/ocp/settings.hpp"

namespace caravan {

/// S(h) and its first two derivatives at one h, in the units of the family's settings.
struct PenaltyValue {
  double value = 0.0;  ///< S(h)
  double d1 = 0.0;     ///< S'(h)
  double d2 = 0.0;     ///< S''(h)
};

/// (15) at h with the family's (K, eps) (see the top of this file).
inline PenaltyValue Penalty(double h, const PenaltySettings& s) {
  const double K = s.K, eps = s.eps;
  if (h <= -eps) return {};
  if (h <= 0.0) {  // (15) cubic blend
    const double a = h + eps;
    return {K * a * a * a / (6.0 * eps), K * a * a / (2.0 * eps), K * a / eps};
  }
  return {K * (0.5 * h * h + 0.5 * eps * h + eps * eps / 6.0), K * (h + 0.5 * eps), K};  // (15) quadratic
}

}  // namespace caravan
