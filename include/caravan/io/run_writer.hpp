#pragma once
/// The run folder (issue 4): config.json (the fully resolved scenario), trajectory.csv (one row per
/// plant step), mpc.csv (one row per MPC step) and summary.json. Numbers are written with a fixed,
/// locale-independent format (std::to_chars, 9 significant digits), so that a deterministic run gives
/// byte-identical files.
#include <cstdio>
#include <string>
#include <vector>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// Column names of trajectory.csv for a configuration, in order: `t`; payload.{p,q,v,w}.*;
/// payload.ref.p.{x,y,z}, payload.ref.yaw; per robot<i>: robot<i>.{p,q,v,w}.*, per foot
/// robot<i>.<foot>.contact, .p.*, .f.*; robot<i>.hand.f.*, .hand.tau.*; then <body>.disturbance.f.*,
/// .tau.* for every body under a scripted disturbance. Positions and forces in the world frame, w in
/// the body frame, q as w, x, y, z; hand wrench acting on the robot.
std::vector<std::string> TrajectoryColumns(const SimulationConfig& config);
/// Column names of mpc.csv: t, status, iterations, cost, merit, step_norm, alpha, viol.<kind> per
/// ConstraintKind, time.{derivatives,qp,line_search,total,wall}_ms, used_previous_plan, then per robot
/// and foot robot<i>.<foot>.foothold.{t,x,y,z} (nan when no touchdown lies in the horizon).
std::vector<std::string> MpcColumns(const SimulationConfig& config);

/// summary.json for a finished (or failed, or interrupted) run.
std::string SummaryToJson(const Scenario& scenario, const RunSummary& summary);

/// "<root>/<name>-<YYYYmmdd-HHMMSS>" (local time), with "-2", "-3", ... appended if it exists.
std::string DefaultRunDirectory(const std::string& scenario_name, const std::string& root = "runs");

/// Writes the run folder while the loop runs. Rows are formatted into preallocated buffers (no
/// allocation per step) and flushed every `flush_every` plant rows, so an interrupted run keeps what
/// it wrote.
class RunWriter : public RunObserver {
 public:
  /// `run_dir` must exist; writes config.json and the CSV headers. Throws std::runtime_error naming
  /// the file when one cannot be written.
  RunWriter(std::string run_dir, const Scenario& scenario, long flush_every = 500);
  ~RunWriter() override;
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  void OnMpcStep(const MpcStepView& view) override;
  void OnPlantStep(const PlantStepView& view) override;

  void Flush();
  /// Flushes and closes the CSVs and writes summary.json.
  void Finish(const RunSummary& summary);
  const std::string& run_dir() const { return run_dir_; }

 private:
  void Put(double v);
  void PutText(const char* s);
  void EndRow(std::FILE* file);

  std::string run_dir_;
  Scenario scenario_;
  long flush_every_;
  long rows_ = 0;
  std::FILE* trajectory_ = nullptr;
  std::FILE* mpc_ = nullptr;
  std::vector<int> disturbed_bodies_;
  std::vector<char> row_;  ///< the row being formatted
  size_t row_size_ = 0;
  bool first_in_row_ = true;
};

}  // namespace caravan
