#pragma once
/// Randomized robustness sweeps (issue 10, item 6): `caravan sweep`. A sweep is N trials of one
/// scenario, each with one random push (body, magnitude, horizontal direction, start, duration) in place
/// of the scenario's disturbances and, when asked, a random payload mass error and ground friction of
/// the plant. Trial i's parameters depend only on (seed, i).
///
/// A sweep folder holds sweep.json (the ranges and every trial's parameters), trials/NNNN/scenario.yaml
/// (a scenario file `caravan run` loads), tasks.txt (one shell command per trial, relative to the
/// folder), slurm.sh (an array job running line $SLURM_ARRAY_TASK_ID of tasks.txt) and, once the trials
/// ran (trials/NNNN/run/summary.json), trials.csv and survival_<param>.svg. Local mode is emit, run the
/// tasks here, collect; --emit and --collect are the two halves for other machines.
#include <csignal>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "caravan/io/scenario.hpp"

namespace caravan {

/// A parameter's range [lo, hi]; lo == hi: fixed.
struct SweepRange {
  /// Lower end.
  double lo = 0.0;
  /// Upper end (>= lo).
  double hi = 0.0;
  /// True when lo == hi.
  bool Fixed() const { return lo == hi; }
};

/// The command line's text per parameter, "" for the default. A range is "LO:HI", a fixed value "V";
/// push_body is a comma-separated list of `payload` | `robot<i>`.
struct SweepArgs {
  /// --trials: how many trials.
  long trials = 64;
  /// --seed.
  std::uint64_t seed = 1;
  ///@{
  /// --push-magnitude [N], --push-direction [deg], --push-start [s], --push-duration [s], --push-body,
  /// --mass-error, --friction, as typed ("" for the default).
  std::string push_magnitude, push_direction, push_start, push_duration, push_body, mass_error, friction;
  ///@}
};

/// The resolved ranges of a sweep.
struct SweepSpec {
  /// Number of trials.
  long trials = 0;
  /// The sweep's seed.
  std::uint64_t seed = 0;
  SweepRange push_magnitude;             ///< [N]
  SweepRange push_direction;             ///< [deg], 0 = +x, 90 = +y, in the horizontal plane
  SweepRange push_start;                 ///< [s]
  SweepRange push_duration;              ///< [s]
  std::vector<std::string> push_bodies;  ///< chosen uniformly
  SweepRange mass_error;                 ///< plant payload mass / controller's payload mass - 1
  SweepRange friction;                   ///< the plant's mu (plant.mu)
  bool set_mass = false;                 ///< --mass-error given: the trials set mismatch.payload_mass
  bool set_friction = false;             ///< --friction given: the trials set plant.mu
};

/// One trial's parameters.
struct SweepTrial {
  /// 0-based trial number (the NNNN of trials/NNNN).
  long index = 0;
  std::uint64_t seed = 0;  ///< the generator's seed, from (sweep seed, index)
  /// The body name ("payload", "robot1", ...) of the pushed body (BodyName).
  std::string push_body;
  ///@{
  /// The push: magnitude [N], horizontal direction [deg] (0 = +x, 90 = +y), start [s], duration [s].
  double push_magnitude = 0.0, push_direction = 0.0, push_start = 0.0, push_duration = 0.0;
  ///@}
  ///@{
  /// The plant's payload mass error (plant mass / controller's - 1) and friction coefficient mu.
  double mass_error = 0.0, friction = 0.0;
  ///@}
};

/// The ranges of `args` for `scenario`, defaults filled in from it: push magnitude 0:400 N, direction
/// 0:360 deg, start over one gait period of robot 1 from the scenario's first disturbance (else from 40 %
/// of the duration), duration the first disturbance's (else 0.8 s), every robot; mass error and friction
/// fixed at the scenario's. "" on success, else a message naming the option and the value.
std::string ResolveSweepSpec(const SweepArgs& args, const Scenario& scenario, SweepSpec* spec);

/// The 64-bit seed of trial `index` of a sweep seeded `seed` (SplitMix64 of both).
std::uint64_t TrialSeed(std::uint64_t seed, long index);
/// Trial `index`: std::mt19937_64 seeded with TrialSeed, one draw per parameter in a fixed order
/// (body, magnitude, direction, start, duration, mass error, friction) whether it is fixed or not, so
/// fixing one parameter leaves the others' values as they were. Uniforms are built from the raw 64-bit
/// output (the top 53 bits), so they are the same with every standard library.
SweepTrial SampleTrial(const SweepSpec& spec, long index);

/// The trial's scenario YAML: `scenario_yaml` (the file's text) with its disturbances replaced by the
/// push and, when set in `spec`, mismatch.payload_mass = (1 + mass_error) payload.mass and plant.mu.
std::string TrialScenarioYaml(const std::string& scenario_yaml, const Scenario& scenario, const SweepSpec& spec,
                              const SweepTrial& trial);

/// Writes the sweep folder `dir` (created; it must not exist or be empty): sweep.json, every
/// trials/NNNN/scenario.yaml (each loaded back and validated first: nothing is written when one
/// fails), tasks.txt with `caravan_path` quoted for the shell, and slurm.sh. "" on success, else the
/// message.
std::string EmitSweep(const std::string& dir, const std::string& scenario_yaml, const Scenario& scenario,
                      const SweepSpec& spec, const std::string& caravan_path);

/// Progress of RunSweepTasks: trials finished (whatever the outcome), of total, running now.
using SweepProgress = std::function<void(long finished, long total, long running)>;

/// Runs the lines of dir/tasks.txt with /bin/sh in `dir`, `jobs` at a time, each in its own process
/// group (a terminal's Ctrl-C does not reach them). Once `*stop` >= 1 no more are started; at >= 2 the
/// running ones get SIGINT (they stop and write their summary). Returns the tasks started.
long RunSweepTasks(const std::string& dir, int jobs, const volatile std::sig_atomic_t* stop,
                   const SweepProgress& progress);

/// One row of trials.csv.
struct SweepResult {
  /// The trial's parameters.
  SweepTrial trial;
  /// completed | failed | interrupted | io_error (the run's summary.json), not_run (no summary.json),
  /// unfinished (summary.json still says running: killed), bad_summary (not readable).
  std::string outcome;
  ///@{
  /// The fatal check (FailureCheck's ToString) and the body it fired on (BodyName); "" without a failure.
  std::string failure_check, failure_body;
  ///@}
  double failure_time = 0.0;  ///< NaN without a failure
  ///@{
  /// The run's summary.json: simulated time [s], payload max displacement [m], position error max and rms
  /// [m], yaw error max [rad], mean velocity error [m/s].
  double simulated_time = 0.0, payload_max_displacement = 0.0, position_error_max = 0.0, position_error_rms = 0.0,
         yaw_error_max = 0.0, velocity_error_mean = 0.0;
  ///@}
  /// True when the run finished (completed or failed), i.e. it counts for survival.
  bool Finished() const { return outcome == "completed" || outcome == "failed"; }
  /// True when the run completed (no fatal failure).
  bool Survived() const { return outcome == "completed"; }
};

/// What CollectSweep reads: the ranges, the scenario's name and one row per trial.
struct SweepTable {
  /// The sweep's ranges and seed (from sweep.json).
  SweepSpec spec;
  std::string scenario;  ///< the scenario's name
  /// One per trial, in index order.
  std::vector<SweepResult> rows;
};

/// Reads dir/sweep.json and each trial's run/summary.json. Empty on error, with the message in `error`.
std::optional<SweepTable> CollectSweep(const std::string& dir, std::string* error);

/// trials.csv: index, seed, push_body, push_magnitude_N, push_direction_deg, push_start_s,
/// push_duration_s, mass_error, friction, outcome, survived (1, 0, empty when not finished),
/// failure_check, failure_body, failure_time_s, simulated_time_s, payload_max_displacement_m,
/// position_error_max_m, position_error_rms_m, yaw_error_max_rad, velocity_error_mean_mps. Numbers
/// in the shortest form that reads back exactly.
std::string SweepTableCsv(const SweepTable& table);

/// Survival of the finished trials whose value lies in [lo, hi) (the last bin includes hi).
struct SurvivalBin {
  ///@{
  /// The bin's value range [lo, hi) (the last bin includes hi), in the parameter's units.
  double lo = 0.0, hi = 0.0;
  ///@}
  std::string label;  ///< "lo-hi", or the category
  ///@{
  /// Finished trials in the bin, and those that survived.
  long trials = 0, survived = 0;
  ///@}
};
/// `bins` equal bins over [lo, hi] of the finished rows' `value`.
std::vector<SurvivalBin> SurvivalByValue(const std::vector<double>& value, const std::vector<bool>& survived,
                                         double lo, double hi, int bins);
/// The largest value m among the trials such that, of the trials with value <= m, at least `rate`
/// survived; empty when there is none (e.g. the smallest one failed and none after recovers the rate).
std::optional<double> LargestValueSurvivedAtRate(const std::vector<double>& value, const std::vector<bool>& survived,
                                                 double rate);

/// The parameters the sweep varies ("push_magnitude", ... , "push_body"), in trials.csv's order.
std::vector<std::string> VariedParameters(const SweepSpec& spec);
/// survival_<param>.svg for a varied parameter.
std::string SurvivalSvg(const SweepTable& table, const std::string& param);
/// The text summary: trials finished and missing, survival overall and per push-magnitude bin, and
/// the largest push magnitude survived in >= 95 % of the trials at or below it.
std::string SweepSummaryText(const SweepTable& table);
/// Writes trials.csv and the SVGs into `dir`. "" on success, else the message.
std::string WriteSweepOutputs(const std::string& dir, const SweepTable& table);

}  // namespace caravan
