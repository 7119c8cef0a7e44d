#include "caravan/gait/gait.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <iterator>
#include <limits>
#include <new>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "testing/counting_allocator.hpp"

namespace caravan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLF = static_cast<int>(Foot::kLF);
constexpr int kRF = static_cast<int>(Foot::kRF);
constexpr int kLH = static_cast<int>(Foot::kLH);
constexpr int kRH = static_cast<int>(Foot::kRH);

std::vector<Gait> Builtins() {
  std::vector<Gait> gaits;
  for (const std::string& name : Gait::BuiltinNames()) gaits.push_back(*Gait::FromName(name));
  return gaits;
}

std::vector<ContactFlags> FineSamples(const GaitSchedule& schedule, double t0, double dt, int n) {
  std::vector<ContactFlags> out;
  schedule.Sample(t0, dt, n, out);
  return out;
}

/// Samples of one gait over `cycles` cycles, `per_cycle` samples a cycle, from a random time.
std::vector<ContactFlags> SampleCycles(const Gait& gait, std::mt19937& rng, int cycles = 200,
                                       int per_cycle = 997) {
  std::uniform_real_distribution<double> shift(-3.0, 3.0);
  std::uniform_real_distribution<double> start(-10.0, 10.0);
  const GaitSchedule schedule(gait, shift(rng));
  return FineSamples(schedule, start(rng), gait.period / per_cycle, cycles * per_cycle);
}

int NumInStance(const ContactFlags& s) {
  return static_cast<int>(std::count(s.begin(), s.end(), true));
}

std::string ThrownMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no std::invalid_argument thrown>";
}

/// A builtin gait, its period and duty factor randomised unless it is stand.
Gait RandomGait(std::mt19937& rng) {
  static const std::vector<Gait> builtins = Builtins();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Gait gait = builtins[static_cast<std::size_t>(rng() % builtins.size())];
  if (gait.duty_factor < 1.0) {
    gait.period = 0.3 + 0.9 * unit(rng);
    gait.duty_factor = 0.3 + 0.65 * unit(rng);
  }
  return gait;
}

GaitPhase RandomPolicy(std::mt19937& rng) {
  return rng() % 2 ? GaitPhase::kContinuous : GaitPhase::kRestart;
}

/// Every query of `a` and `b` at `time` agrees: exactly when tol == 0, else event times within tol
/// (contact flags and progress are then compared only away from events).
void ExpectSameQueries(const GaitSchedule& a, const GaitSchedule& b, double time, double tol,
                       const std::string& label) {
  const std::string what = label + " t " + std::to_string(time);
  if (tol == 0.0) {
    EXPECT_EQ(a.GaitAt(time).name, b.GaitAt(time).name) << what;
    EXPECT_EQ(a.GaitAt(time).period, b.GaitAt(time).period) << what;
    EXPECT_EQ(a.PhaseAt(time), b.PhaseAt(time)) << what;
  }
  bool near_event = false;
  for (int f = 0; f < kNumFeet; ++f) {
    const double events_a[] = {a.NextLiftoff(f, time), a.NextTouchdown(f, time),
                               a.LastLiftoff(f, time), a.LastTouchdown(f, time)};
    const double events_b[] = {b.NextLiftoff(f, time), b.NextTouchdown(f, time),
                               b.LastLiftoff(f, time), b.LastTouchdown(f, time)};
    for (int e = 0; e < 4; ++e) {
      if (tol == 0.0 || std::isinf(events_b[e])) {
        EXPECT_EQ(events_a[e], events_b[e]) << what << " foot " << f << " query " << e;
      } else {
        EXPECT_NEAR(events_a[e], events_b[e], tol) << what << " foot " << f << " query " << e;
      }
      near_event = near_event || (tol > 0.0 && std::abs(events_b[e] - time) <= 1e3 * tol);
    }
  }
  if (near_event) return;
  EXPECT_EQ(a.ContactsAt(time), b.ContactsAt(time)) << what;
  for (int f = 0; f < kNumFeet; ++f) {
    if (tol == 0.0) {
      EXPECT_EQ(a.StanceProgressAt(f, time), b.StanceProgressAt(f, time)) << what;
      EXPECT_EQ(a.SwingProgressAt(f, time), b.SwingProgressAt(f, time)) << what;
    } else {
      EXPECT_NEAR(a.StanceProgressAt(f, time), b.StanceProgressAt(f, time), 1e-6) << what;
      EXPECT_NEAR(a.SwingProgressAt(f, time), b.SwingProgressAt(f, time), 1e-6) << what;
    }
  }
}

/// Longest stance of any foot that is in stance at the change time `t_change`, or that touches down
/// or lifts off then: from its last touchdown at or before to its first liftoff after [s].
double LongestStanceSpanning(const GaitSchedule& schedule, double t_change) {
  double longest = 0.0;
  for (int f = 0; f < kNumFeet; ++f) {
    const double liftoff = schedule.NextLiftoff(f, t_change);
    if (liftoff < schedule.NextTouchdown(f, t_change)) {  // in stance from t_change on
      longest = std::max(longest, liftoff - schedule.LastTouchdown(f, t_change));
    } else if (schedule.LastLiftoff(f, t_change) == t_change) {  // the stance ends at t_change
      longest = std::max(longest,
                         t_change - schedule.LastTouchdown(f, std::nextafter(t_change, -kInf)));
    }
  }
  return longest;
}

// ------------------------------------------------------------------------------------------------
// Gait value type

TEST(Gait, BuiltinGaitsAreValidAndNamed) {
  const std::vector<std::string> names = Gait::BuiltinNames();
  ASSERT_EQ(names.size(), 6u);
  for (const std::string& name : names) {
    const std::optional<Gait> gait = Gait::FromName(name);
    ASSERT_TRUE(gait.has_value()) << name;
    EXPECT_EQ(gait->name, name);
    EXPECT_EQ(gait->Validate(), "") << name;
  }
  EXPECT_EQ(Gait::Stand().duty_factor, 1.0);
}

TEST(Gait, FromNameIsCaseInsensitiveAndWalkIsCrawl) {
  ASSERT_TRUE(Gait::FromName("TROT").has_value());
  EXPECT_EQ(Gait::FromName("TROT")->phase_offset, Gait::Trot().phase_offset);
  ASSERT_TRUE(Gait::FromName("Pronk").has_value());
  EXPECT_EQ(Gait::FromName("Pronk")->name, "pronk");
  const std::optional<Gait> walk = Gait::FromName("Walk");
  ASSERT_TRUE(walk.has_value());
  EXPECT_EQ(walk->name, "crawl");
  EXPECT_EQ(walk->phase_offset, Gait::Crawl().phase_offset);
  EXPECT_EQ(walk->duty_factor, Gait::Crawl().duty_factor);
  EXPECT_FALSE(Gait::FromName("gallop").has_value());
  EXPECT_FALSE(Gait::FromName("").has_value());
  EXPECT_FALSE(Gait::FromName("trot ").has_value());
}

TEST(Gait, InStanceFollowsFracOfPhaseMinusOffset) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> phase(-50.0, 50.0);
  for (int trial = 0; trial < 2000; ++trial) {
    Gait gait;
    gait.duty_factor = 0.05 + 0.9 * unit(rng);
    for (double& o : gait.phase_offset) o = unit(rng);
    const double p = phase(rng);
    for (int f = 0; f < kNumFeet; ++f) {
      double r = std::fmod(p - gait.phase_offset[static_cast<std::size_t>(f)], 1.0);
      if (r < 0.0) r += 1.0;
      EXPECT_EQ(gait.InStance(f, p), r < gait.duty_factor) << "phase " << p << " foot " << f;
    }
  }
  // Just before a cycle boundary: duty 1 stays in stance, duty < 1 is at the end of the swing.
  for (int f = 0; f < kNumFeet; ++f) {
    EXPECT_TRUE(Gait::Stand().InStance(f, -1e-18));
    EXPECT_TRUE(Gait::Stand().InStance(f, 1e6 + 0.999999));
  }
  EXPECT_FALSE(Gait::Pronk().InStance(kLF, -1e-18));
  EXPECT_TRUE(Gait::Pronk().InStance(kLF, 0.0));
  // Stance is the half-open interval [offset, offset + duty) of the phase.
  const Gait trot = Gait::Trot(0.5, 0.75);
  EXPECT_TRUE(trot.InStance(kLF, 2.0));
  EXPECT_TRUE(trot.InStance(kLF, 2.74));
  EXPECT_FALSE(trot.InStance(kLF, 2.75));
  EXPECT_TRUE(trot.InStance(kRF, 2.5));
  EXPECT_FALSE(trot.InStance(kRF, 2.25));
  EXPECT_FALSE(trot.InStance(kRF, 2.499));
}

TEST(Gait, ProgressRunsFromZeroAtTheStartOfEachIntervalTowardsOne) {
  const Gait trot = Gait::Trot(0.5, 0.6);  // LF stance on [0, 0.6), swing on [0.6, 1)
  EXPECT_DOUBLE_EQ(trot.StanceProgress(kLF, 0.0), 0.0);
  EXPECT_NEAR(trot.StanceProgress(kLF, 3.3), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(trot.SwingProgress(kLF, 0.8), 0.5);
  EXPECT_DOUBLE_EQ(trot.SwingProgress(kLF, 0.3), 0.0);   // not in swing
  EXPECT_DOUBLE_EQ(trot.StanceProgress(kLF, 0.8), 0.0);  // not in stance
  EXPECT_NEAR(trot.SwingProgress(kRF, 0.5 + 0.6 + 0.1), 0.25, 1e-12);  // RF offset 0.5
  EXPECT_LT(trot.SwingProgress(kLF, -1e-18), 1.0);
  EXPECT_GT(trot.SwingProgress(kLF, -1e-12), 0.999);
  EXPECT_LT(Gait::Stand().StanceProgress(kLF, -1e-18), 1.0);

  GaitSchedule schedule(trot, 0.3);
  schedule.ChangeGait(1.1, Gait::Pace());
  for (double t = -1.0; t < 3.0; t += 0.0123) {
    const Gait& gait = schedule.GaitAt(t);
    for (int f = 0; f < kNumFeet; ++f) {
      EXPECT_EQ(schedule.StanceProgressAt(f, t), gait.StanceProgress(f, schedule.PhaseAt(t)));
      EXPECT_EQ(schedule.SwingProgressAt(f, t), gait.SwingProgress(f, schedule.PhaseAt(t)));
    }
  }
}

TEST(Gait, InvalidGaitIsRejectedWithMessageNamingTheField) {
  struct Case {
    void (*mutate)(Gait&);
    const char* field;
  };
  const Case cases[] = {
      {[](Gait& g) { g.period = 0.0; }, "period"},
      {[](Gait& g) { g.period = -0.5; }, "period"},
      {[](Gait& g) { g.period = std::numeric_limits<double>::quiet_NaN(); }, "period"},
      {[](Gait& g) { g.period = kInf; }, "period"},
      {[](Gait& g) { g.duty_factor = 0.0; }, "duty_factor"},
      {[](Gait& g) { g.duty_factor = 1.0 + 1e-12; }, "duty_factor"},
      {[](Gait& g) { g.duty_factor = -0.3; }, "duty_factor"},
      {[](Gait& g) { g.duty_factor = std::numeric_limits<double>::quiet_NaN(); }, "duty_factor"},
      {[](Gait& g) { g.phase_offset[0] = -0.01; }, "phase_offset[0]"},
      {[](Gait& g) { g.phase_offset[2] = 1.0; }, "phase_offset[2] (LH)"},
      {[](Gait& g) { g.phase_offset[3] = std::numeric_limits<double>::quiet_NaN(); }, "phase_offset[3]"},
      {[](Gait& g) { g.phase_offset[1] = -kInf; }, "phase_offset[1] (RF)"},
  };
  for (const Gait& base : Builtins()) {
    for (const Case& c : cases) {
      Gait gait = base;
      c.mutate(gait);
      const std::string message = gait.Validate();
      EXPECT_NE(message.find(c.field), std::string::npos)
          << base.name << ": expected '" << c.field << "' in '" << message << "'";
      EXPECT_NE(ThrownMessage([&] { GaitSchedule schedule(gait); }).find(c.field), std::string::npos);
      GaitSchedule schedule;
      EXPECT_NE(ThrownMessage([&] { schedule.ChangeGait(1.0, gait); }).find(c.field),
                std::string::npos);
      EXPECT_EQ(schedule.segments().size(), 1u);  // the rejected change left no trace
    }
  }
  EXPECT_NE(ThrownMessage([] { GaitSchedule schedule(Gait::Trot(), kInf); }).find("phase_shift"),
            std::string::npos);
}

// ------------------------------------------------------------------------------------------------
// Built-in gait patterns

TEST(GaitPattern, BuiltinStanceFractionEqualsDutyFactor) {
  std::mt19937 rng(11);
  constexpr int kCycles = 200;
  constexpr int kPerCycle = 997;
  for (const Gait& gait : Builtins()) {
    const std::vector<ContactFlags> samples = SampleCycles(gait, rng, kCycles, kPerCycle);
    // Each stance interval's two ends are each resolved to one sample.
    const double tolerance = (2.0 * (kCycles + 1)) / static_cast<double>(samples.size()) + 1e-12;
    for (int f = 0; f < kNumFeet; ++f) {
      const auto in_stance = std::count_if(samples.begin(), samples.end(), [f](const ContactFlags& s) {
        return s[static_cast<std::size_t>(f)];
      });
      const double fraction = static_cast<double>(in_stance) / static_cast<double>(samples.size());
      EXPECT_NEAR(fraction, gait.duty_factor, tolerance) << gait.name << " foot " << kFootNames[f];
    }
  }
}

TEST(GaitPattern, StandKeepsEveryFootInStanceForever) {
  std::mt19937 rng(12);
  for (const ContactFlags& s : SampleCycles(Gait::Stand(), rng, 50, 101)) EXPECT_EQ(NumInStance(s), 4);
  const GaitSchedule schedule(Gait::Stand(), 0.37);
  for (int f = 0; f < kNumFeet; ++f) {
    EXPECT_EQ(schedule.NextLiftoff(f, 3.0), kInf);
    EXPECT_EQ(schedule.NextTouchdown(f, 3.0), kInf);
    EXPECT_EQ(schedule.LastLiftoff(f, 3.0), -kInf);
    EXPECT_EQ(schedule.LastTouchdown(f, 3.0), -kInf);
  }
}

TEST(GaitPattern, TrotPairsDiagonalLegs) {
  std::mt19937 rng(13);
  bool pairs_differ = false;
  for (const ContactFlags& s : SampleCycles(Gait::Trot(), rng)) {
    ASSERT_EQ(s[kLF], s[kRH]);
    ASSERT_EQ(s[kRF], s[kLH]);
    pairs_differ = pairs_differ || s[kLF] != s[kRF];
  }
  EXPECT_TRUE(pairs_differ);
}

TEST(GaitPattern, PacePairsLateralLegs) {
  std::mt19937 rng(14);
  bool pairs_differ = false;
  for (const ContactFlags& s : SampleCycles(Gait::Pace(), rng)) {
    ASSERT_EQ(s[kLF], s[kLH]);
    ASSERT_EQ(s[kRF], s[kRH]);
    pairs_differ = pairs_differ || s[kLF] != s[kRF];
  }
  EXPECT_TRUE(pairs_differ);
}

TEST(GaitPattern, BoundPairsFrontAndHindLegs) {
  std::mt19937 rng(15);
  bool pairs_differ = false;
  for (const ContactFlags& s : SampleCycles(Gait::Bound(), rng)) {
    ASSERT_EQ(s[kLF], s[kRF]);
    ASSERT_EQ(s[kLH], s[kRH]);
    pairs_differ = pairs_differ || s[kLF] != s[kLH];
  }
  EXPECT_TRUE(pairs_differ);
}

TEST(GaitPattern, PronkMovesAllLegsTogether) {
  std::mt19937 rng(16);
  bool all_swing = false;
  bool all_stance = false;
  for (const ContactFlags& s : SampleCycles(Gait::Pronk(), rng)) {
    const int n = NumInStance(s);
    ASSERT_TRUE(n == 0 || n == 4);
    all_swing = all_swing || n == 0;
    all_stance = all_stance || n == 4;
  }
  EXPECT_TRUE(all_swing);
  EXPECT_TRUE(all_stance);
}

TEST(GaitPattern, CrawlNeverHasFewerThanThreeLegsInStance) {
  std::mt19937 rng(17);
  bool three = false;
  for (const ContactFlags& s : SampleCycles(Gait::Crawl(), rng)) {
    ASSERT_GE(NumInStance(s), 3);
    three = three || NumInStance(s) == 3;
  }
  EXPECT_TRUE(three);
}

TEST(GaitPattern, CrawlLiftsOneLegAtATimeInTheOrderLhLfRhRf) {
  const GaitSchedule schedule(Gait::Crawl(), 0.123);
  std::vector<int> order = {kLF, kRF, kLH, kRH};
  const double t0 = 4.321;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return schedule.NextLiftoff(a, t0) < schedule.NextLiftoff(b, t0);
  });
  const std::vector<int> expected = {kLH, kLF, kRH, kRF};
  const auto first = std::find(expected.begin(), expected.end(), order[0]) - expected.begin();
  for (int k = 0; k < kNumFeet; ++k) {
    EXPECT_EQ(order[static_cast<std::size_t>(k)], expected[static_cast<std::size_t>((first + k) % 4)])
        << "position " << k;
  }
  // Each swing ends before the next leg lifts off.
  for (int k = 0; k + 1 < kNumFeet; ++k) {
    const int foot = order[static_cast<std::size_t>(k)];
    const double liftoff = schedule.NextLiftoff(foot, t0);
    EXPECT_LT(schedule.NextTouchdown(foot, liftoff),
              schedule.NextLiftoff(order[static_cast<std::size_t>(k + 1)], t0));
  }
}

// ------------------------------------------------------------------------------------------------
// Schedule: phase, segments, sampling

TEST(GaitSchedule, PhaseRestartsAtEachChangeAndIncludesPhaseShift) {
  GaitSchedule schedule(Gait::Trot(0.5, 0.6), 0.25);
  schedule.ChangeGait(2.0, Gait::Crawl(1.2, 0.8), GaitPhase::kRestart);
  EXPECT_DOUBLE_EQ(schedule.PhaseAt(0.0), 0.25);
  EXPECT_DOUBLE_EQ(schedule.PhaseAt(1.0), 2.25);
  EXPECT_DOUBLE_EQ(schedule.PhaseAt(-1.0), -1.75);  // before the first segment: the first one
  EXPECT_DOUBLE_EQ(schedule.PhaseAt(2.0), 0.25);
  EXPECT_DOUBLE_EQ(schedule.PhaseAt(2.0 + 1.2 * 3.5), 3.75);
  EXPECT_EQ(schedule.GaitAt(-5.0).name, "trot");
  EXPECT_EQ(schedule.GaitAt(1.999).name, "trot");
  EXPECT_EQ(schedule.GaitAt(2.0).name, "crawl");
  EXPECT_EQ(schedule.GaitAt(1e9).name, "crawl");
  EXPECT_DOUBLE_EQ(schedule.phase_shift(), 0.25);
}

TEST(GaitSchedule, ChangeGaitRejectsTimeEarlierThanLastChange) {
  GaitSchedule schedule;
  schedule.ChangeGait(2.0, Gait::Trot());
  const std::string earlier = ThrownMessage([&] { schedule.ChangeGait(1.5, Gait::Pace()); });
  EXPECT_NE(earlier.find("time 1.5"), std::string::npos) << earlier;
  EXPECT_NE(earlier.find("earlier"), std::string::npos) << earlier;
  const std::string nan = ThrownMessage(
      [&] { schedule.ChangeGait(std::numeric_limits<double>::quiet_NaN(), Gait::Pace()); });
  EXPECT_NE(nan.find("time"), std::string::npos) << nan;
  EXPECT_EQ(schedule.segments().size(), 2u);
  EXPECT_EQ(schedule.GaitAt(3.0).name, "trot");
  // The same time as the last change replaces it; later appends.
  schedule.ChangeGait(2.0, Gait::Pace());
  schedule.ChangeGait(4.0, Gait::Bound());
  ASSERT_EQ(schedule.segments().size(), 3u);
  EXPECT_EQ(schedule.GaitAt(3.0).name, "pace");
  EXPECT_EQ(schedule.GaitAt(4.0).name, "bound");
}

TEST(GaitSchedule, SampleEqualsContactsAtEachSampleTime) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int num_differing = 0;
  for (int trial = 0; trial < 20; ++trial) {
    GaitSchedule schedule(Gait::Trot(0.3 + unit(rng), 0.3 + 0.6 * unit(rng)), 4.0 * unit(rng) - 2.0);
    schedule.ChangeGait(1.0 + unit(rng), Gait::Crawl());
    schedule.ChangeGait(3.0 + unit(rng), Gait::Stand());
    schedule.ChangeGait(4.0 + unit(rng), Gait::Bound());
    const double t0 = 6.0 * unit(rng) - 1.0;
    const double dt = 0.01 + 0.05 * unit(rng);
    const int n = 10 + static_cast<int>(100 * unit(rng));
    std::vector<ContactFlags> out;
    schedule.Sample(t0, dt, n, out);
    ASSERT_EQ(out.size(), static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(out[static_cast<std::size_t>(k)], schedule.ContactsAt(t0 + k * dt)) << "k " << k;
      num_differing += out[static_cast<std::size_t>(k)] != out[0];
    }
  }
  EXPECT_GT(num_differing, 0);  // the samples are not all alike
  // A grid that lands exactly on events: equal flags there need the same sample times.
  const GaitSchedule schedule(Gait::Trot(0.5, 0.5));
  for (const double t0 : {-20.0, -3.0, 0.0, 7.0}) {
    std::vector<ContactFlags> out;
    schedule.Sample(t0, 0.025, 400, out);
    for (int k = 0; k < 400; ++k) {
      EXPECT_EQ(out[static_cast<std::size_t>(k)], schedule.ContactsAt(t0 + k * 0.025)) << "k " << k;
    }
  }
}

TEST(GaitSchedule, SampleDoesNotShrinkALargeEnoughOutput) {
  const GaitSchedule schedule(Gait::Trot());
  std::vector<ContactFlags> out(40, ContactFlags{false, true, false, true});
  schedule.Sample(0.0, 0.01, 15, out);
  ASSERT_EQ(out.size(), 40u);
  EXPECT_EQ(out[0], schedule.ContactsAt(0.0));
  EXPECT_EQ(out[14], schedule.ContactsAt(0.14));
  EXPECT_EQ(out[15], (ContactFlags{false, true, false, true}));  // past num_samples: untouched
  std::vector<ContactFlags> small(3);
  schedule.Sample(0.0, 0.01, 15, small);
  EXPECT_EQ(small.size(), 15u);
}

TEST(GaitSchedule, QueriesDoNotAllocate) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  GaitSchedule schedule(Gait::Trot(), 0.2);
  schedule.ChangeGait(1.3, Gait::Stand());
  schedule.ChangeGait(2.1, Gait::Crawl());
  schedule.ChangeGait(5.7, Gait::Pronk());
  std::vector<ContactFlags> out;
  out.reserve(64);
  const long before_probe = caravan::testing::AllocationCount();
  static std::vector<int> probe;  // escapes, so the compiler cannot elide the allocation
  probe.assign(100, 1);
  ASSERT_GT(caravan::testing::AllocationCount(), before_probe);  // the counter works

  const long before = caravan::testing::AllocationCount();
  double sum = 0.0;
  for (int step = 0; step < 300; ++step) {
    const double t = -1.0 + 0.033 * step;
    schedule.Sample(t, 0.033, 15, out);
    sum += schedule.PhaseAt(t) + schedule.GaitAt(t).period + (schedule.ContactsAt(t)[0] ? 1.0 : 0.0);
    for (int f = 0; f < kNumFeet; ++f) {
      sum += std::atan(schedule.NextLiftoff(f, t)) + std::atan(schedule.NextTouchdown(f, t)) +
             std::atan(schedule.LastLiftoff(f, t)) + std::atan(schedule.LastTouchdown(f, t)) +
             schedule.StanceProgressAt(f, t) + schedule.SwingProgressAt(f, t);
    }
  }
  EXPECT_EQ(caravan::testing::AllocationCount(), before);
  EXPECT_TRUE(std::isfinite(sum));
}

// ------------------------------------------------------------------------------------------------
// Phase at a gait change: continuous or restarted

TEST(GaitPhasePolicy, ContinuousChangeKeepsThePhase) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int num_changes = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const double shift = 6.0 * unit(rng) - 3.0;
    GaitSchedule schedule(RandomGait(rng), shift);
    double t = 0.0;
    for (int change = 0; change < 8; ++change) {
      t += 0.05 + 3.0 * unit(rng);
      const double before = schedule.PhaseAt(t);  // the old segment's phase at t
      const Gait gait = RandomGait(rng);
      if (change % 2 == 0) {
        schedule.ChangeGait(t, gait);  // the default
      } else {
        schedule.ChangeGait(t, gait, GaitPhase::kContinuous);
      }
      const double after = schedule.PhaseAt(t);
      EXPECT_GE(after, 0.0);
      EXPECT_LT(after, 1.0);
      EXPECT_NEAR(after, before - std::floor(before), 1e-12) << "trial " << trial << " t " << t;
      EXPECT_EQ(schedule.segments().back().start_phase, after);
      for (const double dt : {0.01, 0.3, 2.0}) {
        EXPECT_NEAR(schedule.PhaseAt(t + dt), after + dt / gait.period, 1e-12);
      }
      ++num_changes;
    }
  }
  EXPECT_EQ(num_changes, 400);
}

TEST(GaitPhasePolicy, ContinuousChangesKeepTheRelativePhaseShiftOfTwoRobots) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const double shift_a = 4.0 * unit(rng) - 2.0;
    const double shift_b = 4.0 * unit(rng) - 2.0;
    const Gait first = RandomGait(rng);
    GaitSchedule a(first, shift_a);
    GaitSchedule b(first, shift_b);
    double t = 0.0;
    for (int change = 0; change < 6; ++change) {
      t += 0.05 + 2.0 * unit(rng);
      const Gait gait = RandomGait(rng);
      a.ChangeGait(t, gait);
      b.ChangeGait(t, gait);
    }
    for (int k = 0; k < 200; ++k) {
      const double q = -1.0 + (t + 3.0) * unit(rng);
      const double d = a.PhaseAt(q) - b.PhaseAt(q) - (shift_a - shift_b);
      EXPECT_NEAR(d, std::round(d), 1e-9) << "trial " << trial << " t " << q;  // whole cycles
    }
  }
}

TEST(GaitPhasePolicy, RestartChangeStartsThePhaseAtThePhaseShift) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double shift = 6.0 * unit(rng) - 3.0;
    GaitSchedule schedule(RandomGait(rng), shift);
    double t = 0.0;
    for (int change = 0; change < 8; ++change) {
      t += 0.05 + 3.0 * unit(rng);
      const Gait gait = RandomGait(rng);
      schedule.ChangeGait(t, gait, GaitPhase::kRestart);
      EXPECT_EQ(schedule.PhaseAt(t), shift) << "trial " << trial << " t " << t;
      EXPECT_NEAR(schedule.PhaseAt(t + 0.7), shift + 0.7 / gait.period, 1e-12);
    }
  }
}

TEST(GaitPhasePolicy, ReplacingAChangeContinuesFromTheGaitBeforeIt) {
  GaitSchedule schedule(Gait::Trot(0.5, 0.6), 0.3);
  schedule.ChangeGait(2.1, Gait::Crawl(1.2, 0.8), GaitPhase::kRestart);  // phase 0.3 at 2.1
  schedule.ChangeGait(2.1, Gait::Pace(0.4, 0.6));  // replaces it: continues the trot's 4.5
  EXPECT_EQ(schedule.segments().size(), 2u);
  EXPECT_EQ(schedule.GaitAt(2.1).name, "pace");
  EXPECT_NEAR(schedule.PhaseAt(2.1), 0.5, 1e-12);
  schedule.ChangeGait(2.1, Gait::Bound(), GaitPhase::kRestart);
  EXPECT_EQ(schedule.PhaseAt(2.1), 0.3);
  // The first segment has nothing before it: replacing it keeps the phase shift.
  GaitSchedule first(Gait::Trot(0.5, 0.6), 1.3);
  first.ChangeGait(0.0, Gait::Crawl(), GaitPhase::kContinuous);
  EXPECT_EQ(first.PhaseAt(0.0), 1.3);
  EXPECT_EQ(first.GaitAt(-1.0).name, "crawl");
  // Nor does a dropped history change what a replacement continues from.
  std::mt19937 rng(44);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    GaitSchedule kept(RandomGait(rng), 4.0 * unit(rng) - 2.0);
    const double t_change = 0.1 + 3.0 * unit(rng);
    kept.ChangeGait(t_change, RandomGait(rng), RandomPolicy(rng));
    GaitSchedule dropped = kept;
    dropped.DropSegmentsBefore(t_change + unit(rng));
    ASSERT_EQ(dropped.segments().size(), 1u);
    const Gait gait = RandomGait(rng);
    const GaitPhase policy = RandomPolicy(rng);
    kept.ChangeGait(t_change, gait, policy);
    dropped.ChangeGait(t_change, gait, policy);
    EXPECT_EQ(dropped.PhaseAt(t_change), kept.PhaseAt(t_change)) << "trial " << trial;
  }
}

TEST(GaitPhasePolicy, ContinuousChangeToTheSameGaitChangesNoContactOrEvent) {
  // Re-issuing the gait in force, as an MPC may do at each of its steps: on its 30 Hz grid (which
  // lands exactly on trot(0.5, 0.6)'s event times) and at random times.
  std::mt19937 rng(45);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 16; ++trial) {
    const Gait gait = trial < 4 ? Gait::Trot(0.5, 0.6) : RandomGait(rng);
    const double shift = trial < 2 ? 0.0 : 4.0 * unit(rng) - 2.0;
    const GaitSchedule reference(gait, shift);
    GaitSchedule reissued(gait, shift);
    const bool on_grid = trial % 2 == 0;
    double t_last = 0.0;
    for (int k = 1; k <= 240; ++k) {
      t_last = on_grid ? k / 30.0 : t_last + 0.066 * unit(rng);
      reissued.ChangeGait(t_last, gait);
    }
    const std::string label = gait.name + (on_grid ? " grid" : " random") + " trial " +
                              std::to_string(trial);
    for (int k = 0; k < 400; ++k) {
      ExpectSameQueries(reissued, reference, -1.0 + (t_last + 2.0) * unit(rng), 1e-9, label);
    }
    for (int k = 0; k <= 240; k += 3) {
      ExpectSameQueries(reissued, reference, k / 30.0, 1e-9, label);
    }
  }
}

TEST(GaitPhasePolicy, ReissuingAGaitEveryMpcStepNeverHoldsAStanceLongerThanItsStance) {
  for (const Gait& gait : {Gait::Trot(0.5, 0.6), Gait::Crawl(0.8, 0.75), Gait::Pronk()}) {
    GaitSchedule schedule(gait, 0.1);
    for (int k = 1; k <= 300; ++k) schedule.ChangeGait(k / 30.0, gait);  // the default policy
    const double stance = gait.duty_factor * gait.period;
    const double swing = gait.period - stance;
    for (int f = 0; f < kNumFeet; ++f) {
      int num_stances = 0;
      for (double touchdown = schedule.NextTouchdown(f, 0.5); touchdown < 9.0;
           touchdown = schedule.NextTouchdown(f, touchdown)) {
        const double liftoff = schedule.NextLiftoff(f, touchdown);
        EXPECT_NEAR(liftoff - touchdown, stance, 1e-9) << gait.name << " foot " << f;
        EXPECT_NEAR(schedule.NextTouchdown(f, liftoff) - liftoff, swing, 1e-9) << gait.name;
        ++num_stances;
      }
      EXPECT_GE(num_stances, static_cast<int>(8.5 / gait.period) - 1) << gait.name << " foot " << f;
    }
  }
}

TEST(GaitPhasePolicy, GaitChangeNeverHoldsAStanceLongerThanTheOldPlusTheNewStance) {
  // The pairs of the scenarios (DESIGN §3), at many switch times over one old period and several
  // phase shifts: a stance that spans the change lasts at most the old gait's stance before it
  // plus the new gait's stance after it, under either policy.
  struct Pair {
    Gait from;
    Gait to;
  };
  const Pair pairs[] = {
      {Gait::Trot(0.5, 0.6), Gait::Crawl(0.8, 0.75)}, {Gait::Trot(0.5, 0.6), Gait::Crawl(1.2, 0.8)},
      {Gait::Crawl(0.8, 0.75), Gait::Trot(0.5, 0.6)}, {Gait::Crawl(1.2, 0.8), Gait::Trot(0.5, 0.6)},
      {Gait::Trot(0.5, 0.6), Gait::Pronk(0.4, 0.5)},  {Gait::Stand(), Gait::Trot(0.5, 0.6)},
  };
  constexpr double kTol = 1e-9;
  int num_spanning = 0;
  for (const Pair& pair : pairs) {
    const double old_stance = pair.from.duty_factor * pair.from.period;
    const double new_stance = pair.to.duty_factor * pair.to.period;
    for (const GaitPhase policy : {GaitPhase::kContinuous, GaitPhase::kRestart}) {
      for (const double shift : {0.0, 0.37, -1.61}) {
        for (int k = 0; k < 97; ++k) {
          // Exactly on the 1/40-period grid for k < 40 (on events), in between otherwise.
          const double t_change = 5.0 + (k < 40 ? k / 40.0 : (k - 40 + 0.5) / 57.0) * pair.from.period;
          GaitSchedule schedule(pair.from, shift);
          schedule.ChangeGait(t_change, pair.to, policy);
          const std::string what = pair.from.name + " -> " + pair.to.name + " at " +
                                   std::to_string(t_change) + " shift " + std::to_string(shift) +
                                   (policy == GaitPhase::kRestart ? " restart" : " continuous");
          for (int f = 0; f < kNumFeet; ++f) {
            const double liftoff = schedule.NextLiftoff(f, t_change);
            if (!(liftoff < schedule.NextTouchdown(f, t_change))) continue;
            // In stance from t_change on: at most the new stance after it, the old one before it.
            EXPECT_LE(liftoff - t_change, new_stance + kTol) << what << " foot " << f;
            if (pair.from.duty_factor < 1.0) {
              EXPECT_LE(t_change - schedule.LastTouchdown(f, t_change), old_stance + kTol) << what;
            }
            ++num_spanning;
          }
          if (pair.from.duty_factor < 1.0) {
            EXPECT_LE(LongestStanceSpanning(schedule, t_change), old_stance + new_stance + kTol) << what;
          }
        }
      }
    }
  }
  EXPECT_GT(num_spanning, 2000);
}

// ------------------------------------------------------------------------------------------------
// Bounded run-time use: Reserve, DropSegmentsBefore

TEST(GaitSchedule, DropSegmentsBeforeLeavesEveryQueryAtOrAfterTheTimeUnchanged) {
  std::mt19937 rng(51);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int num_dropped = 0;
  for (int trial = 0; trial < 40; ++trial) {
    GaitSchedule full(RandomGait(rng), 4.0 * unit(rng) - 2.0);
    std::vector<double> starts;
    double t = 0.0;
    for (int change = 0; change < 8; ++change) {
      t += (change % 3 == 0 ? 0.02 : 0.1) + 1.2 * unit(rng);  // some shorter than a stance
      starts.push_back(t);
      full.ChangeGait(t, trial % 5 == 0 && change % 2 == 0 ? Gait::Stand() : RandomGait(rng),
                      RandomPolicy(rng));
    }
    const double t_end = t + 2.0;
    GaitSchedule dropped = full;
    // Twice, so that dropping composes; at a random time, then at a segment's start exactly.
    double t_drop = 0.0;
    for (const double when : {t * unit(rng), starts[4 + static_cast<std::size_t>(rng() % 4)]}) {
      t_drop = std::max(t_drop, when);
      const std::size_t before = dropped.segments().size();
      dropped.DropSegmentsBefore(t_drop);
      EXPECT_LE(dropped.segments().size(), before);
      ASSERT_FALSE(dropped.segments().empty());
      EXPECT_LE(dropped.segments().front().start_time, std::max(t_drop, 0.0));
      EXPECT_EQ(&dropped.GaitAt(t_drop), &dropped.segments().front().gait);  // in force at t_drop
      num_dropped += static_cast<int>(before - dropped.segments().size());
      const std::string label = "trial " + std::to_string(trial) + " drop " + std::to_string(t_drop);
      ExpectSameQueries(dropped, full, t_drop, 0.0, label);
      for (int k = 0; k < 300; ++k) {
        ExpectSameQueries(dropped, full, t_drop + (t_end - t_drop) * unit(rng), 0.0, label);
      }
      for (const double start : starts) {  // at and just after every later change
        if (start < t_drop) continue;
        ExpectSameQueries(dropped, full, start, 0.0, label);
        ExpectSameQueries(dropped, full, std::nextafter(start, kInf), 0.0, label);
      }
      std::vector<ContactFlags> a;
      std::vector<ContactFlags> b;
      dropped.Sample(t_drop, 0.0137, 500, a);
      full.Sample(t_drop, 0.0137, 500, b);
      EXPECT_EQ(a, b) << label;
      // Event times found by walking back from the end, through the dropped part, too.
      for (int f = 0; f < kNumFeet; ++f) {
        for (double tau = full.LastLiftoff(f, t_end); tau >= t_drop;
             tau = full.LastLiftoff(f, std::nextafter(tau, -kInf))) {
          ExpectSameQueries(dropped, full, tau, 0.0, label);
        }
      }
    }
    // Later changes apply to both alike.
    const Gait gait = RandomGait(rng);
    const GaitPhase policy = RandomPolicy(rng);
    full.ChangeGait(t + 0.5, gait, policy);
    dropped.ChangeGait(t + 0.5, gait, policy);
    for (int k = 0; k < 100; ++k) {
      ExpectSameQueries(dropped, full, t_drop + (t_end - t_drop) * unit(rng), 0.0, "after change");
    }
  }
  EXPECT_GT(num_dropped, 150);
  // Nothing to drop before the first start; NaN is rejected and changes nothing.
  GaitSchedule schedule(Gait::Trot());
  schedule.ChangeGait(1.0, Gait::Crawl());
  schedule.DropSegmentsBefore(0.5);
  schedule.DropSegmentsBefore(-kInf);
  EXPECT_EQ(schedule.segments().size(), 2u);
  EXPECT_NE(ThrownMessage([&] { schedule.DropSegmentsBefore(std::numeric_limits<double>::quiet_NaN()); })
                .find("NaN"),
            std::string::npos);
  EXPECT_EQ(schedule.segments().size(), 2u);
  schedule.DropSegmentsBefore(kInf);  // the last segment is in force at +inf
  ASSERT_EQ(schedule.segments().size(), 1u);
  EXPECT_EQ(schedule.segments().front().gait.name, "crawl");
}

TEST(GaitSchedule, ChangeGaitAndDropSegmentsBeforeDoNotAllocateAfterReserve) {
  CARAVAN_REQUIRE_ALLOCATION_COUNTING();
  GaitSchedule schedule(Gait::Trot(), 0.2);
  constexpr std::size_t kCapacity = 4;
  schedule.Reserve(kCapacity);
  const Gait gaits[] = {Gait::Crawl(0.8, 0.75), Gait::Trot(0.5, 0.6), Gait::Stand(), Gait::Pronk()};
  const long before_probe = caravan::testing::AllocationCount();
  static std::vector<int> probe;  // escapes, so the compiler cannot elide the allocation
  probe.assign(100, 1);
  ASSERT_GT(caravan::testing::AllocationCount(), before_probe);  // the counter works

  const long before = caravan::testing::AllocationCount();
  double t = 0.0;
  double sum = 0.0;
  std::size_t most_segments = 0;
  for (int step = 0; step < 1000; ++step) {
    t += 0.05 + 0.01 * (step % 7);
    schedule.ChangeGait(t, gaits[step % 4], step % 3 == 0 ? GaitPhase::kRestart : GaitPhase::kContinuous);
    if (step % 5 == 0) schedule.ChangeGait(t, gaits[(step + 1) % 4]);  // a replacement
    most_segments = std::max(most_segments, schedule.segments().size());
    schedule.DropSegmentsBefore(t - 0.1);  // keeps the segments in force over the last 0.1 s
    sum += std::atan(schedule.LastTouchdown(step % 4, t)) + schedule.PhaseAt(t);
  }
  EXPECT_EQ(caravan::testing::AllocationCount(), before);
  EXPECT_LE(most_segments, kCapacity);
  EXPECT_EQ(schedule.segments().capacity(), kCapacity);
  EXPECT_TRUE(std::isfinite(sum));
}

// ------------------------------------------------------------------------------------------------
// Liftoff and touchdown events against brute-force sampling

/// A flag change of one foot found between two grid samples: the event is in (lo, hi].
struct BruteEvent {
  double lo;
  double hi;
  bool touchdown;
};

std::vector<BruteEvent> BruteForceEvents(const GaitSchedule& schedule, int foot, double t_begin,
                                         int num_steps, double h) {
  std::vector<BruteEvent> events;
  bool previous = schedule.ContactsAt(t_begin)[static_cast<std::size_t>(foot)];
  for (int i = 1; i <= num_steps; ++i) {
    const bool current = schedule.ContactsAt(t_begin + i * h)[static_cast<std::size_t>(foot)];
    if (current != previous) events.push_back({t_begin + (i - 1) * h, t_begin + i * h, current});
    previous = current;
  }
  return events;
}

/// Checks every event query against flag transitions found by sampling [t_begin, t_end] with step h.
/// `num_events` receives the number of brute-force events (so callers can insist the check was not
/// vacuous).
void ExpectEventsMatchBruteForce(const GaitSchedule& schedule, double t_begin, double t_end,
                                 double h, const std::string& label, int& num_events) {
  constexpr double kTol = 1e-9;
  const int num_steps = static_cast<int>(std::ceil((t_end - t_begin) / h));
  t_end = t_begin + num_steps * h;
  num_events = 0;
  for (int foot = 0; foot < kNumFeet; ++foot) {
    const std::vector<BruteEvent> all = BruteForceEvents(schedule, foot, t_begin, num_steps, h);
    num_events += static_cast<int>(all.size());
    for (const bool touchdown : {false, true}) {
      const std::string what = label + " foot " + kFootNames[static_cast<std::size_t>(foot)] +
                               (touchdown ? " touchdown" : " liftoff");
      std::vector<BruteEvent> brute;
      std::copy_if(all.begin(), all.end(), std::back_inserter(brute),
                   [&](const BruteEvent& e) { return e.touchdown == touchdown; });
      const auto next = [&](double t) {
        return touchdown ? schedule.NextTouchdown(foot, t) : schedule.NextLiftoff(foot, t);
      };
      const auto last = [&](double t) {
        return touchdown ? schedule.LastTouchdown(foot, t) : schedule.LastLiftoff(foot, t);
      };
      // Forward chain of Next* from t_begin visits exactly the brute-force events, in order.
      std::vector<double> forward;
      for (double tau = next(t_begin); tau <= t_end; tau = next(tau)) {
        forward.push_back(tau);
        ASSERT_LT(forward.size(), brute.size() + 2) << what;
      }
      ASSERT_EQ(forward.size(), brute.size()) << what;
      for (std::size_t j = 0; j < brute.size(); ++j) {
        EXPECT_GT(forward[j], brute[j].lo - kTol) << what << " #" << j;
        EXPECT_LE(forward[j], brute[j].hi + kTol) << what << " #" << j;
      }
      // Backward chain of Last* from t_end does too.
      std::vector<double> backward;
      for (double tau = last(t_end); tau > t_begin; tau = last(std::nextafter(tau, -kInf))) {
        backward.push_back(tau);
        ASSERT_LT(backward.size(), brute.size() + 2) << what;
      }
      std::reverse(backward.begin(), backward.end());
      ASSERT_EQ(backward.size(), brute.size()) << what;
      for (std::size_t j = 0; j < brute.size(); ++j) EXPECT_NEAR(backward[j], forward[j], kTol) << what;
      // Queries at grid times: Next* is the first event after, Last* the last at or before.
      for (int i = 0; i <= num_steps; i += 7) {
        const double q = t_begin + i * h;
        const auto after = std::find_if(brute.begin(), brute.end(),
                                        [&](const BruteEvent& e) { return e.lo >= q; });
        const double tau_next = next(q);
        if (after == brute.end()) {
          EXPECT_GT(tau_next, t_end - kTol) << what << " q " << q;
        } else {
          EXPECT_GT(tau_next, after->lo - kTol) << what << " q " << q;
          EXPECT_LE(tau_next, after->hi + kTol) << what << " q " << q;
        }
        const auto before = std::find_if(brute.rbegin(), brute.rend(),
                                         [&](const BruteEvent& e) { return e.hi <= q; });
        const double tau_last = last(q);
        if (before == brute.rend()) {
          EXPECT_LE(tau_last, t_begin + kTol) << what << " q " << q;
        } else {
          EXPECT_GT(tau_last, before->lo - kTol) << what << " q " << q;
          EXPECT_LE(tau_last, before->hi + kTol) << what << " q " << q;
        }
      }
    }
  }
}

TEST(GaitEvents, EventsMatchBruteForceFlagTransitionsForEveryBuiltinWithPhaseShift) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> shift(-2.0, 2.0);
  for (const Gait& gait : Builtins()) {
    const GaitSchedule schedule(gait, shift(rng));
    int n = 0;
    ASSERT_NO_FATAL_FAILURE(ExpectEventsMatchBruteForce(schedule, -2.0, 4.0, 2e-4, gait.name, n));
    if (gait.duty_factor < 1.0) {
      EXPECT_GT(n, 20) << gait.name;
    }
  }
}

TEST(GaitEvents, EventsMatchBruteForceAcrossGaitChangesAtArbitraryTimes) {
  std::mt19937 rng(32);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::vector<Gait> builtins = Builtins();
  const auto random_gait = [&] {
    Gait gait = builtins[static_cast<std::size_t>(rng() % builtins.size())];
    if (gait.duty_factor < 1.0) {
      gait.period = 0.3 + 0.7 * unit(rng);
      gait.duty_factor = 0.3 + 0.65 * unit(rng);
    }
    return gait;
  };
  for (int trial = 0; trial < 12; ++trial) {
    GaitSchedule schedule(random_gait(), 4.0 * unit(rng) - 2.0);
    double t = 0.0;
    for (int change = 0; change < 5; ++change) {
      t += 0.2 + 1.5 * unit(rng);
      schedule.ChangeGait(t, random_gait(), rng() % 2 ? GaitPhase::kContinuous : GaitPhase::kRestart);
    }
    int n = 0;
    ASSERT_NO_FATAL_FAILURE(ExpectEventsMatchBruteForce(schedule, -1.0, t + 1.5, 2e-4,
                                                        "trial " + std::to_string(trial), n));
    EXPECT_GT(n, 0);
  }
}

TEST(GaitEvents, EventQueriesAgreeAtTheEventTimesThemselves) {
  // Next* is strictly after, Last* at or before: at an event time and one ulp before it, the
  // queries must find that same event (and only it), however the phase rounds.
  std::mt19937 rng(33);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int num_checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Gait gait = Gait::Trot(0.2 + unit(rng), 0.2 + 0.7 * unit(rng));
    for (double& o : gait.phase_offset) o = unit(rng);
    GaitSchedule schedule(gait, 10.0 * unit(rng) - 5.0);
    const double t_change = 500.0 * unit(rng);
    schedule.ChangeGait(t_change, Gait::Crawl(0.5 + unit(rng), 0.8),
                        trial % 2 ? GaitPhase::kContinuous : GaitPhase::kRestart);
    for (const double t_start : {-300.0 * unit(rng), t_change - 3.0, t_change + 700.0 * unit(rng)}) {
      for (int foot = 0; foot < kNumFeet; ++foot) {
        double tau = t_start;
        for (int k = 0; k < 6; ++k) {
          for (const bool touchdown : {false, true}) {
            const auto next = [&](double t) {
              return touchdown ? schedule.NextTouchdown(foot, t) : schedule.NextLiftoff(foot, t);
            };
            const auto last = [&](double t) {
              return touchdown ? schedule.LastTouchdown(foot, t) : schedule.LastLiftoff(foot, t);
            };
            const double event = next(tau);
            ASSERT_GT(event, tau);
            const double just_before = std::nextafter(event, -kInf);
            EXPECT_EQ(next(just_before), event) << "trial " << trial;
            EXPECT_EQ(last(event), event) << "trial " << trial;
            EXPECT_LT(last(just_before), event) << "trial " << trial;
            EXPECT_GT(next(event), event) << "trial " << trial;
            ++num_checked;
          }
          tau = schedule.NextLiftoff(foot, tau);
        }
      }
    }
  }
  EXPECT_GT(num_checked, 1000);
}

TEST(GaitEvents, SwingFootTouchesDownAtChangeFromTrotToStand) {
  // Trot, period 0.5, duty 0.6: LF/RH stance on phases [0, 0.6), RF/LH on [0.5, 1.1).
  GaitSchedule schedule(Gait::Trot(0.5, 0.6));
  const double t_change = 1.37;  // phase 2.74: LF, RH in swing; RF, LH in stance
  schedule.ChangeGait(t_change, Gait::Stand());
  ASSERT_FALSE(schedule.ContactsAt(t_change - 1e-9)[kLF]);
  ASSERT_TRUE(schedule.ContactsAt(t_change)[kLF]);
  for (const int f : {kLF, kRH}) {
    EXPECT_EQ(schedule.NextTouchdown(f, t_change - 0.05), t_change);
    EXPECT_EQ(schedule.NextTouchdown(f, t_change), kInf);
    EXPECT_EQ(schedule.NextLiftoff(f, t_change - 0.05), kInf);
    EXPECT_EQ(schedule.LastTouchdown(f, t_change), t_change);
    EXPECT_EQ(schedule.LastTouchdown(f, t_change + 10.0), t_change);
    EXPECT_NEAR(schedule.LastTouchdown(f, t_change - 1e-9), 1.0, 1e-12);   // phase 2
    EXPECT_NEAR(schedule.LastLiftoff(f, t_change + 10.0), 1.3, 1e-12);     // phase 2.6
  }
  for (const int f : {kRF, kLH}) {  // in stance at the change: it never ends
    EXPECT_EQ(schedule.NextLiftoff(f, t_change - 0.05), kInf);
    EXPECT_EQ(schedule.NextTouchdown(f, t_change - 0.05), kInf);
    EXPECT_NEAR(schedule.LastTouchdown(f, t_change + 10.0), 1.25, 1e-12);  // phase 2.5
    EXPECT_NEAR(schedule.LastLiftoff(f, t_change + 10.0), 1.05, 1e-12);    // phase 2.1
  }
}

TEST(GaitEvents, EventCoincidingWithAGaitChangeIsReportedAtTheChange) {
  // Exactly representable times and phases, so that the change falls exactly on an event.
  GaitSchedule to_stand(Gait::Trot(0.5, 0.75));
  to_stand.ChangeGait(1.0, Gait::Stand());  // LF would touch down at 1.0 (phase 2) anyway
  ASSERT_FALSE(to_stand.ContactsAt(std::nextafter(1.0, 0.0))[kLF]);
  EXPECT_EQ(to_stand.NextTouchdown(kLF, 0.9), 1.0);
  EXPECT_EQ(to_stand.NextTouchdown(kLF, 1.0), kInf);
  EXPECT_EQ(to_stand.LastTouchdown(kLF, 1.0), 1.0);
  EXPECT_EQ(to_stand.LastTouchdown(kLF, std::nextafter(1.0, 0.0)), 0.5);
  EXPECT_EQ(to_stand.NextLiftoff(kLF, 0.9), kInf);

  Gait all_swing_first = Gait::Pronk(0.5, 0.5);
  all_swing_first.phase_offset = {0.5, 0.5, 0.5, 0.5};  // every foot in swing at phase 0
  GaitSchedule to_swing(Gait::Trot(0.5, 0.75));
  // LF would lift off at 1.375 (phase 2.75) anyway.
  to_swing.ChangeGait(1.375, all_swing_first, GaitPhase::kRestart);
  ASSERT_TRUE(to_swing.ContactsAt(std::nextafter(1.375, 0.0))[kLF]);
  ASSERT_FALSE(to_swing.ContactsAt(1.375)[kLF]);
  EXPECT_EQ(to_swing.NextLiftoff(kLF, 1.2), 1.375);
  EXPECT_EQ(to_swing.NextLiftoff(kLF, 1.375), 1.875);
  EXPECT_EQ(to_swing.NextTouchdown(kLF, 1.375), 1.625);
  EXPECT_EQ(to_swing.LastLiftoff(kLF, 1.375), 1.375);
  EXPECT_EQ(to_swing.LastLiftoff(kLF, 1.5), 1.375);
  EXPECT_EQ(to_swing.LastLiftoff(kLF, std::nextafter(1.375, 0.0)), 0.875);
  // RF (offset 0.5) was in stance since phase 2.5 (1.25): it lifts off at the change too.
  EXPECT_EQ(to_swing.NextLiftoff(kRF, 1.3), 1.375);
  EXPECT_EQ(to_swing.LastTouchdown(kRF, 1.5), 1.25);
  for (const GaitSchedule* schedule : {&to_stand, &to_swing}) {
    int n = 0;
    ASSERT_NO_FATAL_FAILURE(ExpectEventsMatchBruteForce(*schedule, -1.0, 3.0, 1e-4, "aligned", n));
    EXPECT_GT(n, 10);
  }
}

TEST(GaitEvents, FeetInSwingLiftOffAtChangeFromStandToTrot) {
  GaitSchedule schedule(Gait::Stand(), 0.7);
  // Phase 0.7 (the phase shift) at the change: LF, RH in swing.
  schedule.ChangeGait(2.0, Gait::Trot(0.5, 0.6), GaitPhase::kRestart);
  for (const int f : {kLF, kRH}) {
    EXPECT_EQ(schedule.NextLiftoff(f, 1.0), 2.0);
    EXPECT_EQ(schedule.LastLiftoff(f, 2.0), 2.0);
    EXPECT_EQ(schedule.LastLiftoff(f, std::nextafter(2.0, 0.0)), -kInf);
    EXPECT_EQ(schedule.LastTouchdown(f, 2.0), -kInf);
    EXPECT_NEAR(schedule.NextTouchdown(f, 1.0), 2.15, 1e-12);  // phase 1
    EXPECT_NEAR(schedule.NextLiftoff(f, 2.0), 2.45, 1e-12);    // phase 1.6
  }
  for (const int f : {kRF, kLH}) {
    EXPECT_NEAR(schedule.NextLiftoff(f, 1.0), 2.2, 1e-12);    // phase 1.1
    EXPECT_NEAR(schedule.NextTouchdown(f, 1.0), 2.4, 1e-12);  // phase 1.5
    EXPECT_EQ(schedule.LastTouchdown(f, 2.1), -kInf);
  }
}

}  // namespace
}  // namespace caravan
