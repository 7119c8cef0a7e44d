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
double SegmentPhase(const GaitSegment& segment, double time) {
  return segment.start_phase + (time - segment.start_time) / segment.gait.period;
}

/// Phase, relative to the leg's cycle, at which the event happens: touchdown at 0, liftoff at duty.
double EventPhase(const Gait& gait, int foot, bool touchdown) {
  return gait.phase_offset[static_cast<std::size_t>(foot)] + (touchdown ? 0.0 : gait.duty_factor);
}

/// Time of the event phase `event_phase + n` in this segment's time axis.
double EventTime(const GaitSegment& segment, double event_phase, double n) {
  return segment.start_time + (event_phase + n - segment.start_phase) * segment.gait.period;
}

/// The first time of the segment's own event (phases event_phase + n, n integer) strictly after
/// `time`. The phase only guesses n, the times decide, so that an event's time is the same whichever
/// query finds it. The segment's gait must have duty_factor < 1.
double OwnEventAfter(const GaitSegment& segment, double event_phase, double time) {
  const auto time_of = [&](double n) { return EventTime(segment, event_phase, n); };
  double n = std::floor(SegmentPhase(segment, time) - event_phase) + 1.0;
  if (time_of(n - 1.0) > time) {
    n -= 1.0;
  } else if (time_of(n) <= time) {
    n += 1.0;
  }
  return time_of(n);
}

/// The last time of the segment's own event at or before (`inclusive`) or strictly before `time`,
/// see OwnEventAfter.
double OwnEventBefore(const GaitSegment& segment, double event_phase, double time, bool inclusive) {
  const auto time_of = [&](double n) { return EventTime(segment, event_phase, n); };
  const auto before = [&](double tau) { return inclusive ? tau <= time : tau < time; };
  const double x = SegmentPhase(segment, time) - event_phase;
  double n = inclusive ? std::floor(x) : std::ceil(x) - 1.0;
  if (before(time_of(n + 1.0))) {
    n += 1.0;
  } else if (!before(time_of(n))) {
    n -= 1.0;
  }
  return time_of(n);
}

// The flags at a segment's ends follow from the event times, not from the phase, so that they agree
// with the events the queries find even when an event time rounds onto the segment's start or end
// (with a continuous change that is common: re-issuing a gait at one of its event times puts the
// start phase within rounding of an event phase). The phase-based ContactsAt can differ from them
// only within rounding of an event.

/// The stance flag of `foot` just after the segment's start: its next own liftoff comes first.
bool StanceJustAfterStart(const GaitSegment& segment, int foot) {
  const Gait& gait = segment.gait;
  if (gait.duty_factor >= 1.0) return true;
  const double t = segment.start_time;
  return OwnEventAfter(segment, EventPhase(gait, foot, false), t) <
         OwnEventAfter(segment, EventPhase(gait, foot, true), t);
}

/// Left limit of the stance flag of `foot` at `time` under the segment's gait: its last own event
/// strictly before `time` was a touchdown.
bool StanceJustBefore(const GaitSegment& segment, int foot, double time) {
  const Gait& gait = segment.gait;
  if (gait.duty_factor >= 1.0) return true;
  return OwnEventBefore(segment, EventPhase(gait, foot, true), time, false) >
         OwnEventBefore(segment, EventPhase(gait, foot, false), time, false);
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
  segments_.push_back(GaitSegment{0.0, phase_shift, std::move(gait)});
}

void GaitSchedule::ChangeGait(double time, Gait gait, GaitPhase phase) {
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
  const bool replace = time == last_start;  // no zero-length segments
  double start_phase = phase_shift_;
  if (phase == GaitPhase::kContinuous) {
    // The segment in force just before `time`: the last one, or the one before a replaced one.
    if (!replace) {
      start_phase = Frac(SegmentPhase(segments_.back(), time));
    } else if (segments_.size() >= 2) {
      start_phase = Frac(SegmentPhase(segments_[segments_.size() - 2], time));
    } else if (dropped_) {
      start_phase = dropped_->phase_before;
    } else {
      start_phase = segments_.back().start_phase;  // the first segment: nothing before it
    }
  }
  if (replace) {
    segments_.back().start_phase = start_phase;
    segments_.back().gait = std::move(gait);
  } else {
    segments_.push_back(GaitSegment{time, start_phase, std::move(gait)});
  }
}

void GaitSchedule::Reserve(std::size_t segments) { segments_.reserve(segments); }

void GaitSchedule::DropSegmentsBefore(double time) {
  if (std::isnan(time)) throw std::invalid_argument("GaitSchedule::DropSegmentsBefore: time is NaN");
  const std::size_t first = SegmentIndex(time);
  if (first == 0) return;
  // What the Last* queries and a replacing ChangeGait need from the dropped segments, computed
  // while they are still there (so dropping twice composes).
  DroppedHistory history;
  const double begin = segments_[first].start_time;
  for (int f = 0; f < kNumFeet; ++f) {
    const auto z = static_cast<std::size_t>(f);
    history.stance_before[z] = StanceJustBeforeStart(first, f);
    history.last_liftoff[z] = LastEventFrom(Event::kLiftoff, f, first - 1, begin, false);
    history.last_touchdown[z] = LastEventFrom(Event::kTouchdown, f, first - 1, begin, false);
  }
  history.phase_before = Frac(SegmentPhase(segments_[first - 1], begin));
  dropped_ = history;
  segments_.erase(segments_.begin(), segments_.begin() + static_cast<std::ptrdiff_t>(first));
}

std::size_t GaitSchedule::SegmentIndex(double time) const {
  const auto it = std::upper_bound(
      segments_.begin(), segments_.end(), time,
      [](double t, const GaitSegment& segment) { return t < segment.start_time; });
  return it == segments_.begin() ? 0 : static_cast<std::size_t>(it - segments_.begin()) - 1;
}

const Gait& GaitSchedule::GaitAt(double time) const { return segments_[SegmentIndex(time)].gait; }

double GaitSchedule::PhaseAt(double time) const {
  return SegmentPhase(segments_[SegmentIndex(time)], time);
}

ContactFlags GaitSchedule::ContactsAt(double time) const {
  const GaitSegment& segment = segments_[SegmentIndex(time)];
  const double phase = SegmentPhase(segment, time);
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
  return segment.gait.StanceProgress(foot, SegmentPhase(segment, time));
}

double GaitSchedule::SwingProgressAt(int foot, double time) const {
  const GaitSegment& segment = segments_[SegmentIndex(time)];
  return segment.gait.SwingProgress(foot, SegmentPhase(segment, time));
}

// Events inside a segment sit at the phases EventPhase + n; a change of gait at start time T is an
// event when the left limit of the old gait's flag at T differs from the new gait's flag at T.
// Segments are [start, next start), the first one extended to -inf (for Last* queries from its start
// on, once segments were dropped, it begins at its start and the dropped history stands before it);
// events of a segment's own pattern count only strictly inside it, boundary events are handled
// separately. A segment's phase at its start is its start_phase.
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
      const double tau = OwnEventAfter(segment, EventPhase(gait, foot, touchdown), t);
      if (tau < end) return tau;
    }
    if (!has_next) return kInf;
    const bool stance_before = StanceJustBefore(segment, foot, end);
    const bool stance_after = StanceJustAfterStart(segments_[s + 1], foot);
    if (touchdown ? (!stance_before && stance_after) : (stance_before && !stance_after)) return end;
    t = end;
    ++s;
  }
}

double GaitSchedule::LastEvent(Event event, int foot, double time) const {
  return LastEventFrom(event, foot, SegmentIndex(time), time, true);
}

double GaitSchedule::LastEventFrom(Event event, int foot, std::size_t s, double time,
                                   bool inclusive) const {
  assert(foot >= 0 && foot < kNumFeet);
  const bool touchdown = event == Event::kTouchdown;
  double t = time;
  for (;;) {
    const GaitSegment& segment = segments_[s];
    // Segment 0 begins at its start only when dropped segments were before it (and only for times
    // from then on: before it, it extends to -inf as if nothing had been dropped).
    const bool bounded = s > 0 || (dropped_ && t >= segment.start_time);
    const double begin = bounded ? segment.start_time : -kInf;
    const Gait& gait = segment.gait;
    if (gait.duty_factor < 1.0) {
      const double tau = OwnEventBefore(segment, EventPhase(gait, foot, touchdown), t, inclusive);
      if (tau > begin) return tau;
    }
    if (!bounded) return -kInf;
    const bool stance_before = StanceJustBeforeStart(s, foot);
    const bool stance_after = StanceJustAfterStart(segment, foot);
    if (touchdown ? (!stance_before && stance_after) : (stance_before && !stance_after)) return begin;
    if (s == 0) {
      const auto z = static_cast<std::size_t>(foot);
      return touchdown ? dropped_->last_touchdown[z] : dropped_->last_liftoff[z];
    }
    t = begin;
    inclusive = false;
    --s;
  }
}

bool GaitSchedule::StanceJustBeforeStart(std::size_t s, int foot) const {
  if (s == 0) {
    assert(dropped_);
    return dropped_->stance_before[static_cast<std::size_t>(foot)];
  }
  return StanceJustBefore(segments_[s - 1], foot, segments_[s].start_time);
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
