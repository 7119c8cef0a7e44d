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
  double SwingProgress(int foot, double phase) const;

  static Gait Stand();
  static Gait Trot(double period = 0.5, double duty = 0.6);
  static Gait Pace(double period = 0.5, double duty = 0.6);
  static Gait Bound(double period = 0.4, double duty = 0.5);
  /// One leg at a time in the order LH, LF, RH, RF at quarter-cycle offsets; duty >= 0.75 keeps
  /// at least three legs in stance at every phase.
  static Gait Crawl(double period = 1.2, double duty = 0.8);
  static Gait Pronk(double period = 0.4, double duty = 0.5);
  /// "stand", "trot", "pace", "bound", "crawl" (or "walk"), "pronk"; nullopt otherwise.
  static std::optional<Gait> FromName(const std::string& name);
  static std::vector<std::string> BuiltinNames();
};

/// A gait and the time it starts. The phase restarts at 0 at `start_time`.
struct GaitSegment {
  double start_time = 0.0;  ///< [s]
  Gait gait;
};

/// The gaits of one robot over a run: segments sorted by start time, the first starting at or before
/// every queried time. `phase_shift` (in cycles) desynchronises robots that share a gait.
///
/// The segment in force at time t is the last one with start_time <= t (the first one before the
/// first start: it extends to -inf). Contact flags are right-continuous in time: at a change time,
/// and at every liftoff and touchdown, the flags are those of the interval that begins there. A gait
/// change is itself a liftoff (touchdown) of every foot whose flag it switches, e.g. a foot in
/// swing when trot changes to stand touches down at the change time. Every query below is analytic
/// in the phase, O(log #segments) plus the segments it crosses, and allocates nothing.
class GaitSchedule {
 public:
  GaitSchedule() : GaitSchedule(Gait::Stand()) {}
  /// The schedule starts with `gait` at time 0. Throws std::invalid_argument naming the problem
  /// if `gait` is invalid or `phase_shift` is not finite.
  explicit GaitSchedule(Gait gait, double phase_shift = 0.0);
  /// Switches to `gait` at `time` (at or after every earlier change; a change at the same time as
  /// the last one replaces it). Throws std::invalid_argument naming the problem if `time` is earlier
  /// than the last change or not finite, or if `gait` is invalid.
  void ChangeGait(double time, Gait gait);

  const Gait& GaitAt(double time) const;
  /// (time - start_time) / period + phase_shift of the segment in force at `time` [cycles].
  double PhaseAt(double time) const;
  ContactFlags ContactsAt(double time) const;
  /// s_{k,f} for k = 0..num_samples-1 at times t0 + k * dt, written to out[0..num_samples-1]. `out`
  /// is resized only if too small (then it allocates); entries past num_samples are left alone.
  void Sample(double t0, double dt, int num_samples, std::vector<ContactFlags>& out) const;
  /// The next time after `time` at which `foot` lifts off (touches down); +inf if never (stand).
  double NextLiftoff(int foot, double time) const;
  double NextTouchdown(int foot, double time) const;
  /// The last time at or before `time` at which `foot` lifted off (touched down); -inf if none.
  double LastLiftoff(int foot, double time) const;
  double LastTouchdown(int foot, double time) const;

  /// Stance (swing) progress of `foot` at `time`, see Gait::StanceProgress.
  double StanceProgressAt(int foot, double time) const;
  double SwingProgressAt(int foot, double time) const;

  const std::vector<GaitSegment>& segments() const { return segments_; }
  double phase_shift() const { return phase_shift_; }

 private:
  enum class Event { kLiftoff, kTouchdown };
  /// Index of the segment in force at `time`.
  std::size_t SegmentIndex(double time) const;
  double NextEvent(Event event, int foot, double time) const;
  double LastEvent(Event event, int foot, double time) const;

  std::vector<GaitSegment> segments_;
  double phase_shift_ = 0.0;
};

}  // namespace caravan
