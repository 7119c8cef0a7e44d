// The command-line tool, run as a user would: exit codes (0 completed, 1 failed, 2 bad input,
// 3 write error, 130 interrupted, 143 terminated), one clear message for a bad scenario and nothing
// written, a run folder for a good one, Ctrl-C and SIGTERM keeping what was written, a failed write
// ending the run, --out never removing a user's files, and replay refusing unfinished folders.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "caravan/io/replay.hpp"
#include "caravan/io/scenario.hpp"
#include "testing/cli.hpp"
#include "testing/scratch_dir.hpp"

namespace {

namespace fs = std::filesystem;

// This process's scratch folder; removed at the end when every test passed (kept for a look otherwise).
const fs::path kScratchRoot = caravan::testing::AddScratchRoot("caravan_cli_test_");
using caravan::testing::ReadFile;
using caravan::testing::TestScenario;

const fs::path kCli = caravan::testing::CaravanBinary();
using Result = caravan::testing::CliResult;
using caravan::testing::RunCli;

// A path in the scratch folder where nothing exists yet: the tool creates the run folder itself.
fs::path FreshDir(const std::string& name) { return caravan::testing::VacantPath(kScratchRoot, name); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kCli)) GTEST_SKIP() << kCli << " is not built";
  }
};

TEST_F(Cli, BadScenarioGetsOneMessageExitCodeTwoAndNoRunFolder) {
  const fs::path dir = FreshDir("bad");
  const fs::path yaml = dir.string() + ".yaml";
  std::ofstream(yaml) << "name: bad\nrobots:\n  - {preset: laikago, handle: [1, 0, 0], masss: 3}\n";
  const fs::path out = dir / "run";
  const Result r = RunCli({"run", yaml.string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find(yaml.string() + ":3:42: robots[0].masss: unknown key"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one message, got:\n" << r.out;
  EXPECT_FALSE(fs::exists(out)) << "nothing may be written for a bad scenario";
  EXPECT_FALSE(fs::exists(dir));
}

TEST_F(Cli, MissingScenarioFileAndBadArgumentsExitWithTwo) {
  EXPECT_EQ(RunCli({"run", "/nonexistent/scenario.yaml"}).exit_code, 2);
  EXPECT_EQ(RunCli({"run", "--no-such-flag"}).exit_code, 2);
  EXPECT_EQ(RunCli({"fly"}).exit_code, 2);
  EXPECT_EQ(RunCli({}).exit_code, 2);
  EXPECT_EQ(RunCli({"--help"}).exit_code, 0);
}

TEST_F(Cli, CompletedRunExitsWithZeroAndWritesTheRunFolder) {
  const fs::path out = FreshDir("ok");
  const Result r = RunCli({"run", TestScenario("short_push.yaml"), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 0) << r.out;
  for (const char* f : {"config.json", "trajectory.csv", "mpc.csv", "summary.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_NE(r.out.find("run folder: " + out.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("replay"), std::string::npos) << r.out;
  // Not a terminal here: plain progress lines, no carriage returns.
  EXPECT_NE(r.out.find("caravan: t = 1.0 s of 2.0 s"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(ReadFile(out / "summary.json"))["outcome"], "completed");
  // The run folder's config.json runs again, to the same trajectory.
  const fs::path again = FreshDir("ok_again");
  const Result r2 = RunCli({"run", (out / "config.json").string(), "--out", again.string()});
  EXPECT_EQ(r2.exit_code, 0) << r2.out;
  EXPECT_TRUE(ReadFile(out / "trajectory.csv") == ReadFile(again / "trajectory.csv"));
  // `caravan replay` on it.
  const Result rep = RunCli({"replay", out.string()});
  EXPECT_TRUE(rep.exit_code == 0 || rep.exit_code == 1) << rep.out;
  EXPECT_EQ(RunCli({"replay", (out / "nope").string()}).exit_code, 2);
}

TEST_F(Cli, FailedRunExitsWithOneAndSaysWhichCheck) {
  const fs::path out = FreshDir("failed");
  const Result r = RunCli({"run", TestScenario("knockdown.yaml"), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("failure: "), std::string::npos) << r.out;
  const auto s = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(s["outcome"], "failed");
  EXPECT_TRUE(s["failure"].contains("check"));
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Runs the long scenario into `out`, sends `sig` once rows have been flushed, and checks that the
// run ends with `exit_code`, a summary saying `interrupted`, and only whole rows.
void StopMidRunAndCheck(int sig, const std::string& name, int exit_code) {
  const fs::path out = FreshDir(name);
  const std::string scenario = TestScenario("long_trot.yaml");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, STDOUT_FILENO);
    dup2(devnull, STDERR_FILENO);
    execl(kCli.c_str(), kCli.c_str(), "run", scenario.c_str(), "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until rows have been flushed, then send the signal.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::error_code ec;
  while (std::chrono::steady_clock::now() < deadline &&
         !(fs::exists(out / "trajectory.csv", ec) && fs::file_size(out / "trajectory.csv", ec) > 200000)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), exit_code);
  const auto s = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(s["outcome"], "interrupted");
  EXPECT_LT(s["simulated_time"].get<double>(), 60.0);
  // Every row that was written is whole.
  const std::string traj = ReadFile(out / "trajectory.csv");
  ASSERT_FALSE(traj.empty());
  EXPECT_EQ(traj.back(), '\n');
  std::istringstream in(traj);
  std::string header, line;
  std::getline(in, header);
  const auto columns = std::count(header.begin(), header.end(), ',');
  long rows = 0;
  while (std::getline(in, line)) {
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), columns) << "row " << rows + 1;
    ++rows;
  }
  EXPECT_EQ(rows, s["plant_steps"].get<long>());
  EXPECT_EQ(rows, s["rows"]["trajectory"].get<long>());
  EXPECT_FALSE(fs::exists(out / "summary.json.tmp"));
}

TEST_F(Cli, InterruptedRunKeepsWhatItWroteAndSaysSo) { StopMidRunAndCheck(SIGINT, "interrupted", 130); }

// SIGTERM (what `kill`, systemd and batch schedulers send) is handled like Ctrl-C.
TEST_F(Cli, TerminatedRunKeepsWholeRowsAndExitsWith143) { StopMidRunAndCheck(SIGTERM, "terminated", 143); }

// A file-size limit makes the writes past 300 kB fail with EFBIG, as a full disk would with ENOSPC:
// the run ends at once with exit code 3, one line naming the file and the OS error, and a
// summary.json that says io_error and how many rows are on disk.
TEST_F(Cli, FailedWriteEndsTheRunWithExitCodeThreeAndSaysWhichFile) {
  const fs::path out = FreshDir("write_error");
  const fs::path log = out.string() + ".log";
  const std::string scenario = TestScenario("short_push.yaml");
  // About 760 rows of ~1.2 kB: the flush after row 500 succeeds, the writes after it do not.
  constexpr rlim_t kLimit = 900000;
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    std::signal(SIGXFSZ, SIG_IGN);  // a write past the limit fails with EFBIG instead of killing
    const rlimit limit{kLimit, kLimit};
    setrlimit(RLIMIT_FSIZE, &limit);
    execl(kCli.c_str(), kCli.c_str(), "run", scenario.c_str(), "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  const std::string output = ReadFile(log);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 3) << output;
  const std::string message = "caravan: cannot write " + (out / "trajectory.csv").string() + ": " + std::strerror(EFBIG);
  EXPECT_NE(output.find(message + "\n"), std::string::npos) << output;
  EXPECT_EQ(output.find("completed"), std::string::npos) << output;
  const auto s = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(s["outcome"], "io_error");
  EXPECT_EQ(s["io_error"], message.substr(std::strlen("caravan: ")));
  // The run stopped soon after the error, and the rows it states are on disk, whole.
  const long rows = s["rows"]["trajectory"].get<long>();
  EXPECT_EQ(rows, 500);  // flushed every 500 rows
  EXPECT_LT(s["plant_steps"].get<long>(), 1000);
  EXPECT_EQ(s["rows"]["mpc"].get<long>() + 1, static_cast<long>(Lines(ReadFile(out / "mpc.csv")).size()));
  std::istringstream in(ReadFile(out / "trajectory.csv"));
  std::string header, line;
  std::getline(in, header);
  const auto columns = std::count(header.begin(), header.end(), ',');
  for (long r = 0; r < rows; ++r) {
    ASSERT_TRUE(std::getline(in, line)) << "row " << r + 1 << " of " << rows;
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), columns) << "row " << r + 1;
  }
  // And `caravan replay` refuses the folder.
  const Result rep = RunCli({"replay", out.string()});
  EXPECT_EQ(rep.exit_code, 2) << rep.out;
  EXPECT_NE(rep.out.find("write error"), std::string::npos) << rep.out;
}

// A tiny scenario (0.1 s) for the tests that only need some run folder.
std::string TinyScenario(const std::string& name) {
  const fs::path yaml = FreshDir(name).string() + ".yaml";
  std::ofstream(yaml) << "duration: 0.1\nrobots:\n"
                         "  - {preset: laikago, handle: [1.2, 0, 0]}\n  - {preset: laikago, handle: [-1.2, 0, 0]}\n";
  return yaml.string();
}

TEST_F(Cli, NonEmptyOutFolderIsRefusedAndNothingIsWritten) {
  const fs::path out = FreshDir("not_empty");
  fs::create_directories(out);
  std::ofstream(out / "notes.txt") << "mine\n";
  std::ofstream(out / "trajectory.csv") << "my own data\n";
  const Result r = RunCli({"run", TinyScenario("not_empty_yaml"), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("caravan: the run folder " + out.string() + " is not empty"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--overwrite"), std::string::npos) << r.out;
  EXPECT_EQ(ReadFile(out / "notes.txt"), "mine\n");
  EXPECT_EQ(ReadFile(out / "trajectory.csv"), "my own data\n");
  for (const char* f : {"config.json", "mpc.csv", "summary.json", "summary.json.tmp"}) {
    EXPECT_FALSE(fs::exists(out / f)) << f;
  }
  // A file where the folder should be is refused too.
  const Result file = RunCli({"run", TinyScenario("not_empty_yaml"), "--out", (out / "notes.txt").string()});
  EXPECT_EQ(file.exit_code, 2) << file.out;
  EXPECT_EQ(ReadFile(out / "notes.txt"), "mine\n");
}

TEST_F(Cli, OverwriteReplacesOnlyTheRunFiles) {
  const fs::path out = FreshDir("overwrite");
  fs::create_directories(out);
  const fs::path elsewhere = FreshDir("overwrite_target") / "kept.csv";
  fs::create_directories(elsewhere.parent_path());
  std::ofstream(elsewhere) << "kept\n";
  std::ofstream(out / "notes.txt") << "mine\n";
  fs::create_directories(out / "plots");
  std::ofstream(out / "plots" / "fig5.svg") << "<svg/>\n";
  std::ofstream(out / "trajectory.csv") << "stale\n";
  std::ofstream(out / "summary.json") << "{\"outcome\": \"running\"}\n";
  std::ofstream(out / "summary.json.tmp") << "half";
  std::ofstream(out / "replay.html") << "old page";
  fs::create_symlink(elsewhere, out / "mpc.csv");  // removing the link must leave its target alone
  const Result r = RunCli({"run", TinyScenario("overwrite_yaml"), "--out", out.string(), "--overwrite"});
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadFile(out / "notes.txt"), "mine\n");
  EXPECT_EQ(ReadFile(out / "plots" / "fig5.svg"), "<svg/>\n");
  EXPECT_EQ(ReadFile(elsewhere), "kept\n");
  EXPECT_FALSE(fs::is_symlink(out / "mpc.csv"));
  EXPECT_FALSE(fs::exists(out / "summary.json.tmp"));
  EXPECT_NE(ReadFile(out / "replay.html"), "old page");
  const auto s = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(s["outcome"], "completed");
  EXPECT_EQ(ReadFile(out / "trajectory.csv").rfind("t,payload.p.x,", 0), 0u);
}

// `caravan replay` refuses a folder whose run did not finish, naming why, unless --partial.
TEST_F(Cli, ReplayRefusesAnUnfinishedRunFolderUnlessPartial) {
  const fs::path done = FreshDir("replay_done");
  ASSERT_EQ(RunCli({"run", TinyScenario("replay_yaml"), "--out", done.string(), "--overwrite"}).exit_code, 0);
  const auto s = nlohmann::json::parse(ReadFile(done / "summary.json"));
  EXPECT_EQ(s["rows"]["trajectory"], 101);
  EXPECT_EQ(s["rows"]["mpc"], s["mpc_steps"]);
  const Result ok = RunCli({"replay", done.string()});
  EXPECT_TRUE(ok.exit_code == 0 || ok.exit_code == 1) << ok.out;
  EXPECT_EQ(ok.out.find("not replaying"), std::string::npos) << ok.out;

  auto copy = [&](const std::string& name) {
    const fs::path dir = FreshDir(name);
    fs::create_directories(dir);
    for (const char* f : {"config.json", "trajectory.csv", "mpc.csv", "summary.json"}) fs::copy_file(done / f, dir / f);
    return dir;
  };
  auto expect_refused = [&](const fs::path& dir, const std::string& why) {
    const Result r = RunCli({"replay", dir.string()});
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_NE(r.out.find("caravan: not replaying " + dir.string() + ": "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(why), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--partial"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir / "replay.html"));
  };

  // trajectory.csv cut: the last 10 rows and half of the one before are gone.
  const fs::path cut = copy("replay_cut");
  std::string traj = ReadFile(cut / "trajectory.csv");
  for (int i = 0; i < 11; ++i) traj.resize(traj.rfind('\n', traj.size() - 2) + 1);
  traj += "0.09,0.1";
  std::ofstream(cut / "trajectory.csv", std::ios::binary | std::ios::trunc) << traj;
  expect_refused(cut, "trajectory.csv has 90 complete rows, summary.json says 101");

  const fs::path running = copy("replay_running");
  std::ofstream(running / "summary.json", std::ios::trunc) << "{\"scenario\": \"x\", \"outcome\": \"running\"}\n";
  expect_refused(running, "still running");

  const fs::path missing = copy("replay_missing");
  fs::remove(missing / "summary.json");
  expect_refused(missing, "no summary.json");

  // --partial replays what is there.
  const Result partial = RunCli({"replay", cut.string(), "--partial"});
  EXPECT_TRUE(partial.exit_code == 0 || partial.exit_code == 1) << partial.out;
  EXPECT_NE(partial.out.find("partial"), std::string::npos) << partial.out;
}

// A build without the viewer bundle (-DCARAVAN_VIEWER=OFF) still writes replay.html, and the tool says
// that its page has no 3D scene; a build with it says nothing of the kind (issue 13, item 4).
TEST_F(Cli, ReplaySaysWhenThisBuildHasNoViewer) {
  const fs::path done = FreshDir("replay_viewer");
  ASSERT_EQ(RunCli({"run", TinyScenario("replay_viewer_yaml"), "--out", done.string()}).exit_code, 0);
  const Result r = RunCli({"replay", done.string()});
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.out;
  const std::string page = ReadFile(done / "replay.html");
  const bool noted = r.out.find("this build has no 3D viewer (configured with -DCARAVAN_VIEWER=OFF)") != std::string::npos;
  EXPECT_EQ(noted, !caravan::ReplayHasViewer()) << r.out;
  EXPECT_EQ(page.find("caravanReplay") != std::string::npos, caravan::ReplayHasViewer());
  EXPECT_EQ(page.find("-DCARAVAN_VIEWER=OFF") != std::string::npos, !caravan::ReplayHasViewer());
}

TEST_F(Cli, HelpNamesTheExitCodes) {
  const Result r = RunCli({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("3 a write to the run folder failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("143 terminated (SIGTERM)"), std::string::npos) << r.out;
}

TEST_F(Cli, SchemaPrintsDocsScenarioMd) {
  const Result r = RunCli({"schema"});
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(r.out == ReadFile(fs::path(CARAVAN_SOURCE_DIR) / "docs" / "scenario.md"))
      << "docs/scenario.md is out of date; regenerate it with: build/apps/caravan schema > docs/scenario.md";
}

TEST_F(Cli, RobotsPrintsEachRobotsNumbersAndWhatTheyWereLumpedFrom) {
  // scenarios/team3.yaml: Laikago (its mass the Table I override), A1 and Aliengo (their lumped mass).
  const Result r = RunCli({"robots", (fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "team3.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const caravan::Scenario s =
      caravan::LoadScenarioFile((fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "team3.yaml").string());
  for (size_t i = 0; i < s.config.team.robots.size(); ++i) {
    std::string error;
    const auto d = caravan::LoadRobotPresetDetails(s.presets[i], &error);
    ASSERT_TRUE(d) << error;
    char line[200];
    std::snprintf(line, sizeof(line), "mass                   %.6g kg", s.config.team.robots[i].mass);
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
    std::snprintf(line, sizeof(line), "lumped mass            %.6g kg (quadruped + arm)", d->lumped_mass);
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
    EXPECT_NE(r.out.find("preset " + s.presets[i]), std::string::npos) << r.out;
  }
  EXPECT_NE(r.out.find("foot FL_foot"), std::string::npos) << r.out;
}

TEST_F(Cli, DeprecatedKeysAreWarnedAboutBeforeTheRun) {
  const fs::path dir = FreshDir("deprecated");
  const fs::path yaml = dir.string() + ".yaml";
  std::ofstream(yaml)
      << "duration: 0.1\nmpc: {penalty: {K: 1000.0, eps: 0.02}}\nrobots:\n"
         "  - {preset: laikago, handle: [1.2, 0, 0]}\n  - {preset: laikago, handle: [-1.2, 0, 0]}\n";
  const Result r = RunCli({"run", yaml.string(), "--out", (dir / "run").string()});
  EXPECT_EQ(r.exit_code, 0) << r.out;
  const std::string warning = "caravan: " + yaml.string() +
                              ":2:20: warning: mpc.penalty.K and mpc.penalty.eps are "
                              "deprecated";
  EXPECT_NE(r.out.find(warning), std::string::npos) << r.out;
  EXPECT_LT(r.out.find(warning), r.out.find("caravan: running")) << r.out;
}

}  // namespace

namespace {

// `--export-qp N` writes the QP of MPC step N as Matrix Market files whose sizes agree with the
// JSON's stage dimensions.
TEST_F(Cli, ExportQpWritesMatrixMarketFilesOfTheStagewiseQp) {
  const fs::path dir = FreshDir("export_qp");
  const Result r = RunCli({"run", TestScenario("short_push.yaml"), "--out", dir.string(), "--export-qp", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json meta = nlohmann::json::parse(ReadFile(dir / "qp_step3.json"));
  long n = 0;
  for (long v : meta["nx"].get<std::vector<long>>()) n += v;
  for (long v : meta["nu"].get<std::vector<long>>()) n += v;
  EXPECT_EQ(meta["num_variables"].get<long>(), n);
  for (const char* m : {"H", "g", "E", "e"}) {
    std::istringstream in(ReadFile(dir / (std::string("qp_step3_") + m + ".mtx")));
    std::string banner;
    std::getline(in, banner);
    EXPECT_EQ(banner.rfind("%%MatrixMarket matrix", 0), 0u) << m;
    std::string line;
    while (std::getline(in, line) && !line.empty() && line[0] == '%') {
    }
    std::istringstream size(line);
    long rows = 0, cols = 0;
    size >> rows >> cols;
    const long expected_rows = (m[0] == 'E' || m[0] == 'e') ? meta["num_constraints"].get<long>() : n;
    EXPECT_EQ(rows, expected_rows) << m;
    EXPECT_EQ(cols, (m[0] == 'H' || m[0] == 'E') ? n : 1) << m;
  }
  // A negative step is bad input: nothing is written.
  const fs::path bad = FreshDir("export_qp_bad");
  EXPECT_EQ(RunCli({"run", TestScenario("short_push.yaml"), "--out", bad.string(), "--export-qp", "-2"}).exit_code, 2);
  EXPECT_FALSE(fs::exists(bad));
}

// The QP files are written like the run folder's files: one that cannot be written (here a link to
// /dev/full, whose writes fail with ENOSPC as a full disk's do) ends the run with exit code 3, one line
// naming the file and the OS error, and a summary.json that says io_error.
TEST_F(Cli, ExportQpWriteErrorEndsTheRunWithExitCodeThreeAndSaysWhichFile) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const fs::path out = FreshDir("export_qp_full");
  fs::create_directories(out);
  const fs::path g = out / "qp_step3_g.mtx";
  fs::create_symlink("/dev/full", g);  // not a run file: --overwrite keeps it
  const Result r = RunCli({"run", TestScenario("short_push.yaml"), "--out", out.string(), "--overwrite",
                           "--export-qp", "3"});
  EXPECT_EQ(r.exit_code, 3) << r.out;
  std::string message = "cannot write ";
  message.append(g.string()).append(": ").append(std::strerror(ENOSPC));
  EXPECT_NE(r.out.find("caravan: " + message + "\n"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("written to"), std::string::npos) << r.out;
  const auto s = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(s["outcome"], "io_error");
  EXPECT_EQ(s["io_error"], message);
  // Stopped right after MPC step 3 (of 60), with the rows it states on disk.
  const long rows = s["rows"]["trajectory"].get<long>();
  EXPECT_LT(rows, 1000);
  EXPECT_EQ(rows + 1, static_cast<long>(Lines(ReadFile(out / "trajectory.csv")).size()));
  EXPECT_EQ(s["rows"]["mpc"].get<long>() + 1, static_cast<long>(Lines(ReadFile(out / "mpc.csv")).size()));
}

}  // namespace

namespace {

TEST_F(Cli, FullBodyRunWritesJointColumnsAndReproducesFromItsConfig) {
  const fs::path out = FreshDir("fb");
  const Result r = RunCli({"run", TestScenario("fb_short_trot.yaml"), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string csv = ReadFile(out / "trajectory.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  for (const char* col : {",robot1.FL_hip_joint.q,robot1.FL_hip_joint.tau,", ",robot2.joint6.tau,",
                          ",robot1.grasp.error,", ",robot2.RH.planned_contact"}) {
    EXPECT_NE(header.find(col), std::string::npos) << col;
  }
  // The single-rigid-body columns come first, unchanged.
  EXPECT_EQ(header.rfind("t,payload.p.x,payload.p.y,payload.p.z,", 0), 0u);
  const auto summary = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(summary["plant"], "mujoco");
  ASSERT_EQ(summary["full_body"]["robots"].size(), 2u);
  EXPECT_TRUE(summary["full_body"]["robots"][0]["saturated_steps"].contains("hip"));
  EXPECT_EQ(summary["failure_counts"]["grasp_torn"], 0);
  // MuJoCo is deterministic: the run folder's config.json gives the same trajectory, byte for byte.
  const fs::path again = FreshDir("fb_again");
  const Result r2 = RunCli({"run", (out / "config.json").string(), "--out", again.string()});
  ASSERT_EQ(r2.exit_code, 0) << r2.out;
  EXPECT_TRUE(csv == ReadFile(again / "trajectory.csv"));
}

TEST_F(Cli, ModelWritesAnMjcfAndTheHeightFieldBesideIt) {
  const fs::path dir = FreshDir("model");
  fs::create_directories(dir);
  const Result flat = RunCli({"model", TestScenario("fb_short_trot.yaml"), "--out", (dir / "team.xml").string()});
  ASSERT_EQ(flat.exit_code, 0) << flat.out;
  EXPECT_NE(ReadFile(dir / "team.xml").find("<mujoco model=\"caravan_team\">"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "team.hfield"));
  // The ramp: a height field in MuJoCo's binary format (int32 rows, int32 columns, float32 data).
  const std::string ramp = (fs::path(CARAVAN_SOURCE_DIR) / "scenarios" / "ramp.yaml").string();
  const Result r = RunCli({"model", ramp, "--out", (dir / "ramp.xml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: payload.inertia diag(1.6, 24, 1.6) kg m^2 is no rigid body's"), std::string::npos) << r.out;
  const std::string hf = ReadFile(dir / "ramp.hfield");
  ASSERT_GE(hf.size(), 8u);
  int32_t rows = 0, cols = 0;
  std::memcpy(&rows, hf.data(), 4);
  std::memcpy(&cols, hf.data() + 4, 4);
  EXPECT_GT(rows, 10);
  EXPECT_GT(cols, 10);
  EXPECT_EQ(hf.size(), 8u + 4u * static_cast<size_t>(rows) * static_cast<size_t>(cols));
  EXPECT_NE(ReadFile(dir / "ramp.xml").find("file=\"ramp.hfield\""), std::string::npos);
}

TEST_F(Cli, FullBodyPlantRefusesRobotsWithoutPresetsBeforeWritingAnything) {
  const fs::path dir = FreshDir("nopreset");
  const fs::path yaml = dir.string() + ".yaml";
  std::ofstream(yaml) << "name: x\nrobots:\n  - {handle: [1.2, 0, 0]}\n  - {handle: [-1.2, 0, 0]}\n";
  const fs::path out = dir / "run";
  const Result r = RunCli({"run", yaml.string(), "--plant", "mujoco", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("plant mujoco: robot 1 has no preset"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(RunCli({"run", yaml.string(), "--plant", "bullet"}).exit_code, 2);
  EXPECT_EQ(RunCli({"model", yaml.string(), "--out", (dir.string() + ".xml")}).exit_code, 2);
}

}  // namespace
