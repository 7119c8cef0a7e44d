// The command-line tool, run as a user would: exit codes (0 completed, 1 failed, 2 bad input,
// 130 interrupted), one clear message for a bad scenario and nothing written, a run folder for a
// good one, and Ctrl-C keeping what was written.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "testing/scratch_dir.hpp"

namespace {

namespace fs = std::filesystem;

// This process's scratch folder; removed at the end when every test passed (kept for a look otherwise).
const fs::path kScratchRoot = caravan::testing::AddScratchRoot("caravan_cli_test_");
using caravan::testing::ReadFile;
using caravan::testing::TestScenario;

const fs::path kCli = fs::path(CARAVAN_BINARY_DIR) / "apps" / "caravan";

struct Result {
  int exit_code = -1;
  std::string out;  // stdout and stderr
};

// A path in the scratch folder where nothing exists yet: the tool creates the run folder itself.
fs::path FreshDir(const std::string& name) { return caravan::testing::VacantPath(kScratchRoot, name); }

Result RunCli(const std::vector<std::string>& args) {
  std::string cmd = kCli.string();
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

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

TEST_F(Cli, InterruptedRunKeepsWhatItWroteAndSaysSo) {
  const fs::path out = FreshDir("interrupted");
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
  // Wait until rows have been flushed, then press Ctrl-C.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::error_code ec;
  while (std::chrono::steady_clock::now() < deadline &&
         !(fs::exists(out / "trajectory.csv", ec) && fs::file_size(out / "trajectory.csv", ec) > 200000)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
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
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), columns);
    ++rows;
  }
  EXPECT_EQ(rows, s["plant_steps"].get<long>());
}

TEST_F(Cli, SchemaPrintsDocsScenarioMd) {
  const Result r = RunCli({"schema"});
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(r.out == ReadFile(fs::path(CARAVAN_SOURCE_DIR) / "docs" / "scenario.md"))
      << "docs/scenario.md is out of date; regenerate it with: build/apps/caravan schema > docs/scenario.md";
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

}  // namespace
