// `caravan sweep` run as a user would: bad input exits with 2 and writes nothing; trials.csv does not
// depend on --jobs; --emit, the tasks run by GNU parallel, then --collect gives the same trials.csv as
// the local mode; a parameter given one value is fixed; a sweep whose trials did not run says so.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <chrono>
#include <vector>

#include "testing/cli.hpp"
#include "testing/scratch_dir.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kScratchRoot = caravan::testing::AddScratchRoot("caravan_sweep_cli_test_");
using caravan::testing::ReadFile;
using caravan::testing::TestScenario;

const fs::path kCli = caravan::testing::CaravanBinary();
using Result = caravan::testing::CliResult;
using caravan::testing::RunCli;
using caravan::testing::RunShell;

fs::path Vacant(const std::string& name) { return caravan::testing::VacantPath(kScratchRoot, name); }

// short_push cut to 1 s (the push starts between 0.5 and 1 s): a trial takes about a second.
fs::path OneSecondScenario() {
  const fs::path path = kScratchRoot / "one_second.yaml";
  if (!fs::exists(path)) {
    std::string text = ReadFile(TestScenario("short_push.yaml"));
    const size_t at = text.find("duration: 2.0");
    text.replace(at, std::string("duration: 2.0").size(), "duration: 1.0");
    fs::create_directories(kScratchRoot);
    std::ofstream(path) << text;
  }
  return path;
}

std::vector<std::string> Column(const std::string& csv, const std::string& name) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::istringstream h(line);
    for (std::string c; std::getline(h, c, ',');) header.push_back(c);
  }
  const size_t col = static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  std::vector<std::string> values;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell;
    for (size_t i = 0; i <= col && std::getline(row, cell, ','); ++i) {
    }
    values.push_back(cell);
  }
  return values;
}

class SweepCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kCli)) GTEST_SKIP() << kCli << " is not built";
  }
};

TEST_F(SweepCli, BadInputExitsWithTwoAndWritesNothing) {
  const std::string scenario = OneSecondScenario().string();
  const fs::path out = Vacant("bad");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--trials", "0"}, "--trials: 0: must be from 1"},
      {{"--push-magnitude", "400:0"}, "--push-magnitude: '400:0': LO must not exceed HI"},
      {{"--push-direction", "north"}, "--push-direction: 'north': expected a number"},
      {{"--push-body", "robot1,robot7"}, "unknown body 'robot7'"},
      {{"--push-start", "0.5:5"}, "--push-start: '0.5:5': must lie in [0, 1] s"},
      {{"--mass-error", "-2:0"}, "--mass-error"},
      {{"--jobs", "0"}, "--jobs: 0: must be at least 1"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"sweep", scenario, "--out", out.string()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const Result r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << c.args[0] << ": " << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out)) << c.args[0] << ": nothing may be written";
  }
  EXPECT_EQ(RunCli({"sweep", scenario}).exit_code, 2) << "neither --out, --emit nor --collect";
  EXPECT_EQ(RunCli({"sweep", "/nonexistent.yaml", "--out", out.string()}).exit_code, 2);
  EXPECT_EQ(RunCli({"sweep", "--collect", out.string()}).exit_code, 2) << "no such sweep folder";
  EXPECT_FALSE(fs::exists(out));
  // An existing, non-empty folder is not reused.
  fs::create_directories(out);
  std::ofstream(out / "mine.txt") << "keep\n";
  const Result r = RunCli({"sweep", scenario, "--emit", out.string(), "--trials", "2"});
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_EQ(ReadFile(out / "mine.txt"), "keep\n");
  EXPECT_FALSE(fs::exists(out / "tasks.txt"));
}

TEST_F(SweepCli, EmittedTrialsAreReproducibleAndAFixedParameterStaysFixed) {
  const std::string scenario = OneSecondScenario().string();
  const fs::path a = Vacant("emit_a"), b = Vacant("emit_b");
  const std::vector<std::string> common = {"--trials", "5", "--seed", "7", "--push-magnitude", "150",
                                           "--mass-error", "-0.5:1"};
  std::vector<std::string> args_a = {"sweep", scenario, "--emit", a.string()};
  std::vector<std::string> args_b = {"sweep", scenario, "--emit", b.string()};
  args_a.insert(args_a.end(), common.begin(), common.end());
  args_b.insert(args_b.end(), common.begin(), common.end());
  const Result ra = RunCli(args_a);
  ASSERT_EQ(ra.exit_code, 0) << ra.out;
  ASSERT_EQ(RunCli(args_b).exit_code, 0);
  for (const char* f : {"sweep.json", "tasks.txt", "slurm.sh", "trials/0000/scenario.yaml", "trials/0004/scenario.yaml"}) {
    EXPECT_TRUE(fs::exists(a / f)) << f;
  }
  EXPECT_FALSE(fs::exists(a / "trials/0005"));
  EXPECT_EQ(ReadFile(a / "sweep.json"), ReadFile(b / "sweep.json"));
  EXPECT_EQ(ReadFile(a / "trials/0003/scenario.yaml"), ReadFile(b / "trials/0003/scenario.yaml"));
  const std::string tasks = ReadFile(a / "tasks.txt");
  EXPECT_EQ(std::count(tasks.begin(), tasks.end(), '\n'), 5);
  EXPECT_NE(tasks.find("run trials/0002/scenario.yaml --out trials/0002/run"), std::string::npos) << tasks;
  EXPECT_NE(tasks.find("'" + fs::canonical(kCli).string() + "'"), std::string::npos) << "the running caravan, quoted";
  EXPECT_NE(ReadFile(a / "slurm.sh").find("#SBATCH --array=1-5"), std::string::npos);
  // Collecting before anything ran: every trial is reported as not run, exit 1, and the table lists
  // the parameters.
  const Result c = RunCli({"sweep", "--collect", a.string()});
  EXPECT_EQ(c.exit_code, 1) << c.out;
  EXPECT_NE(c.out.find("0 finished, 5 not"), std::string::npos) << c.out;
  const std::string csv = ReadFile(a / "trials.csv");
  for (const std::string& m : Column(csv, "push_magnitude_N")) EXPECT_EQ(m, "150");
  for (const std::string& o : Column(csv, "outcome")) EXPECT_EQ(o, "not_run");
  const auto mass = Column(csv, "mass_error");
  ASSERT_EQ(mass.size(), 5u);
  EXPECT_NE(mass[0], mass[1]) << "a range varies";
  EXPECT_FALSE(fs::exists(a / "survival_push_magnitude.svg")) << "a fixed parameter has no survival plot";
  EXPECT_TRUE(fs::exists(a / "survival_mass_error.svg"));
}

TEST_F(SweepCli, TableIsTheSameForAnyJobsAndForGnuParallelWithCollect) {
  const std::string scenario = OneSecondScenario().string();
  const std::vector<std::string> common = {"--trials", "3", "--seed", "11", "--push-magnitude", "0:300"};
  auto sweep = [&](const std::vector<std::string>& mode) {
    std::vector<std::string> args = {"sweep", scenario};
    args.insert(args.end(), mode.begin(), mode.end());
    args.insert(args.end(), common.begin(), common.end());
    return RunCli(args);
  };
  const fs::path one = Vacant("jobs1"), two = Vacant("jobs2");
  const Result r1 = sweep({"--out", one.string(), "--jobs", "1"});
  ASSERT_EQ(r1.exit_code, 0) << r1.out;
  EXPECT_NE(r1.out.find("3 finished"), std::string::npos) << r1.out;
  EXPECT_NE(r1.out.find("largest push magnitude survived in >= 95 % of the trials at or below it"), std::string::npos);
  // Not a terminal here: plain progress lines, no carriage returns.
  EXPECT_NE(r1.out.find("caravan: sweep: 3 of 3 trials finished"), std::string::npos) << r1.out;
  EXPECT_EQ(r1.out.find('\r'), std::string::npos);
  const Result r2 = sweep({"--out", two.string(), "--jobs", "2"});
  ASSERT_EQ(r2.exit_code, 0) << r2.out;
  const std::string csv = ReadFile(one / "trials.csv");
  EXPECT_EQ(csv, ReadFile(two / "trials.csv"));
  for (const std::string& o : Column(csv, "outcome")) EXPECT_TRUE(o == "completed" || o == "failed") << o;
  for (const char* f : {"survival_push_magnitude.svg", "survival_push_direction.svg", "survival_push_body.svg",
                        "trials/0000/run/summary.json", "trials/0000/run/config.json"}) {
    EXPECT_TRUE(fs::exists(one / f)) << f;
  }
  EXPECT_FALSE(fs::exists(one / "trials/0000/run/trajectory.csv")) << "trials run with --summary-only";

  if (RunShell("command -v parallel").exit_code != 0) {
    GTEST_SKIP() << "GNU parallel is not on PATH (Debian package parallel): the --emit / parallel / --collect "
                    "half is not tested";
  }
  const fs::path emitted = Vacant("emitted");
  const Result e = sweep({"--emit", emitted.string()});
  ASSERT_EQ(e.exit_code, 0) << e.out;
  const Result p = RunShell("cd '" + emitted.string() + "' && parallel --will-cite -j 2 < tasks.txt");
  EXPECT_TRUE(p.exit_code == 0 || p.exit_code == 1 || p.exit_code == 2 || p.exit_code == 3)
      << "parallel exits with the number of failed runs: " << p.out;
  const Result c = RunCli({"sweep", "--collect", emitted.string()});
  ASSERT_EQ(c.exit_code, 0) << c.out;
  EXPECT_EQ(ReadFile(emitted / "trials.csv"), csv);
}

TEST_F(SweepCli, CtrlCStopsStartingTrialsWaitsForTheRunningOneAndWritesTheTable) {
  const std::string scenario = OneSecondScenario().string();
  const fs::path out = Vacant("interrupted");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string cli = kCli.string(), dir = out.string();
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    execl(cli.c_str(), cli.c_str(), "sweep", scenario.c_str(), "--out", dir.c_str(), "--trials", "3", "--jobs", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Once trial 0 runs (its summary.json says running), Ctrl-C the sweep only, as a terminal would
  // the sweep's process group (the trial has its own).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(out / "trials/0000/run/summary.json") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(fs::exists(out / "trials/0000/run/summary.json"));
  kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const auto outcomes = Column(ReadFile(out / "trials.csv"), "outcome");
  ASSERT_EQ(outcomes.size(), 3u);
  EXPECT_TRUE(outcomes[0] == "completed" || outcomes[0] == "failed") << "the running trial finished: " << outcomes[0];
  EXPECT_EQ(outcomes[1], "not_run") << "no trial starts after Ctrl-C";
  EXPECT_EQ(outcomes[2], "not_run");
}

}  // namespace
