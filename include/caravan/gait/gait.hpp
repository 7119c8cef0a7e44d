#pragma once
/// Gaits (DESIGN §3): a periodic per-leg contact pattern as a small value type, and the schedule of
/// gaits of one robot over time, sampled on the MPC grid.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "caravan/model/team.hpp"

namespace caravan {

/// Leg f is in stance when frac(phase - phase_offset[f]) < duty_factor, phase = time / period
/// (in cycles). Leg f touches down at phases n + phase_offset[f] and lifts off at phases
/// n + phase_offset[f] + duty_factor, n integer; with duty_factor = 1 it never lifts off.
struct Gait {
  /// The gait's name ("trot", ...; free text for a custom gait), shown in logs and run folders.
  std::string name = "stand";
  double period = 0.5;                            ///< [s]
  double duty_factor = 1.0;                       ///< stance fraction of each leg, in (0, 1]
  std::array<double, kNumFeet> phase_offset{};    ///< per leg, in [0, 1), order LF RF LH RH

  /// Empty when valid, else a message naming the bad field.
  std::string Validate() const;
  /// Stance flag of `foot` at the gait phase `phase` (any real; taken modulo 1).
  bool InStance(int foot, double phase) const;
  /// Phase within [0, 1) of the stance (or swing) interval that `foot` is in at `phase`: 0 at
  /// touchdown (liftoff), rising linearly towards 1. 0 when `foot` is not in stance (swing).
  double StanceProgress(int foot, double phase) const;
  /// Swing progress of `foot` at `phase`: 0 at liftoff, rising linearly towards 1 at touchdown; 0 in stance.
  double SwingProgress(int foot, double phase) const;

  /// Every foot in stance at every phase (duty factor 1).
  static Gait Stand();
  /// Diagonal pairs (LF+RH, RF+LH) half a cycle apart; `period` [s], `duty` in (0, 1].
  static Gait Trot(double period = 0.5, double duty = 0.6);
  /// Lateral pairs (LF+LH, RF+RH) half a cycle apart; `period` [s], `duty` in (0, 1].
  static Gait Pace(double period = 0.5, double duty = 0.6);
  /// Front pair and hind pair half a cycle apart; `period` [s], `duty` in (0, 1].
  static Gait Bound(double period = 0.4, double duty = 0.5);
  /// One leg at a time in the order LH, LF, RH, RF at quarter-cycle offsets; duty >= 0.75 keeps
  /// at least three legs in stance at every phase.
  static Gait Crawl(double period = 1.2, double duty = 0.8);
  /// All four feet together (a hop); `period` [s], `duty` in (0, 1].
  static Gait Pronk(double period = 0.4, double duty = 0.5);
  /// "stand", "trot", "pace", "bound", "crawl" (or "walk"), "pronk"; nullopt otherwise.
  static std::optional<Gait> FromName(const std::string& name);
  /// The names FromName accepts, in a fixed order.
  static std::vector<std::string> BuiltinNames();
};

/// How a gait change sets the phase of the new gait (GaitSchedule::ChangeGait).
///
/// kContinuous: the phase carries on through the change, modulo whole cycles: the new segment's
/// phase at the change time is frac(p) in [0, 1), where p is the phase at that time of the segment
/// in force just before it (the left limit of GaitSchedule::PhaseAt; it already includes the
/// schedule's phase_shift, so robots that change gait together keep their relative shift modulo
/// 1). Changing to the same gait then changes no contact and no event (up to rounding of the event
/// times, ~1e-15 s), so re-issuing a gait every MPC step is harmless. Only the phase number carries
/// over, not each leg's place in its cycle: under a different gait a leg may touch down or lift off
/// at the change.
/// kRestart: the new segment starts at phase phase_shift (in cycles) at the change time, whatever
/// the phase before it; re-issuing a gait restarts its cycle (every step: the contacts freeze).
enum class GaitPhase { kContinuous, kRestart };

/// A gait, the time it starts and its phase then: its phase at time t is
/// start_phase + (t - start_time) / gait.period [cycles].
struct GaitSegment {
  double start_time = 0.0;   ///< [s]
  double start_phase = 0.0;  ///< phase at start_time [cycles], including the schedule's phase_shift
  /// The gait in force from start_time until the next segment's start.
  Gait gait;
};

/// The gaits of one robot over a run: segments sorted by start time, the first starting at or before
/// every queried time. `phase_shift` (in cycles) desynchronises robots that share a gait: it is the
/// phase at time 0 of the first segment, and the phase at which a kRestart change starts.
///
/// The segment in force at time t is the last one with start_time <= t (the first one before the
/// first start: it extends to -inf). Contact flags are right-continuous in time: at a change time,
/// and at every liftoff and touchdown, the flags are those of the interval that begins there. A gait
/// change is itself a liftoff (touchdown) of every foot whose flag it switches, e.g. a foot in
/// swing when trot changes to stand touches down at the change time. The event queries (and the
/// flags at a change that decide whether it is an event) follow from the event times; ContactsAt,
/// from the phase, can disagree with them only within rounding of an event time. Every query below
/// is analytic in the phase, O(log #segments) plus the segments it crosses, and allocates nothing.
///
/// Run-time use (the MPC changing gait during a long run): after Reserve(n), ChangeGait and
/// DropSegmentsBefore allocate nothing while at most n segments are kept (and the gait's name fits
/// std::string's small buffer, as every builtin name does, or the gait is moved in).
class GaitSchedule {
 public:
  GaitSchedule() : GaitSchedule(Gait::Stand()) {}
  /// The schedule starts with `gait` at time 0, phase `phase_shift`. Throws std::invalid_argument
  /// naming the problem if `gait` is invalid or `phase_shift` is not finite.
  explicit GaitSchedule(Gait gait, double phase_shift = 0.0);
  /// Switches to `gait` at `time` (at or after every earlier change; a change at the same time as
  /// the last one replaces it), with the new phase set by `phase` (see GaitPhase; a replacement
  /// continues from the segment before the replaced one, and the first segment, which has none
  /// before it, keeps phase_shift). Throws std::invalid_argument naming the problem if `time` is
  /// earlier than the last change or not finite, or if `gait` is invalid; the schedule is then
  /// unchanged.
  void ChangeGait(double time, Gait gait, GaitPhase phase = GaitPhase::kContinuous);
  /// Makes room for `segments` segments, so that ChangeGait does not allocate below that count.
  void Reserve(std::size_t segments);
  /// Removes every segment that ends at or before `time` [s] (keeping the one in force at `time`),
  /// so that a long run with many changes keeps a bounded number of segments. Every query at or
  /// after `time` (and Last* queries reaching back before it) answers exactly as before: the flags
  /// just before the first kept segment and each foot's last liftoff and touchdown before it are
  /// remembered. Queries before `time` see the first kept segment extended back to -inf. Allocates
  /// nothing. Throws std::invalid_argument if `time` is NaN.
  void DropSegmentsBefore(double time);

  /// The gait in force at `time` [s] (the segment rule above).
  const Gait& GaitAt(double time) const;
  /// start_phase + (time - start_time) / period of the segment in force at `time` [cycles].
  double PhaseAt(double time) const;
  /// Stance flags LF RF LH RH at `time` [s] (right-continuous, see above).
  ContactFlags ContactsAt(double time) const;
  /// s_{k,f} for k = 0..num_samples-1 at times t0 + k * dt, written to out[0..num_samples-1]. `out`
  /// is resized only if too small (then it allocates); entries past num_samples are left alone.
  void Sample(double t0, double dt, int num_samples, std::vector<ContactFlags>& out) const;
  /// The next time after `time` at which `foot` lifts off (touches down); +inf if never (stand).
  double NextLiftoff(int foot, double time) const;
  /// The next time after `time` at which `foot` touches down [s]; +inf if never.
  double NextTouchdown(int foot, double time) const;
  /// The last time at or before `time` at which `foot` lifted off (touched down); -inf if none.
  double LastLiftoff(int foot, double time) const;
  /// The last time at or before `time` at which `foot` touched down [s]; -inf if none.
  double LastTouchdown(int foot, double time) const;

  /// Stance (swing) progress of `foot` at `time`, see Gait::StanceProgress.
  double StanceProgressAt(int foot, double time) const;
  /// Swing progress of `foot` at `time`, see Gait::SwingProgress.
  double SwingProgressAt(int foot, double time) const;

  /// The segments kept, sorted by start time (DropSegmentsBefore removes old ones).
  const std::vector<GaitSegment>& segments() const { return segments_; }
  /// The phase of the first segment at time 0 and of every kRestart change [cycles].
  double phase_shift() const { return phase_shift_; }

 private:
  enum class Event { kLiftoff, kTouchdown };
  /// What DropSegmentsBefore remembers of the dropped segments, as seen from the first kept one.
  struct DroppedHistory {
    ContactFlags stance_before{};               ///< left limit of the flags at the first start
    std::array<double, kNumFeet> last_liftoff{};    ///< [s] last one strictly before the first start
    std::array<double, kNumFeet> last_touchdown{};  ///< [s] same, touchdowns
    double phase_before = 0.0;  ///< [cycles] left limit of the phase at the first start
  };

  /// Index of the segment in force at `time`.
  std::size_t SegmentIndex(double time) const;
  /// Left limit of `foot`'s stance flag at the start of segment s >= 1, or of segment 0 when
  /// segments were dropped.
  bool StanceJustBeforeStart(std::size_t s, int foot) const;
  double NextEvent(Event event, int foot, double time) const;
  double LastEvent(Event event, int foot, double time) const;
  /// The last event at or before (`inclusive`) or strictly before `time`, searching from segment s
  /// (the one in force at `time`, or the one ending at `time` when not inclusive) backwards.
  double LastEventFrom(Event event, int foot, std::size_t s, double time, bool inclusive) const;

  std::vector<GaitSegment> segments_;
  double phase_shift_ = 0.0;
  /// Set once segments were dropped: segments_[0] then begins at its start_time for Last* queries.
  std::optional<DroppedHistory> dropped_;
};

}  // namespace caravan
