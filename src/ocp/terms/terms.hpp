#pragma once
/// The factories of the standard terms, one per file in this folder (listed in standard_terms.cpp).
#include <memory>

#include "caravan/ocp/problem.hpp"
#include "caravan/ocp/term.hpp"

namespace caravan::terms {

std::unique_ptr<const StageTerm> MakeBodyTracking();        // (12a)-(12d)
std::unique_ptr<const StageTerm> MakeFootholdTracking();    // (13a) footholds
std::unique_ptr<const StageTerm> MakeFootForceRegularization();  // (13a) forces
std::unique_ptr<const StageTerm> MakeLandingRegularization();    // not in the paper: landing inputs
std::unique_ptr<const StageTerm> MakeHandWrenchRegularization(); // (13b)
std::unique_ptr<const StageTerm> MakeArmReach();            // (8b)
std::unique_ptr<const StageTerm> MakeLegReach();            // (8a)
std::unique_ptr<const StageTerm> MakeDitchAvoidance();      // (11)
std::unique_ptr<const StageTerm> MakeAllowedRegions();      // convex regions
std::unique_ptr<const StageTerm> MakeUnilateral();          // (9)
std::unique_ptr<const StageTerm> MakeActuatorLimits();      // leg joint, hand and arm joint torque limits
std::unique_ptr<const StageTerm> MakeInternalSqueeze();     // internal squeeze between the hands
std::unique_ptr<const StageTerm> MakeFrictionPyramid();     // (10)

/// A term with a fixed name and equation; subclasses implement Evaluate.
class NamedTerm : public StageTerm {
 public:
  NamedTerm(const char* name, const char* equation, bool constraint)
      : name_(name), equation_(equation), constraint_(constraint) {}
  const char* name() const override { return name_; }
  const char* equation() const override { return equation_; }
  bool is_constraint() const override { return constraint_; }

 private:
  const char* name_;
  const char* equation_;
  bool constraint_;
};

}  // namespace caravan::terms
