#include "caravan/gait/gait.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace caravan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// The largest double below 1: frac() never returns 1, so `frac < 1` holds for duty 1.
constexpr double kBelowOne = 1.0 - std::numeric_limits<double>::epsilon() / 2.0;

/// x - floor(x) in [0, 1). Rounding can make it 1 for tiny negative x; that is clamped below 1.
double Frac(double x) {
  const double r = x - std::floor(x);
  return r < 1.0 ? r : kBelowOne;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

Gait MakeGait(std::string name, double period, double duty,
              const std::array<double, kNumFeet>& phase_offset) {
  Gait gait;
  gait.name = std::move(name);
  gait.period = period;
  gait.duty_factor = duty;
  gait.phase_offset = phase_offset;
  return gait;
}

/// Phase of the segment's gait at `time` (the formula of GaitSchedule::PhaseAt).
double SegmentPhase(const GaitSegment& segment, double phase_shift, double time) {
  return (time - segment.start_time) / segment.gait.period + phase_shift;
}

/// Phase, relative to the leg's cycle, at which the event happens: touchdown at 0, liftoff at duty.
double EventPhase(const Gait& gait, int foot, bool touchdown) {
  return gait.phase_offset[static_cast<std::size_t>(foot)] + (touchdown ? 0.0 : gait.duty_factor);
}

/// Time of the event phase `event_phase + n` in this segment's time axis.
double EventTime(const GaitSegment& segment, double phase_shift, double event_phase, double n) {
  return segment.start_time + (event_phase + n - phase_shift) * segment.gait.period;
}

/// Left limit of the stance flag at `time` under the segment's gait: stance on
/// [n + offset, n + offset + duty) in phase, so the left limit is stance on (n + offset, ... + duty].
bool StanceJustBefore(const GaitSegment& segment, double phase_shift, int foot, double time) {
  const Gait& gait = segment.gait;
  if (gait.duty_factor >= 1.0) return true;
  const double r =
      Frac(SegmentPhase(segment, phase_shift, time) - gait.phase_offset[static_cast<std::size_t>(foot)]);
  return r > 0.0 && r <= gait.duty_factor;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Gait

std::string Gait::Validate() const {
  std::ostringstream msg;
  if (!std::isfinite(period) || !(period > 0.0)) {
    msg << "gait '" << name << "': period must be positive and finite, got " << period;
    return msg.str();
  }
  if (!std::isfinite(duty_factor) || !(duty_factor > 0.0) || !(duty_factor <= 1.0)) {
    msg << "gait '" << name << "': duty_factor must be in (0, 1], got " << duty_factor;
    return msg.str();
  }
  for (int f = 0; f < kNumFeet; ++f) {
    const double offset = phase_offset[static_cast<std::size_t>(f)];
    if (!std::isfinite(offset) || !(offset >= 0.0) || !(offset < 1.0)) {
      msg << "gait '" << name << "': phase_offset[" << f << "] (" << kFootNames[static_cast<std::size_t>(f)]
          << ") must be in [0, 1), got " << offset;
      return msg.str();
    }
  }
  return {};
}

bool Gait::InStance(int foot, double phase) const {
  assert(foot >= 0 && foot < kNumFeet);
  return Frac(phase - phase_offset[static_cast<std::size_t>(foot)]) < duty_factor;
}

double Gait::StanceProgress(int foot, double phase) const {
  assert(foot >= 0 && foot < kNumFeet);
  const double r = Frac(phase - phase_offset[static_cast<std::size_t>(foot)]);
  if (!(r < duty_factor)) return 0.0;
  return std::min(r / duty_factor, kBelowOne);
}

double Gait::SwingProgress(int foot, double phase) const {
  assert(foot >= 0 && foot < kNumFeet);
  const double r = Frac(phase - phase_offset[static_cast<std::size_t>(foot)]);
  if (r < duty_factor) return 0.0;
  return std::min((r - duty_factor) / (1.0 - duty_factor), kBelowOne);
}

Gait Gait::Stand() { return MakeGait("stand", 0.5, 1.0, {0.0, 0.0, 0.0, 0.0}); }

// Offsets in the order LF RF LH RH.
Gait Gait::Trot(double period, double duty) {
  return MakeGait("trot", period, duty, {0.0, 0.5, 0.5, 0.0});  // LF+RH, RF+LH
}

Gait Gait::Pace(double period, double duty) {
  return MakeGait("pace", period, duty, {0.0, 0.5, 0.0, 0.5});  // LF+LH, RF+RH
}

Gait Gait::Bound(double period, double duty) {
  return MakeGait("bound", period, duty, {0.0, 0.0, 0.5, 0.5});  // LF+RF, LH+RH
}

Gait Gait::Crawl(double period, double duty) {
  return MakeGait("crawl", period, duty, {0.25, 0.75, 0.0, 0.5});  // LH, LF, RH, RF
}

Gait Gait::Pronk(double period, double duty) {
  return MakeGait("pronk", period, duty, {0.0, 0.0, 0.0, 0.0});
}

std::optional<Gait> Gait::FromName(const std::string& name) {
  const std::string key = Lower(name);
  if (key == "stand") return Stand();
  if (key == "trot") return Trot();
  if (key == "pace") return Pace();
  if (key == "bound") return Bound();
  if (key == "crawl" || key == "walk") return Crawl();
  if (key == "pronk") return Pronk();
  return std::nullopt;
}

std::vector<std::string> Gait::BuiltinNames() {
  return {"stand", "trot", "pace", "bound", "crawl", "pronk"};
}

// ---------------------------------------------------------------------------------------------
// GaitSchedule

GaitSchedule::GaitSchedule(Gait gait, double phase_shift) : phase_shift_(phase_shift) {
  if (const std::string error = gait.Validate(); !error.empty()) {
    throw std::invalid_argument("GaitSchedule: " + error);
  }
  if (!std::isfinite(phase_shift)) {
    std::ostringstream msg;
    msg << "GaitSchedule: phase_shift must be finite, got " << phase_shift;
    throw std::invalid_argument(msg.str());
  }
  segments_.push_back(GaitSegment{0.0, std::move(gait)});
}

void GaitSchedule::ChangeGait(double time, Gait gait) {
  if (!std::isfinite(time)) {
    std::ostringstream msg;
    msg << "GaitSchedule::ChangeGait: time must be finite, got " << time;
    throw std::invalid_argument(msg.str());
  }
  const double last_start = segments_.back().start_time;
  if (time < last_start) {
    std::ostringstream msg;
    msg << "GaitSchedule::ChangeGait: time " << time
        << " is earlier than the last gait change at " << last_start;
    throw std::invalid_argument(msg.str());
  }
  if (const std::string error = gait.Validate(); !error.empty()) {
    throw std::invalid_argument("GaitSchedule::ChangeGait: " + error);
  }
  if (time == last_start) {
    segments_.back().gait = std::move(gait);  // no zero-length segments
  } else {
    segments_.push_back(GaitSegment{time, std::move(gait)});
  }
}

std::size_t GaitSchedule::SegmentIndex(double time) const {
  const auto it = std::upper_bound(
      segments_.begin(), segments_.end(), time,
      [](double t, const GaitSegment& segment) { return t < segment.start_time; });
  return it == segments_.begin() ? 0 : static_cast<std::size_t>(it - segments_.begin()) - 1;
}

const Gait& GaitSchedule::GaitAt(double time) const { return segments_[SegmentIndex(time)].gait; }

double GaitSchedule::PhaseAt(double time) const {
  return SegmentPhase(segments_[SegmentIndex(time)], phase_shift_, time);
}

ContactFlags GaitSchedule::ContactsAt(double time) const {
  const GaitSegment& segment = segments_[SegmentIndex(time)];
  const double phase = SegmentPhase(segment, phase_shift_, time);
  ContactFlags contacts{};
  for (int f = 0; f < kNumFeet; ++f) {
    contacts[static_cast<std::size_t>(f)] = segment.gait.InStance(f, phase);
  }
  return contacts;
}

void GaitSchedule::Sample(double t0, double dt, int num_samples,
                          std::vector<ContactFlags>& out) const {
  if (num_samples <= 0) return;
  const auto n = static_cast<std::size_t>(num_samples);
  if (out.size() < n) out.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    out[k] = ContactsAt(t0 + static_cast<double>(k) * dt);  // s_{k,f}
  }
}

double GaitSchedule::StanceProgressAt(int foot, double time) const {
  const GaitSegment& segment = segments_[SegmentIndex(time)];
  return segment.gait.StanceProgress(foot, SegmentPhase(segment, phase_shift_, time));
}

double GaitSchedule::SwingProgressAt(int foot, double time) const {
  const GaitSegment& segment = segments_[SegmentIndex(time)];
  return segment.gait.SwingProgress(foot, SegmentPhase(segment, phase_shift_, time));
}

// Events inside a segment sit at the phases EventPhase + n; a change of gait at start time T is an
// event when the left limit of the old gait's flag at T differs from the new gait's flag at T.
// Segments are [start, next start), the first one extended to -inf; events of a segment's own
// pattern count only strictly inside it, boundary events are handled separately.
double GaitSchedule::NextEvent(Event event, int foot, double time) const {
  assert(foot >= 0 && foot < kNumFeet);
  const bool touchdown = event == Event::kTouchdown;
  std::size_t s = SegmentIndex(time);
  double t = time;  // find the first event strictly after t
  for (;;) {
    const GaitSegment& segment = segments_[s];
    const bool has_next = s + 1 < segments_.size();
    const double end = has_next ? segments_[s + 1].start_time : kInf;
    const Gait& gait = segment.gait;
    if (gait.duty_factor < 1.0) {
      const double event_phase = EventPhase(gait, foot, touchdown);
      const auto time_of = [&](double n) { return EventTime(segment, phase_shift_, event_phase, n); };
      // The smallest n with time_of(n) > t; the phase only guesses it, the times decide, so that
      // an event's time is the same whichever query finds it.
      double n = std::floor(SegmentPhase(segment, phase_shift_, t) - event_phase) + 1.0;
      if (time_of(n - 1.0) > t) {
        n -= 1.0;
      } else if (time_of(n) <= t) {
        n += 1.0;
      }
      const double tau = time_of(n);
      if (tau < end) return tau;
    }
    if (!has_next) return kInf;
    const bool stance_before = StanceJustBefore(segment, phase_shift_, foot, end);
    const GaitSegment& next = segments_[s + 1];
    const bool stance_after = next.gait.InStance(foot, phase_shift_);  // phase at its start
    if (touchdown ? (!stance_before && stance_after) : (stance_before && !stance_after)) return end;
    t = end;
    ++s;
  }
}

double GaitSchedule::LastEvent(Event event, int foot, double time) const {
  assert(foot >= 0 && foot < kNumFeet);
  const bool touchdown = event == Event::kTouchdown;
  std::size_t s = SegmentIndex(time);
  double t = time;
  bool inclusive = true;  // at or before `time`; strictly before a later segment's start
  for (;;) {
    const GaitSegment& segment = segments_[s];
    const double begin = s > 0 ? segment.start_time : -kInf;
    const Gait& gait = segment.gait;
    if (gait.duty_factor < 1.0) {
      const double event_phase = EventPhase(gait, foot, touchdown);
      const auto time_of = [&](double n) { return EventTime(segment, phase_shift_, event_phase, n); };
      const auto before = [&](double tau) { return inclusive ? tau <= t : tau < t; };
      // The largest n with time_of(n) at or before (before) t, see NextEvent.
      const double x = SegmentPhase(segment, phase_shift_, t) - event_phase;
      double n = inclusive ? std::floor(x) : std::ceil(x) - 1.0;
      if (before(time_of(n + 1.0))) {
        n += 1.0;
      } else if (!before(time_of(n))) {
        n -= 1.0;
      }
      const double tau = time_of(n);
      if (tau > begin) return tau;
    }
    if (s == 0) return -kInf;
    const bool stance_before = StanceJustBefore(segments_[s - 1], phase_shift_, foot, begin);
    const bool stance_after = gait.InStance(foot, phase_shift_);
    if (touchdown ? (!stance_before && stance_after) : (stance_before && !stance_after)) return begin;
    t = begin;
    inclusive = false;
    --s;
  }
}

double GaitSchedule::NextLiftoff(int foot, double time) const {
  return NextEvent(Event::kLiftoff, foot, time);
}

double GaitSchedule::NextTouchdown(int foot, double time) const {
  return NextEvent(Event::kTouchdown, foot, time);
}

double GaitSchedule::LastLiftoff(int foot, double time) const {
  return LastEvent(Event::kLiftoff, foot, time);
}

double GaitSchedule::LastTouchdown(int foot, double time) const {
  return LastEvent(Event::kTouchdown, foot, time);
}

}  // namespace caravan
