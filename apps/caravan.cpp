// The command-line tool: parse arguments, load, run, write. No algorithm code lives here.
//
//   caravan run [SCENARIO.yaml | config.json] [--out DIR [--overwrite]]   closed-loop run into a run folder
//   caravan replay RUN_DIR [--partial]                       (re)writes the run's HTML replay
//   caravan schema                                           prints the scenario reference (docs/scenario.md)
//
// Exit codes: 0 completed, 1 failed run (or replay error), 2 bad input (nothing written; also a
// non-empty --out without --overwrite, and a run folder `replay` refuses as unfinished), 3 a write
// to the run folder failed (disk full, ...), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

#include "caravan/io/replay.hpp"
#include "caravan/io/run_writer.hpp"
#include "caravan/io/scenario.hpp"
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
        std::fprintf(stderr, "%scaravan: could not export the QP: %s\n", tty_ ? "\n" : "", error.c_str());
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

int Run(const std::string& scenario_path, const std::string& out_dir, bool overwrite, long export_qp_step,
        const std::string& plant) {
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
    caravan::RunWriter writer(dir, scenario);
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
  const std::string replay_error = caravan::WriteReplay(dir);
  if (replay_error.empty()) {
    std::printf("replay: %s\n", (fs::path(dir) / "replay.html").string().c_str());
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
  return kExitCompleted;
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
  if (run->parsed()) return Run(scenario_path, out_dir, overwrite, export_qp_step, plant);
  if (model->parsed()) return Model(scenario_path, model_out);
  if (replay->parsed()) return Replay(run_dir, partial);
  if (schema->parsed()) {
    std::fputs(caravan::ScenarioSchemaMarkdown().c_str(), stdout);
    return kExitCompleted;
  }
  return kExitBadInput;
}
