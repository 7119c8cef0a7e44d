#include "terms.hpp"

namespace caravan {

TermList StandardTerms() {
  TermList terms;
  terms.push_back(terms::MakeBodyTracking());
  terms.push_back(terms::MakeFootholdTracking());
  terms.push_back(terms::MakeFootForceRegularization());
  terms.push_back(terms::MakeLandingRegularization());
  terms.push_back(terms::MakeHandWrenchRegularization());
  terms.push_back(terms::MakeInternalSqueeze());
  terms.push_back(terms::MakeArmReach());
  terms.push_back(terms::MakeLegReach());
  terms.push_back(terms::MakeDitchAvoidance());
  terms.push_back(terms::MakeAllowedRegions());
  terms.push_back(terms::MakeUnilateral());
  terms.push_back(terms::MakeActuatorLimits());
  terms.push_back(terms::MakeFrictionPyramid());
  return terms;
}

}  // namespace caravan
