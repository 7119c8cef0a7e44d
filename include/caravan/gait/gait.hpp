#pragma once
/// Gaits (DESIGN §3): a periodic per-leg contact pattern as a small value type, and the schedule of
/// gaits of one robot over time, sampled on the MPC grid.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "caravan/model/team.hpp"

namespace caravan {

/// Leg f is in stance when frac(phase - phase_offset[f]) < duty_factor, phase = time / period.
struct Gait {
  std::string name = "stand";
  double period = 0.5;                            ///< [s]
  double duty_factor = 1.0;                       ///< stance fraction of each leg, in (0, 1]
  std::array<double, kNumFeet> phase_offset{};    ///< per leg, in [0, 1), order LF RF LH RH

  /// Empty when valid, else a message naming the bad field.
  std::string Validate() const;
  /// Stance flag of `foot` at the gait phase `phase` (any real; taken modulo 1).
  bool InStance(int foot, double phase) const;
  /// Phase within [0, 1) of the stance (or swing) interval that `foot` is in at `phase`.
  double StanceProgress(int foot, double phase) const;
  double SwingProgress(int foot, double phase) const;

  static Gait Stand();
  static Gait Trot(double period = 0.5, double duty = 0.6);
  static Gait Pace(double period = 0.5, double duty = 0.6);
  static Gait Bound(double period = 0.4, double duty = 0.5);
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
class GaitSchedule {
 public:
  GaitSchedule() : GaitSchedule(Gait::Stand()) {}
  explicit GaitSchedule(Gait gait, double phase_shift = 0.0);
  /// Switches to `gait` at `time` (later than every earlier change).
  void ChangeGait(double time, Gait gait);

  const Gait& GaitAt(double time) const;
  double PhaseAt(double time) const;
  ContactFlags ContactsAt(double time) const;
  /// s_{k,f} for k = 0..num_samples-1 at times t0 + k * dt. `out` is resized only if too small.
  void Sample(double t0, double dt, int num_samples, std::vector<ContactFlags>& out) const;
  /// The next time after `time` at which `foot` lifts off (touches down); +inf if never (stand).
  double NextLiftoff(int foot, double time) const;
  double NextTouchdown(int foot, double time) const;
  /// The last time at or before `time` at which `foot` lifted off (touched down); -inf if none.
  double LastLiftoff(int foot, double time) const;
  double LastTouchdown(int foot, double time) const;

  const std::vector<GaitSegment>& segments() const { return segments_; }
  double phase_shift() const { return phase_shift_; }

 private:
  std::vector<GaitSegment> segments_;
  double phase_shift_ = 0.0;
};

}  // namespace caravan
