#pragma once
/// What a real robot would fail on (DESIGN §5, issue 4), checked on the plant's state every step:
/// the grip lost, a leg over-extended, a stance foot in a ditch or outside every allowed region, a
/// robot fallen, a non-finite state; and the plant's budgets of what it cuts from the plan (the
/// friction cut-off and the force dropped on swing feet, DESIGN §5 "counted, reported and budgeted").
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "caravan/model/team.hpp"
#include "caravan/terrain/terrain.hpp"

namespace caravan {

/// The checks a closed loop runs on the plant at every step (FailureThresholds says which are fatal).
enum class FailureCheck : int {
  kGripLost = 0,        ///< shoulder (p + R shoulder_B) to handle farther than arm_reach + margin
  kLegOverextension,    ///< stance foot farther than leg_reach + margin from its hip
  kFootInDitch,         ///< stance foot inside a ditch (11)
  kFootOutsideRegions,  ///< stance foot outside every allowed region (when there are regions)
  kFallen,              ///< CoM too low above the terrain, or the trunk tilted too far
  kNonFinite,           ///< NaN or Inf in a body's state
  kGraspTorn,           ///< full-body plant: a hand's weld violated by more than grasp_tolerance
  /// The plant removed more planned stance force (projection onto the friction cone, Plant::
  /// friction_removed_window) over the last budget_window than friction_cutoff_budget allows.
  kFrictionCutoff,
  /// The plan put more force on feet the plant has in swing (Plant::swing_force_window) over the
  /// last budget_window than swing_force_budget allows.
  kSwingForceDropped,
  kCount
};
/// The number of FailureCheck values.
inline constexpr int kNumFailureChecks = static_cast<int>(FailureCheck::kCount);
/// "grip_lost", "leg_overextension", "foot_in_ditch", "foot_outside_regions", "fallen", "non_finite", "grasp_torn",
/// "friction_cutoff", "swing_force_dropped".
const char* ToString(FailureCheck check);
/// The check named `name` (ToString's spelling); nullopt for an unknown name.
std::optional<FailureCheck> FailureCheckFromString(std::string_view name);

/// Margins of the failure checks and the plant's cut budgets (scenario keys `failures.*`).
struct FailureThresholds {
  double grip_margin = 0.01;           ///< allowed excess over arm_reach [m]
  double leg_margin = 0.01;            ///< allowed excess over leg_reach [m]
  double fall_height_fraction = 0.5;   ///< fallen below this fraction of nominal_height above the terrain
  double max_tilt = 60.0 * 3.14159265358979323846 / 180.0;  ///< trunk z axis to world z [rad]
  double grasp_tolerance = 0.02;       ///< full-body plant: weld position violation that tears a grasp [m]
  /// The plant's cut budgets are windowed, not run totals: a total grows with the run's length, while
  /// a robot fails on what it loses at once (a foot that slips, a trunk that drops), so the budget
  /// bounds the impulse cut over any window of this length, as a fraction of the team's weight times
  /// the window, i.e. the mean cut force over the window per unit of team weight. 0.1 s is three MPC
  /// intervals at 30 Hz: long enough to ignore the single plant step at a contact switch, short
  /// enough that a trunk falling for it drops by g/2 (0.1 s)^2 = 5 cm at most [s].
  double budget_window = 0.1;
  /// kFrictionCutoff: the impulse the friction-cone projection removes from stance forces over any
  /// budget_window, at most this fraction of team weight x budget_window. A plan within (9)-(10) loses
  /// little: the penalty (15) is soft and the pyramid (10) exceeds the cone along its diagonals, so 5 %
  /// of the weight (a lateral 0.05 g) is allowed; a plan that pulls on the ground loses all of that
  /// foot's force (a quarter of a trotting two-robot team's weight: 0.25).
  double friction_cutoff_budget = 0.05;
  /// kSwingForceDropped: planned force on feet the plant has in swing over any budget_window, at
  /// most this fraction of team weight x budget_window. The plan's contact flags are sampled at its
  /// stage starts and its inputs held over each interval, so a lift-off inside an interval drops the
  /// rest of that interval's force on the lifting feet: with the whole weight on them, half an MPC
  /// interval (1/30 s) per window is 1/6. 0.15 stays just below it; leaning one foot of a trotting
  /// two-robot team (a quarter of the weight) through the window is 0.25.
  double swing_force_budget = 0.15;
  /// Which checks end the run (all by default); the others are only counted.
  std::array<bool, kNumFailureChecks> fatal = {true, true, true, true, true, true, true, true, true};
  /// Empty when valid, else a message naming the field.
  std::string Validate() const;
};

/// One check firing on one body.
struct FailureEvent {
  /// Which check fired.
  FailureCheck check = FailureCheck::kNonFinite;
  int body = 0;         ///< 0 the payload, i robot i
  int foot = -1;        ///< 0..3 for foot checks, else -1
  double time = 0.0;    ///< plant time [s]
  double value = 0.0;   ///< the measured quantity (distance [m], height [m] or tilt [rad])
  double limit = 0.0;   ///< the bound it crossed
  /// kFallen: 0 height, 1 tilt; kFootInDitch: the ditch index; kFootOutsideRegions: the nearest region.
  int detail = 0;
  /// kFrictionCutoff, kSwingForceDropped: the window [s] that value and limit [N s] are taken over
  /// (body -1: the whole team).
  double window = 0.0;
};

/// "payload", "robot<i>", or "team" for a negative body (the budget checks).
std::string BodyName(int body);
/// E.g. "grip_lost: robot2 shoulder-to-handle distance 0.43 m exceeds arm_reach + margin 0.41 m at
/// t = 3.412 s".
std::string Describe(const FailureEvent& event);

/// The checks at one plant step: which fired, and for each the first body (and foot) it fired on.
struct FailureReport {
  /// fired[c]: check c fired at this step.
  std::array<bool, kNumFailureChecks> fired{};
  /// event[c]: check c's first event (valid where fired[c]).
  std::array<FailureEvent, kNumFailureChecks> event{};
  /// True when some check fired.
  bool Any() const;
  /// The first fired check (in enum order) that `thresholds` call fatal; nullptr when none.
  const FailureEvent* FirstFatal(const FailureThresholds& thresholds) const;
};

/// The team's weight sum_i m^i |g| with the payload [N]: what the cut budgets are fractions of.
double TeamWeight(const TeamDescription& team);

/// Fires kFrictionCutoff / kSwingForceDropped into `report` (after CheckFailures, which clears it)
/// when the plant's windowed impulses `friction_removed_window` / `swing_force_window` [N s] over the
/// last `thresholds.budget_window` exceed their budgets for a team of weight `team_weight` [N].
void CheckBudgets(const FailureThresholds& thresholds, double team_weight, double time,
                  double friction_removed_window, double swing_force_window, FailureReport& report);

/// Runs every check on the team state `x` (size R+1) with feet `feet_W[i-1][f]` (world) and contact
/// flags `contacts[i-1]` at `time`; `grasp_errors[i-1]` (the full-body plant's weld violations [m], may be
/// null) feeds grasp_torn. Allocation-free; overwrites `report`.
void CheckFailures(const TeamDescription& team, const Terrain& terrain, const FailureThresholds& thresholds,
                   double time, const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W,
                   const TeamContacts& contacts, FailureReport& report,
                   const std::vector<double>* grasp_errors = nullptr);

}  // namespace caravan
