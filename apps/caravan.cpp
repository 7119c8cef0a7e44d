// The command-line tool: parse arguments, load, run, write. No algorithm code lives here.
//
//   caravan run [SCENARIO.yaml | config.json] [--out DIR [--overwrite]]   closed-loop run into a run folder
//   caravan replay RUN_DIR [--partial]                       (re)writes the run's HTML replay
//   caravan schema                                           prints the scenario reference (docs/scenario.md)
//   caravan sweep [SCENARIO] --out DIR | --emit DIR [params]  randomized push trials (local, or tasks to run elsewhere)
//   caravan sweep --collect DIR                              trials.csv and survival plots of a sweep folder
//
// Exit codes: 0 completed, 1 failed run (or replay error), 2 bad input (nothing written; also a
// non-empty --out without --overwrite, and a run folder `replay` refuses as unfinished), 3 a write
// to the run folder failed (disk full, ...), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "caravan/io/replay.hpp"
#include "caravan/io/run_writer.hpp"
#include "caravan/io/scenario.hpp"
#include "caravan/io/sweep.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "caravan/sim/mujoco_model.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kExitCompleted = 0;
constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitWriteError = 3;
constexpr int kExitInterrupted = 130;   // 128 + SIGINT
constexpr int kExitTerminated = 143;    // 128 + SIGTERM

constexpr const char* kExitCodesHelp =
    "Exit codes: 0 completed, 1 the run failed a check (or replay error), 2 bad input (nothing is written), "
    "3 a write to the run folder failed (disk full, ...), 130 interrupted (SIGINT), 143 terminated (SIGTERM).";

// The signal that asked the run to stop (SIGINT or SIGTERM), 0 while none did. The loop checks it
// between steps, so the run ends after a whole step with whole rows and a final summary.json.
volatile std::sig_atomic_t g_stop = 0;

extern "C" void OnStopSignal(int sig) {
  g_stop = sig;
  std::signal(sig, SIG_DFL);  // a second Ctrl-C (or SIGTERM) ends the process at once
}

// Forwards to the run writer and shows progress: a bar on a terminal, plain lines otherwise.
class CliObserver final : public caravan::RunObserver {
 public:
  CliObserver(caravan::RunWriter& writer, double duration)
      : writer_(writer), duration_(duration), tty_(isatty(STDERR_FILENO) == 1), start_(Clock::now()) {}

  /// After MPC step `step` (0-based), write the QP of the next SQP iteration to `prefix`_*.mtx/.json.
  void ExportQpAt(caravan::Mpc* mpc, long step, std::string prefix) {
    export_mpc_ = mpc;
    export_step_ = step;
    export_prefix_ = std::move(prefix);
  }

  void OnMpcStep(const caravan::MpcStepView& view) override {
    writer_.OnMpcStep(view);
    if (export_mpc_ != nullptr && mpc_steps_ == export_step_) {
      const std::string error = export_mpc_->ExportCurrentQp(export_prefix_);
      if (error.empty()) {
        std::fprintf(stderr, "%scaravan: QP of MPC step %ld (t = %.3f s) written to %s_{H,g,E,e}.mtx and %s.json\n",
                     tty_ ? "\n" : "", mpc_steps_, view.time, export_prefix_.c_str(), export_prefix_.c_str());
      } else {
        // A write into the run folder like the others: the run stops, exit 3, summary.json says io_error.
        writer_.ReportWriteError(error);
      }
    }
    ++mpc_steps_;
  }

  void OnPlantStep(const caravan::PlantStepView& view) override {
    writer_.OnPlantStep(view);
    const double t = view.plant.time();
    if (tty_) {
      const auto now = Clock::now();
      if (now - last_draw_ < std::chrono::milliseconds(100) && t < duration_) return;
      last_draw_ = now;
      Draw(t);
    } else if (t >= next_line_ - 1e-9) {
      std::fprintf(stderr, "caravan: t = %.1f s of %.1f s\n", t, duration_);
      next_line_ += 1.0;
    }
  }

  bool StopRequested() override { return g_stop != 0 || writer_.StopRequested(); }

  void Done() {
    if (tty_) std::fputc('\n', stderr);
  }

 private:
  void Draw(double t) {
    constexpr int kWidth = 40;
    const double frac = duration_ > 0.0 ? std::min(t / duration_, 1.0) : 1.0;
    const int filled = static_cast<int>(frac * kWidth);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
    bar[kWidth] = '\0';
    const double wall = std::chrono::duration<double>(Clock::now() - start_).count();
    std::fprintf(stderr, "\r[%s] %5.1f%%  t = %6.2f / %.2f s  (%.2fx real time)", bar, 100.0 * frac, t, duration_,
                 wall > 0.0 ? t / wall : 0.0);
    std::fflush(stderr);
  }

  caravan::RunWriter& writer_;
  double duration_;
  bool tty_;
  Clock::time_point start_;
  Clock::time_point last_draw_{};
  double next_line_ = 0.0;
  long mpc_steps_ = 0;
  caravan::Mpc* export_mpc_ = nullptr;
  long export_step_ = -1;
  std::string export_prefix_;
};

// The run folder --out names: created when missing; an existing non-empty folder only with
// --overwrite, and then only the files Caravan writes (RunFileNames() and their .tmp) are removed.
// Returns an exit code, or -1 when the folder is ready.
int PrepareRunFolder(const std::string& dir, bool overwrite) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) {
      std::cerr << "caravan: the run folder " << dir << " exists and is not a folder\n";
      return kExitBadInput;
    }
    const bool empty = fs::is_empty(dir, ec);
    if (ec) {
      std::cerr << "caravan: cannot read the run folder " << dir << ": " << ec.message() << "\n";
      return kExitBadInput;
    }
    if (!empty && !overwrite) {
      std::cerr << "caravan: the run folder " << dir
                << " is not empty; pass --overwrite to replace its run files (other files are kept), "
                   "or choose another --out\n";
      return kExitBadInput;
    }
    if (!empty) {
      for (const std::string& name : caravan::RunFileNames()) {
        for (const std::string& file : {name, name + ".tmp"}) {
          const fs::path path = fs::path(dir) / file;
          if (fs::is_directory(fs::symlink_status(path, ec))) {
            std::cerr << "caravan: cannot overwrite " << path.string() << ": it is a folder\n";
            return kExitBadInput;
          }
          fs::remove(path, ec);  // removes a symlink, never what it points to
          if (ec) {
            std::cerr << "caravan: cannot remove " << path.string() << ": " << ec.message() << "\n";
            return kExitWriteError;
          }
        }
      }
    }
    return -1;
  }
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    std::cerr << "caravan: cannot create the run folder " << dir << (ec ? ": " + ec.message() : "") << "\n";
    return kExitBadInput;
  }
  return -1;
}

// Loads the scenario (the default without a path) and applies a --plant override. Empty on error
// (printed).
std::optional<caravan::Scenario> LoadForCli(const std::string& scenario_path, const std::string& plant) {
  caravan::Scenario scenario;
  try {
    scenario = scenario_path.empty() ? caravan::DefaultScenario() : caravan::LoadScenarioFile(scenario_path);
  } catch (const caravan::ScenarioError& e) {
    std::cerr << "caravan: " << e.what() << "\n";
    return std::nullopt;
  }
  if (!plant.empty()) {
    scenario.config.plant_model = plant;
    if (auto note = caravan::UsePhysicalPayloadInertia(scenario.config); !note.empty()) {
      scenario.warnings.push_back(scenario.source + ": warning: " + note);
    }
    if (auto e = scenario.config.Validate(); !e.empty()) {
      std::cerr << "caravan: " << scenario.source << " with --plant " << plant << ": " << e << "\n";
      return std::nullopt;
    }
  }
  return scenario;
}

int Model(const std::string& scenario_path, const std::string& out) {
  auto loaded = LoadForCli(scenario_path, "mujoco");
  if (!loaded) return kExitBadInput;
  for (const std::string& warning : loaded->warnings) std::cerr << "caravan: " << warning << "\n";
  caravan::FullBodyModel model;
  try {
    model = caravan::BuildFullBodyModel(loaded->config);
  } catch (const std::exception& e) {
    std::cerr << "caravan: " << loaded->source << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  for (const std::string& note : model.notes) std::cerr << "caravan: note: " << note << "\n";
  std::string error;
  if (!caravan::WriteFullBodyModel(model, out, &error)) {
    std::cerr << "caravan: " << error << "\n";
    return kExitWriteError;
  }
  std::printf("model: %s (%zu robots%s)\n", out.c_str(), model.robots.size(),
              model.height_field.empty() ? "" : ", height field beside it");
  return kExitCompleted;
}

// `caravan robots`: each robot as the controller takes it, with what its preset or URDF lumped, so that a
// user can check a derived robot before running it.
void PrintVec(const char* label, const caravan::Vec3& v, const char* unit) {
  std::printf("  %-22s [%.6g, %.6g, %.6g] %s\n", label, v.x(), v.y(), v.z(), unit);
}

int Robots(const std::string& scenario_path) {
  auto loaded = LoadForCli(scenario_path, "");
  if (!loaded) return kExitBadInput;
  for (const std::string& warning : loaded->warnings) std::cerr << "caravan: " << warning << "\n";
  const caravan::Scenario& s = *loaded;
  for (size_t i = 0; i < s.config.team.robots.size(); ++i) {
    const caravan::RobotDescription& r = s.config.team.robots[i];
    const std::string preset = i < s.presets.size() ? s.presets[i] : "";
    const caravan::UrdfRobotSpec* urdf =
        i < s.urdf_robots.size() && !s.urdf_robots[i].urdf.empty() ? &s.urdf_robots[i] : nullptr;
    std::optional<caravan::RobotPresetDetails> details;
    std::string error;
    if (urdf != nullptr) details = caravan::LoadRobotFromUrdf(*urdf, &error);
    if (!preset.empty()) details = caravan::LoadRobotPresetDetails(preset, &error);
    std::printf("robot %zu '%s': ", i + 1, r.name.c_str());
    if (urdf != nullptr) {
      std::printf("URDF %s, arm %s\n", urdf->urdf.c_str(), urdf->arm.c_str());
    } else if (!preset.empty()) {
      std::printf("preset %s\n", preset.c_str());
    } else {
      std::printf("no preset (the scenario's numbers)\n");
    }
    if (details) {
      for (size_t f = 0; f < caravan::kNumFeet; ++f) {
        const caravan::UrdfLegNames& l = details->legs[f];
        std::printf("  leg %-18s hip %s, thigh %s, calf %s, foot %s\n", caravan::kFootNames[f],
                    l.hip_joint.c_str(), l.thigh_joint.c_str(), l.calf_joint.c_str(), l.foot_link.c_str());
      }
      std::printf("  %-22s hip %.6g, thigh %.6g, calf %.6g rad\n", "stance", details->stance_hip,
                  details->stance_thigh, details->stance_calf);
      std::printf("  %-22s %.6g kg (quadruped%s)\n", "lumped mass", details->lumped_mass,
                  details->arm_urdf.empty() ? "" : " + arm");
      PrintVec(("CoM in '" + details->trunk_link + "'").c_str(), details->com_T, "m");
    }
    std::printf("  %-22s %.6g kg\n", "mass", r.mass);
    for (int k = 0; k < 3; ++k) {
      PrintVec(k == 0 ? "inertia (about CoM)" : "", r.inertia.row(k).transpose(), "kg m^2");
    }
    for (size_t f = 0; f < caravan::kNumFeet; ++f) {
      PrintVec(("hip " + std::string(caravan::kFootNames[f]) + " (rel. CoM)").c_str(), r.hip_B[f], "m");
    }
    std::printf("  %-22s %.6g m, thigh %.6g m, calf %.6g m\n", "hip offset", r.hip_offset, r.thigh_length,
                r.calf_length);
    std::printf("  %-22s %.6g m\n", "leg reach", r.leg_reach);
    std::printf("  %-22s %.6g m\n", "nominal height", r.nominal_height);
    PrintVec("torque limits", r.leg_torque_limit, "N m (hip, thigh, calf)");
    PrintVec("shoulder (rel. CoM)", r.shoulder_B, "m");
    PrintVec("hand offset (rel. CoM)", r.hand_offset_B, "m");
    std::printf("  %-22s %.6g m; hand torque limit %.6g N m; %zu arm joints\n", "arm reach", r.arm_reach,
                r.hand_torque_limit, r.arm_joints.size());
  }
  return kExitCompleted;
}

// A replay written by a build without the viewer bundle holds no 3D scene: say so where it is written.
void NoteMissingViewer() {
  if (caravan::ReplayHasViewer() || std::getenv("CARAVAN_REPLAY_TEMPLATE") != nullptr) return;
  std::fprintf(stderr,
               "caravan: this build has no 3D viewer (configured with -DCARAVAN_VIEWER=OFF): replay.html holds "
               "the run's data without the 3D scene; run scripts/setup and build with -DCARAVAN_VIEWER=ON for it\n");
}

int Run(const std::string& scenario_path, const std::string& out_dir, bool overwrite, long export_qp_step,
        const std::string& plant, bool summary_only) {
  // Everything is loaded and checked before the run folder exists.
  auto loaded = LoadForCli(scenario_path, plant);
  if (!loaded) return kExitBadInput;
  caravan::Scenario scenario = std::move(*loaded);
  for (const std::string& warning : scenario.warnings) std::cerr << "caravan: " << warning << "\n";
  std::unique_ptr<caravan::ClosedLoop> loop;
  try {
    loop = std::make_unique<caravan::ClosedLoop>(scenario.config);
  } catch (const std::exception& e) {
    std::cerr << "caravan: " << scenario.source << ": " << e.what() << "\n";
    return kExitBadInput;
  }

  const std::string dir = out_dir.empty() ? caravan::DefaultRunDirectory(scenario.name) : out_dir;
  if (const int code = PrepareRunFolder(dir, overwrite); code >= 0) return code;

  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
  const bool tty = isatty(STDERR_FILENO) == 1;
  caravan::RunSummary summary;
  std::string write_error;
  try {
    caravan::RunWriter writer(dir, scenario, 500, !summary_only);
    std::cerr << "caravan: running " << scenario.name << " (" << scenario.source << ") for " << scenario.config.duration
              << " s into " << dir << "\n";
    CliObserver observer(writer, scenario.config.duration);
    if (export_qp_step >= 0) {
      observer.ExportQpAt(&loop->mpc(), export_qp_step, (fs::path(dir) / ("qp_step" + std::to_string(export_qp_step))).string());
    }
    summary = loop->Run(&observer);
    observer.Done();
    writer.Finish(summary);
    write_error = writer.error();
  } catch (const caravan::RunWriteError& e) {
    std::cerr << (tty ? "\n" : "") << "caravan: " << e.what() << "\n";
    return kExitWriteError;
  } catch (const std::exception& e) {
    std::cerr << (tty ? "\n" : "") << "caravan: " << e.what() << "\n";
    return kExitFailed;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!write_error.empty()) {
    // The rows up to the error are kept; summary.json says io_error and how many are on disk.
    std::cerr << "caravan: " << write_error << "\n";
    std::cerr << "caravan: run stopped at t = " << summary.simulated_time << " s; " << dir
              << "/summary.json says io_error\n";
    return kExitWriteError;
  }

  std::printf("%s: %s after %.3f s simulated (%.2fx real time, MPC median %.2f ms, p99 %.2f ms)\n",
              scenario.name.c_str(), caravan::ToString(summary.outcome), summary.simulated_time,
              summary.real_time_factor, summary.solve_ms_median, summary.solve_ms_p99);
  if (summary.failure) std::printf("failure: %s\n", caravan::Describe(*summary.failure).c_str());
  std::printf("payload: max horizontal error %.3f m, max displacement %.3f m\n", summary.position_error_max,
              summary.payload_max_displacement);
  if (summary.mpc_steps > 0) {
    std::printf("plans: %ld of %ld over a tolerance (mpc.sqp.tolerance), %ld with a cost above %.0fx the median\n",
                summary.plan_over_tolerance_steps, summary.mpc_steps, summary.plan_cost_outlier_steps,
                caravan::RunSummary::kCostOutlierFactor);
  }
  std::printf("run folder: %s\n", dir.c_str());
  const std::string replay_error = summary_only ? "" : caravan::WriteReplay(dir);
  if (summary_only) {
    // No trajectory to replay.
  } else if (replay_error.empty()) {
    std::printf("replay: %s\n", (fs::path(dir) / "replay.html").string().c_str());
    NoteMissingViewer();
  } else {
    std::fprintf(stderr, "caravan: replay not written: %s\n", replay_error.c_str());
  }
  std::fflush(stdout);
  switch (summary.outcome) {
    case caravan::RunOutcome::kCompleted: return kExitCompleted;
    case caravan::RunOutcome::kFailed: return kExitFailed;
    case caravan::RunOutcome::kInterrupted: return g_stop == SIGTERM ? kExitTerminated : kExitInterrupted;
  }
  return kExitFailed;
}

int Replay(const std::string& run_dir, bool partial) {
  if (!fs::is_directory(run_dir)) {
    std::cerr << "caravan: " << run_dir << " is not a run folder\n";
    return kExitBadInput;
  }
  // A replay looks like a finished run: an unfinished folder is refused unless asked for.
  if (const std::string reason = caravan::UnfinishedRunReason(run_dir); !reason.empty()) {
    if (!partial) {
      std::cerr << "caravan: not replaying " << run_dir << ": " << reason
                << "; pass --partial to replay what it holds\n";
      return kExitBadInput;
    }
    std::cerr << "caravan: replaying a partial run folder: " << reason << "\n";
  }
  const std::string error = caravan::WriteReplay(run_dir);
  if (!error.empty()) {
    std::cerr << "caravan: " << error << "\n";
    return kExitFailed;
  }
  std::printf("replay: %s\n", (fs::path(run_dir) / "replay.html").string().c_str());
  NoteMissingViewer();
  return kExitCompleted;
}


// Ctrl-C during a sweep: 1 stops starting trials, 2 (a second Ctrl-C, or SIGTERM) also interrupts the
// running ones, which then write their summaries. The table of what finished is written either way.
volatile std::sig_atomic_t g_sweep_stop = 0;

extern "C" void OnSweepSignal(int sig) {
  if (sig == SIGTERM || g_sweep_stop >= 1) {
    g_sweep_stop = 2;
  } else {
    g_sweep_stop = 1;
  }
}

std::string SelfPath() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("caravan") : self.string();
}

// Progress of a local sweep: a bar on a terminal, a plain line every tenth of the trials otherwise.
class SweepProgressPrinter {
 public:
  SweepProgressPrinter() : tty_(isatty(STDERR_FILENO) == 1), start_(Clock::now()) {}
  void operator()(long finished, long total, long running) {
    const auto now = Clock::now();
    const double wall = std::chrono::duration<double>(now - start_).count();
    if (tty_) {
      if (now - last_draw_ < std::chrono::milliseconds(200) && finished < total) return;
      last_draw_ = now;
      constexpr int kWidth = 30;
      const int filled = total > 0 ? static_cast<int>(kWidth * finished / total) : kWidth;
      char bar[kWidth + 1];
      for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
      bar[kWidth] = '\0';
      const double eta = finished > 0 ? wall / static_cast<double>(finished) * static_cast<double>(total - finished) : 0.0;
      std::fprintf(stderr, "\r[%s] %ld/%ld trials, %ld running, %.0f s elapsed, about %.0f s left%s   ", bar, finished,
                   total, running, wall, eta, g_sweep_stop ? " (stopping)" : "");
      std::fflush(stderr);
      drawn_ = true;
    } else if (finished > 0 && finished != last_finished_ && (finished == total || finished >= next_line_)) {
      std::fprintf(stderr, "caravan: sweep: %ld of %ld trials finished (%.0f s)\n", finished, total, wall);
      next_line_ = finished + std::max<long>(1, total / 10);
    }
    last_finished_ = finished;
  }
  void Done() {
    if (drawn_) std::fputc('\n', stderr);
  }

 private:
  bool tty_;
  Clock::time_point start_;
  Clock::time_point last_draw_{};
  bool drawn_ = false;
  long last_finished_ = -1;
  long next_line_ = 0;
};

// Collects `dir` into trials.csv and the SVGs and prints the summary. Exit code: 0 every trial
// finished, 1 some did not (named), 3 an output could not be written.
int CollectAndReport(const std::string& dir, bool interrupted) {
  std::string error;
  const auto table = caravan::CollectSweep(dir, &error);
  if (!table) {
    std::cerr << "caravan: " << error << "\n";
    return kExitBadInput;
  }
  if (const std::string e = caravan::WriteSweepOutputs(dir, *table); !e.empty()) {
    std::cerr << "caravan: " << e << "\n";
    return kExitWriteError;
  }
  std::fputs(caravan::SweepSummaryText(*table).c_str(), stdout);
  std::printf("table: %s\n", (fs::path(dir) / "trials.csv").string().c_str());
  for (const std::string& p : caravan::VariedParameters(table->spec)) {
    std::printf("plot: %s\n", (fs::path(dir) / ("survival_" + p + ".svg")).string().c_str());
  }
  std::fflush(stdout);
  long unfinished = 0;
  for (const caravan::SweepResult& r : table->rows) {
    if (r.Finished()) continue;
    if (++unfinished <= 20) {
      char name[24];
      std::snprintf(name, sizeof name, "%04ld", r.trial.index);
      std::fprintf(stderr, "caravan: trial %ld: %s (see %s)\n", r.trial.index, r.outcome.c_str(),
                   (fs::path(dir) / "trials" / name / "log.txt").string().c_str());
    }
  }
  if (unfinished > 20) std::fprintf(stderr, "caravan: ... and %ld more trials not finished\n", unfinished - 20);
  if (interrupted) return kExitInterrupted;
  return unfinished > 0 ? kExitFailed : kExitCompleted;
}

int Sweep(const std::string& scenario_path, const std::string& out_dir, const std::string& emit_dir,
          const std::string& collect_dir, const caravan::SweepArgs& args, long jobs, std::string caravan_path) {
  if (!collect_dir.empty()) {
    if (!fs::is_directory(collect_dir)) {
      std::cerr << "caravan: " << collect_dir << " is not a sweep folder\n";
      return kExitBadInput;
    }
    return CollectAndReport(collect_dir, false);
  }
  // Everything is checked before the sweep folder exists.
  auto loaded = LoadForCli(scenario_path, "");
  if (!loaded) return kExitBadInput;
  std::string yaml = caravan::DefaultScenarioYaml();
  if (!scenario_path.empty()) {
    std::ifstream in(scenario_path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    yaml = text.str();
  }
  caravan::SweepSpec spec;
  if (const std::string e = caravan::ResolveSweepSpec(args, *loaded, &spec); !e.empty()) {
    std::cerr << "caravan: sweep: " << e << "\n";
    return kExitBadInput;
  }
  if (jobs < 1) {
    std::cerr << "caravan: sweep: --jobs: " << jobs << ": must be at least 1\n";
    return kExitBadInput;
  }
  if (caravan_path.empty()) caravan_path = SelfPath();
  const std::string dir = emit_dir.empty() ? out_dir : emit_dir;
  if (const std::string e = caravan::EmitSweep(dir, yaml, *loaded, spec, caravan_path); !e.empty()) {
    std::cerr << "caravan: sweep: " << e << "\n";
    return kExitBadInput;
  }
  if (!emit_dir.empty()) {
    std::printf("sweep: %ld trials of %s written to %s\n", spec.trials, loaded->name.c_str(), dir.c_str());
    std::printf("run them with:  cd %s && parallel < tasks.txt   (or sbatch slurm.sh)\n", dir.c_str());
    std::printf("then:           caravan sweep --collect %s\n", dir.c_str());
    return kExitCompleted;
  }
  std::cerr << "caravan: sweep: " << spec.trials << " trials of " << loaded->name << " into " << dir << ", " << jobs
            << " at a time\n";
  std::signal(SIGINT, OnSweepSignal);
  std::signal(SIGTERM, OnSweepSignal);
  SweepProgressPrinter printer;
  caravan::RunSweepTasks(dir, static_cast<int>(jobs), &g_sweep_stop,
                         [&printer](long finished, long total, long running) { printer(finished, total, running); });
  printer.Done();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (g_sweep_stop) std::cerr << "caravan: sweep interrupted; writing the table of the trials that finished\n";
  return CollectAndReport(dir, g_sweep_stop != 0);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Caravan: centralized MPC for teams of one-armed quadrupeds carrying one payload"};
  app.footer(kExitCodesHelp);
  app.require_subcommand(1);
  std::string scenario_path, out_dir, run_dir;
  CLI::App* run = app.add_subcommand("run", "Run a scenario in closed loop and write a run folder");
  run->add_option("scenario", scenario_path,
                  "Scenario YAML (or a run's config.json); without it the built-in default (the push)");
  run->add_option("--out,-o", out_dir, "Run folder (default runs/<scenario>-<timestamp>); an existing non-empty one "
                  "only with --overwrite");
  bool overwrite = false;
  run->add_flag("--overwrite", overwrite,
                "Reuse a non-empty --out folder: remove only the files Caravan writes there (config.json, "
                "trajectory.csv, mpc.csv, summary.json, replay.html, fig5.svg and their .tmp); others are kept");
  run->footer(kExitCodesHelp);
  long export_qp_step = -1;
  run->add_option("--export-qp", export_qp_step,
                  "After MPC step N (0-based), write the QP of the next SQP iteration as Matrix Market files "
                  "(qp_stepN_H.mtx, _g, _E, _e) and qp_stepN.json into the run folder")
      ->check(CLI::NonNegativeNumber);
  std::string plant;
  run->add_option("--plant", plant, "Run on this plant instead of the scenario's (srbd | mujoco)")
      ->check(CLI::IsMember({"srbd", "mujoco"}));
  bool summary_only = false;
  run->add_flag("--summary-only", summary_only,
                "Write only config.json and summary.json: no trajectory.csv, mpc.csv or replay (for sweeps)");
  CLI::App* model = app.add_subcommand("model", "Write the scenario's team as a MuJoCo model (MJCF) for MuJoCo's viewer");
  std::string model_out = "team.xml";
  model->add_option("scenario", scenario_path, "Scenario YAML; without it the built-in default");
  model->add_option("--out,-o", model_out, "The MJCF file (default team.xml); a height field goes beside it as .hfield");
  CLI::App* replay = app.add_subcommand("replay", "Write replay.html for a run folder");
  replay->add_option("run_dir", run_dir, "The run folder")->required();
  bool partial = false;
  replay->add_flag("--partial", partial,
                   "Replay a folder whose run did not finish (summary.json missing, 'running' or 'io_error', "
                   "or rows missing) instead of refusing it");
  CLI::App* sweep = app.add_subcommand(
      "sweep", "Randomized robustness trials of a scenario: random pushes (and plant mass and friction errors), "
               "run in parallel processes, tabulated in trials.csv with survival plots");
  std::string sweep_out, sweep_emit, sweep_collect, caravan_path;
  caravan::SweepArgs sweep_args;
  long jobs = std::max(1u, std::thread::hardware_concurrency());
  sweep->add_option("scenario", scenario_path, "Scenario YAML; without it the built-in default (the push)");
  auto* sweep_out_opt = sweep->add_option("--out,-o", sweep_out, "Run the trials here and write the sweep folder");
  auto* sweep_emit_opt = sweep->add_option("--emit", sweep_emit,
                                           "Only write the trials' scenarios, tasks.txt and slurm.sh into this folder");
  auto* sweep_collect_opt =
      sweep->add_option("--collect", sweep_collect, "Tabulate a sweep folder whose trials ran elsewhere");
  sweep_out_opt->excludes(sweep_emit_opt)->excludes(sweep_collect_opt);
  sweep_emit_opt->excludes(sweep_collect_opt);
  sweep->add_option("--trials,-n", sweep_args.trials, "Number of trials (default 64)");
  sweep->add_option("--seed", sweep_args.seed, "Seed; trial i's parameters depend only on (seed, i) (default 1)");
  sweep->add_option("--jobs,-j", jobs, "Trials run at once (default: the cores)");
  sweep->add_option("--push-magnitude", sweep_args.push_magnitude, "LO:HI or V, newtons (default 0:400)");
  sweep->add_option("--push-direction", sweep_args.push_direction,
                    "LO:HI or V, degrees in the horizontal plane from +x towards +y (default 0:360)");
  sweep->add_option("--push-start", sweep_args.push_start,
                    "LO:HI or V, seconds (default: one gait period of robot 1 from the scenario's first "
                    "disturbance, else from 40 % of the duration)");
  sweep->add_option("--push-duration", sweep_args.push_duration,
                    "LO:HI or V, seconds (default: the scenario's first disturbance's, else 0.8)");
  sweep->add_option("--push-body", sweep_args.push_body,
                    "Bodies to push, chosen uniformly: payload,robot1,... (default: every robot)");
  sweep->add_option("--mass-error", sweep_args.mass_error,
                    "LO:HI or V: the plant's payload mass is (1 + this) x payload.mass, the controller keeps "
                    "payload.mass (default: the scenario's, fixed; e.g. -0.5:1.0)");
  sweep->add_option("--friction", sweep_args.friction,
                    "LO:HI or V: the plant's ground friction plant.mu; the controller keeps mpc.mu (default: the "
                    "scenario's, fixed; e.g. 0.3:1.0)");
  sweep->add_option("--caravan", caravan_path,
                    "The caravan program tasks.txt runs (default: this one, by its absolute path)");
  sweep->footer("Exit codes: 0 every trial ran (survived or not), 1 some trials did not finish (named on stderr), "
                "2 bad input (nothing is written), 3 an output could not be written, 130 interrupted (the table "
                "of the finished trials is still written).");
  CLI::App* robots = app.add_subcommand(
      "robots", "Print each robot of a scenario as the controller takes it (mass, CoM, inertia, hips, lengths, "
                "reach, torque limits) and the leg joints and stance its preset or URDF was lumped with");
  robots->add_option("scenario", scenario_path, "Scenario YAML; without it the built-in default");
  CLI::App* schema =
      app.add_subcommand("schema", "Print the scenario file reference (docs/scenario.md) in Markdown");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  if (run->parsed()) return Run(scenario_path, out_dir, overwrite, export_qp_step, plant, summary_only);
  if (sweep->parsed()) {
    if (sweep_out.empty() && sweep_emit.empty() && sweep_collect.empty()) {
      std::cerr << "caravan: sweep: give --out DIR (run here), --emit DIR (write the tasks) or --collect DIR\n";
      return kExitBadInput;
    }
    if (!sweep_collect.empty() && !scenario_path.empty()) {
      std::cerr << "caravan: sweep: --collect reads the scenario from the sweep folder; give no SCENARIO\n";
      return kExitBadInput;
    }
    return Sweep(scenario_path, sweep_out, sweep_emit, sweep_collect, sweep_args, jobs, caravan_path);
  }
  if (model->parsed()) return Model(scenario_path, model_out);
  if (robots->parsed()) return Robots(scenario_path);
  if (replay->parsed()) return Replay(run_dir, partial);
  if (schema->parsed()) {
    std::fputs(caravan::ScenarioSchemaMarkdown().c_str(), stdout);
    return kExitCompleted;
  }
  return kExitBadInput;
}
