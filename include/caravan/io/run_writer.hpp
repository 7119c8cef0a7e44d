#pragma once
/// The run folder (issue 4): config.json (the fully resolved scenario), trajectory.csv (one row per
/// plant step), mpc.csv (one row per MPC step) and summary.json. Numbers are written with a fixed,
/// locale-independent format (std::to_chars, 9 significant digits), so that a deterministic run gives
/// byte-identical files.
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// Column names of trajectory.csv for a configuration, in order: `t`; `payload.{p,q,v,w}.*`;
/// `payload.ref.p.{x,y,z}`, `payload.ref.yaw`; per robot i: `robot<i>.{p,q,v,w}.*`, per foot
/// `robot<i>.<foot>.contact`, `.p.*`, `.f.*`; `robot<i>.hand.f.*`, `.hand.tau.*`; then
/// `<body>.disturbance.f.*`,
/// `.tau.*` for every body under a scripted disturbance. Positions and forces in the world frame, w in
/// the body frame, q as w, x, y, z; hand wrench acting on the robot. Columns added since are appended
/// after these (never renamed or reordered): for plant "mujoco" per robot `robot<i>.<joint>.q`, `.tau`
/// (URDF joint names), `robot<i>.grasp.error`, `robot<i>.<foot>.planned_contact`; then
/// `friction_removed.window`, `swing_force.window` [N s]; with payload estimation
/// `payload.estimate.{mass, com.x, com.y, com.z, mass_std}`; with the disturbance observer
/// `payload.external_force.*` and `robot<i>.external_force.*` [N].
std::vector<std::string> TrajectoryColumns(const SimulationConfig& config);
/// Column names of mpc.csv: t, status, iterations, cost, merit, step_norm, alpha, `viol.<kind>` per
/// ConstraintKind, `time.{derivatives,qp,line_search,total,wall}_ms`, used_previous_plan, then per robot
/// and foot `robot<i>.<foot>.foothold.{t,x,y,z}` (nan when no touchdown lies in the horizon); then the
/// constraint kinds added since the first release (viol.actuator), extra_iterations and over_tolerance
/// (the first kind over its tolerance, empty when none), refinements.
std::vector<std::string> MpcColumns(const SimulationConfig& config);

/// An output file of the run folder could not be written (disk full, quota, I/O error). The message
/// is one line naming the file and the OS error: "cannot write <path>: <strerror>".
class RunWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The files Caravan writes into a run folder: config.json, trajectory.csv, mpc.csv, summary.json,
/// replay.html, fig5.svg (each also written as "<name>.tmp" before a rename). `caravan run
/// --overwrite` removes these, and only these, from an existing folder.
const std::vector<std::string>& RunFileNames();

/// What the run folder's files hold, for summary.json: rows known to be on disk (flushed without an
/// error) in trajectory.csv and mpc.csv, and the first write error ("" when none).
struct RunFiles {
  long trajectory_rows = -1;  ///< -1: not stated
  /// Rows of mpc.csv known to be on disk; -1: not stated.
  long mpc_rows = -1;
  /// The first write error's message, "" when none.
  std::string io_error;
};

/// summary.json for a finished (or failed, or interrupted) run. With `files.trajectory_rows >= 0`
/// it has "rows": {"trajectory": N, "mpc": M}; with a write error the outcome is "io_error" and
/// "io_error" holds the message.
std::string SummaryToJson(const Scenario& scenario, const RunSummary& summary, const RunFiles& files = {});
/// The summary.json written when the run starts: outcome "running", no rows yet. A folder whose
/// summary still says so was not finished (killed, or still running).
std::string RunningSummaryToJson(const Scenario& scenario);

/// Why `run_dir` does not hold a finished run, "" when it does: summary.json missing, not JSON, or
/// with outcome "running" (the run was killed, or is going on) or "io_error", or trajectory.csv /
/// mpc.csv with another number of complete rows than summary.json states. (A summary without
/// "rows", from before they were stated, is taken as it is.)
std::string UnfinishedRunReason(const std::string& run_dir);

/// "<root>/<name>-<YYYYmmdd-HHMMSS>" (local time), with "-2", "-3", ... appended if it exists.
std::string DefaultRunDirectory(const std::string& scenario_name, const std::string& root = "runs");

/// Writes the run folder while the loop runs. Rows are formatted into preallocated buffers (no
/// allocation per step) and flushed every `flush_every` plant rows, so an interrupted run keeps what
/// it wrote. Every write is checked: the first failure is kept (failed(), error()), no more rows are
/// written after it, and StopRequested() turns true so the loop ends; Finish() then states it in
/// summary.json.
class RunWriter : public RunObserver {
 public:
  /// `run_dir` must exist; writes config.json, a "running" summary.json (atomically) and the CSV
  /// headers. Throws RunWriteError naming the file when one cannot be written. With `write_rows`
  /// false (`caravan run --summary-only`) there are no CSVs: only config.json and summary.json, whose
  /// "rows" are then not stated.
  RunWriter(std::string run_dir, const Scenario& scenario, long flush_every = 500, bool write_rows = true);
  ~RunWriter() override;
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  /// Formats one mpc.csv row (no allocation).
  void OnMpcStep(const MpcStepView& view) override;
  /// Formats one trajectory.csv row (no allocation) and flushes every flush_every rows.
  void OnPlantStep(const PlantStepView& view) override;

  bool StopRequested() override { return failed(); }

  /// Flushes both CSVs now (a failure is kept as for a row).
  void Flush();
  /// Flushes, syncs and closes the CSVs and replaces summary.json (atomically) by the final one,
  /// which states the rows on disk and, after a write error, outcome "io_error". Throws
  /// RunWriteError when summary.json itself cannot be written.
  void Finish(const RunSummary& summary);
  /// The run folder written into.
  const std::string& run_dir() const { return run_dir_; }

  /// A write the run makes beside these files failed (`caravan run --export-qp`), with `message` in the
  /// form "cannot write <path>: <strerror>": kept as a failed write of the run folder (the first one
  /// counts), so StopRequested() turns true and Finish() states it in summary.json.
  void ReportWriteError(const std::string& message);

  /// True after a write to trajectory.csv or mpc.csv (or one reported) failed; error() is its one-line
  /// message.
  bool failed() const { return !error_.empty(); }
  /// The first write error, "cannot write PATH: STRERROR"; "" when none.
  const std::string& error() const { return error_; }
  /// Rows known to be on disk: flushed without an error.
  long trajectory_rows() const { return trajectory_flushed_; }
  /// Rows of mpc.csv known to be on disk.
  long mpc_rows() const { return mpc_flushed_; }

 private:
  void Put(double v);
  void PutText(const char* s);
  void EndRow(std::FILE* file, const std::string& path, long& rows, bool& file_failed);
  void Fail(const std::string& path, int err, bool& file_failed);
  bool FlushFile(std::FILE* file, const std::string& path, bool& file_failed);

  std::string run_dir_;
  Scenario scenario_;
  long flush_every_;
  bool write_rows_;
  long rows_ = 0;
  std::FILE* trajectory_ = nullptr;
  std::FILE* mpc_ = nullptr;
  std::string trajectory_path_, mpc_path_;
  long trajectory_written_ = 0, mpc_written_ = 0;  ///< rows handed to stdio
  long trajectory_flushed_ = 0, mpc_flushed_ = 0;  ///< rows flushed without an error
  bool trajectory_failed_ = false, mpc_failed_ = false;  ///< no more writes to a file after its error
  std::string error_;
  std::vector<int> disturbed_bodies_;
  std::vector<char> row_;  ///< the row being formatted
  size_t row_size_ = 0;
  bool first_in_row_ = true;
};

}  // namespace caravan
