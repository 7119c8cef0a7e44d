// The run folder: CSV and JSON that standard parsers read, with the documented columns; the same
// scenario twice (and its config.json) gives a byte-identical trajectory; an interrupted run keeps
// what it wrote; a failed run names the check.
#include "caravan/io/run_writer.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "caravan/io/scenario.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "testing/scratch_dir.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;

// This process's scratch folder; removed at the end when every test passed (kept for a look otherwise).
const fs::path kScratchRoot = testing::AddScratchRoot("caravan_run_writer_test_");
using testing::ReadFile;
using testing::TestScenario;

fs::path FreshDir(const std::string& name) { return testing::FreshDir(kScratchRoot, name); }

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// Stops the run once the plant time reaches `stop_at`, forwarding everything to a writer.
class StopAt final : public RunObserver {
 public:
  StopAt(RunWriter& writer, double stop_at) : writer_(writer), stop_at_(stop_at) {}
  void OnMpcStep(const MpcStepView& v) override { writer_.OnMpcStep(v); }
  void OnPlantStep(const PlantStepView& v) override {
    writer_.OnPlantStep(v);
    t_ = v.plant.time();
  }
  bool StopRequested() override { return t_ >= stop_at_ - 1e-9; }

 private:
  RunWriter& writer_;
  double stop_at_;
  double t_ = 0.0;
};

RunSummary RunInto(const Scenario& scenario, const fs::path& dir, double stop_at = -1.0) {
  ClosedLoop loop(scenario.config);
  RunWriter writer(dir.string(), scenario);
  RunSummary summary;
  if (stop_at > 0.0) {
    StopAt observer(writer, stop_at);
    summary = loop.Run(&observer);
  } else {
    summary = loop.Run(&writer);
  }
  writer.Finish(summary);
  return summary;
}

TEST(RunWriter, WritesCsvAndJsonThatStandardParsersReadWithTheDocumentedColumns) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const fs::path dir = FreshDir("columns");
  const RunSummary summary = RunInto(scenario, dir);
  ASSERT_EQ(summary.outcome, RunOutcome::kCompleted);
  for (const char* f : {"config.json", "trajectory.csv", "mpc.csv", "summary.json"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  }

  // JSON through nlohmann.
  const auto config = nlohmann::json::parse(ReadFile(dir / "config.json"));
  EXPECT_EQ(config["name"], "short_push");
  EXPECT_EQ(config["robots"].size(), 2u);
  EXPECT_EQ(config["robots"][0]["preset"], "laikago");
  EXPECT_TRUE(config["robots"][0]["mass"].is_number());
  EXPECT_TRUE(config["mpc"]["weights"]["W_p"].is_array());
  const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(s["outcome"], "completed");
  EXPECT_FALSE(s.contains("failure"));
  for (const char* key : {"failure_counts", "payload_tracking", "friction_projection", "landings", "solve_time_ms",
                          "real_time_factor", "mpc_steps", "status_counts"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  for (const char* check : {"grip_lost", "leg_overextension", "foot_in_ditch", "foot_outside_regions", "fallen",
                            "non_finite"}) {
    EXPECT_EQ(s["failure_counts"][check], 0) << check;
  }
  for (const char* key : {"position_error_max_m", "position_error_rms_m", "yaw_error_max_rad", "yaw_error_rms_rad"}) {
    EXPECT_TRUE(s["payload_tracking"][key].is_number()) << key;
  }
  for (const char* key : {"median", "p99", "max"}) EXPECT_GT(s["solve_time_ms"][key].get<double>(), 0.0) << key;
  EXPECT_TRUE(s["friction_projection"]["removed_impulse_Ns"].is_number());
  EXPECT_TRUE(s["landings"]["fallback"].is_number());
  EXPECT_EQ(s["mpc_steps"], summary.mpc_steps);

  // CSV: the header names every documented column, and every row has one field per column.
  const auto traj = Lines(ReadFile(dir / "trajectory.csv"));
  ASSERT_GE(traj.size(), 2u);
  const auto header = SplitCsv(traj[0]);
  auto has = [&header](const std::string& c) { return std::find(header.begin(), header.end(), c) != header.end(); };
  EXPECT_EQ(header[0], "t");
  for (const std::string body : {"payload", "robot1", "robot2"}) {
    for (const char* q : {".p.x", ".p.y", ".p.z", ".q.w", ".q.x", ".q.y", ".q.z", ".v.x", ".v.y", ".v.z", ".w.x",
                          ".w.y", ".w.z"}) {
      EXPECT_TRUE(has(body + q)) << body + q;
    }
  }
  for (const std::string robot : {"robot1", "robot2"}) {
    for (const std::string foot : {"LF", "RF", "LH", "RH"}) {
      EXPECT_TRUE(has(robot + "." + foot + ".contact"));
      for (const char* c : {"x", "y", "z"}) {
        EXPECT_TRUE(has(robot + "." + foot + ".p." + c));
        EXPECT_TRUE(has(robot + "." + foot + ".f." + c));
      }
    }
    for (const char* c : {"x", "y", "z"}) {
      EXPECT_TRUE(has(robot + ".hand.f." + c));
      EXPECT_TRUE(has(robot + ".hand.tau." + c));
    }
  }
  for (const char* c : {"payload.ref.p.x", "payload.ref.p.y", "payload.ref.p.z", "payload.ref.yaw",
                        "robot1.disturbance.f.y", "robot1.disturbance.tau.z", "payload.disturbance.tau.z"}) {
    EXPECT_TRUE(has(c)) << c;
  }
  EXPECT_FALSE(has("robot2.disturbance.f.x"));  // robot 2 is never pushed
  EXPECT_EQ(traj.size(), 1u + 2001u);            // header + one row per plant step, t = 0 .. 2 s
  for (size_t i = 1; i < traj.size(); ++i) ASSERT_EQ(SplitCsv(traj[i]).size(), header.size()) << "row " << i;
  EXPECT_EQ(SplitCsv(traj[1])[0], "0");
  EXPECT_EQ(SplitCsv(traj[1001])[0], "1");
  EXPECT_EQ(SplitCsv(traj.back())[0], "2");

  const auto mpc = Lines(ReadFile(dir / "mpc.csv"));
  const auto mpc_header = SplitCsv(mpc[0]);
  for (const char* c : {"t", "status", "iterations", "cost", "viol.dynamics", "viol.touchdown", "viol.stance",
                        "viol.leg_reach", "viol.arm_reach", "viol.unilateral", "viol.friction", "viol.ditch",
                        "viol.region", "time.derivatives_ms", "time.qp_ms", "time.line_search_ms", "time.total_ms",
                        "used_previous_plan", "robot1.LF.foothold.x", "robot2.RH.foothold.z", "viol.actuator",
                        "extra_iterations", "over_tolerance"}) {
    EXPECT_NE(std::find(mpc_header.begin(), mpc_header.end(), c), mpc_header.end()) << c;
  }
  EXPECT_EQ(static_cast<long>(mpc.size()) - 1, summary.mpc_steps);
  EXPECT_EQ(summary.mpc_steps, 60);  // 30 Hz for 2 s

  // And python3's csv and json modules read them, when python3 is there.
  if (std::system("python3 -c pass > /dev/null 2>&1") != 0) GTEST_SKIP() << "python3 not available";
  const fs::path script = dir / "check.py";
  std::ofstream(script) << R"(import csv, json, math, sys
d = sys.argv[1]
json.load(open(d + '/config.json')); s = json.load(open(d + '/summary.json'))
assert s['outcome'] == 'completed'
for name, key in (('trajectory.csv', 'payload.p.x'), ('mpc.csv', 'cost')):
    rows = list(csv.DictReader(open(d + '/' + name, newline='')))
    assert rows and key in rows[0], name
    for r in rows:
        for k, v in r.items():
            if k == 'over_tolerance':  # text: the first constraint kind over its tolerance, or empty
                assert v in ('', 'dynamics', 'touchdown', 'stance', 'leg_reach', 'arm_reach', 'unilateral',
                             'friction', 'ditch', 'region', 'actuator'), v
            elif k != 'status':
                float(v)
rows = list(csv.DictReader(open(d + '/trajectory.csv', newline='')))
assert len(rows) == 2001
assert all(r['robot1.LF.contact'] in ('0', '1') for r in rows)
q = [float(rows[-1]['payload.q.' + c]) for c in 'wxyz']
assert abs(math.sqrt(sum(x * x for x in q)) - 1) < 1e-6
# summary.json's largest hand wrench per robot is the largest of trajectory.csv's rows (and not 0).
assert len(s['hand_wrench']) == 2
for i, peak in enumerate(s['hand_wrench'], start=1):
    for key, col in (('max_force_N', 'f'), ('max_torque_Nm', 'tau')):
        m = max(math.sqrt(sum(float(r['robot%d.hand.%s.%s' % (i, col, c)]) ** 2 for c in 'xyz')) for r in rows)
        assert m > 0 and abs(peak[key] - m) <= 1e-6 * m, (i, key, peak[key], m)
# summary.json's largest leg joint torques per robot are those of trajectory.csv's rows, recomputed
# here independently: the leg's inverse kinematics in closed form, the torques by virtual work
# (tau_j = -f_B . dp/dq_j by central differences of the forward kinematics).
c = json.load(open(d + '/config.json'))
def fk(q, d_, l1, l2, side):
    x = -l1 * math.sin(q[1]) - l2 * math.sin(q[1] + q[2]); z = -l1 * math.cos(q[1]) - l2 * math.cos(q[1] + q[2])
    y = side * d_; co, si = math.cos(q[0]), math.sin(q[0])
    return (x, co * y - si * z, si * y + co * z)
def ik(p, d_, l1, l2, side):
    z = -math.sqrt(p[1] ** 2 + p[2] ** 2 - d_ ** 2)
    q1 = math.atan2(p[2], p[1]) - math.atan2(z, side * d_)
    q3 = -math.acos((p[0] ** 2 + z ** 2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2))
    return (q1, math.atan2(-p[0], -z) - math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3)), q3)
def rot_t(q, v):  # R(q)' v
    w, x, y, z = q
    R = ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
         (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
         (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
    return [sum(R[k][j] * v[k] for k in range(3)) for j in range(3)]
assert len(s['joint_torque']) == 2
for i, peak in enumerate(s['joint_torque'], start=1):
    rb = c['robots'][i - 1]
    geo = (rb['hip_offset'], rb['thigh_length'], rb['calf_length'])
    m = [0.0, 0.0, 0.0]
    for r in rows:
        q = [float(r['robot%d.q.%s' % (i, k)]) for k in 'wxyz']
        p = [float(r['robot%d.p.%s' % (i, k)]) for k in 'xyz']
        for n, foot in enumerate(('LF', 'RF', 'LH', 'RH')):
            f = [float(r['robot%d.%s.f.%s' % (i, foot, k)]) for k in 'xyz']
            if not any(f): continue
            side = 1.0 if foot in ('LF', 'LH') else -1.0
            pf = [float(r['robot%d.%s.p.%s' % (i, foot, k)]) for k in 'xyz']
            pH = [a - b for a, b in zip(rot_t(q, [a - b for a, b in zip(pf, p)]), rb['hips'][n])]
            qj = ik(pH, *geo, side)
            assert max(abs(a - b) for a, b in zip(fk(qj, *geo, side), pH)) < 1e-9
            fB = rot_t(q, f)
            for j in range(3):
                h = 1e-6; qp = list(qj); qm = list(qj); qp[j] += h; qm[j] -= h
                dp = [(a - b) / (2 * h) for a, b in zip(fk(qp, *geo, side), fk(qm, *geo, side))]
                m[j] = max(m[j], abs(sum(a * b for a, b in zip(fB, dp))))
    assert peak['unreachable_foot_steps'] == 0, peak
    for j, kind in enumerate(('hip', 'thigh', 'calf')):
        assert abs(peak['max_Nm'][kind] - m[j]) <= 1e-6 * (1 + m[j]), (i, kind, peak['max_Nm'][kind], m[j])
        limit = rb[kind + '_torque_limit']
        assert peak['limit_Nm'][kind] == limit and abs(peak['max_ratio'][kind] - peak['max_Nm'][kind] / limit) <= 1e-12, (i, kind)
    assert m[2] > 0  # the knees carry the weight
)";
  const std::string cmd = "python3 " + script.string() + " " + dir.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(RunWriter, PayloadEstimationAppendsItsColumnsAndSummarizesTheEstimateAndTheSag) {
  Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const std::vector<std::string> without = TrajectoryColumns(scenario.config);
  scenario.config.payload_estimation.enabled = true;
  scenario.config.mismatch.payload_mass = 20.0;
  const std::vector<std::string> with = TrajectoryColumns(scenario.config);
  // Only appended: every existing column keeps its place.
  ASSERT_EQ(with.size(), without.size() + 5);
  EXPECT_TRUE(std::equal(without.begin(), without.end(), with.begin()));
  EXPECT_EQ(with[without.size()], "payload.estimate.mass");
  EXPECT_EQ(with.back(), "payload.estimate.mass_std");

  const fs::path dir = FreshDir("estimate");
  const RunSummary summary = RunInto(scenario, dir);
  ASSERT_EQ(summary.outcome, RunOutcome::kCompleted);
  const auto traj = Lines(ReadFile(dir / "trajectory.csv"));
  EXPECT_EQ(SplitCsv(traj[0]), with);
  const auto last = SplitCsv(traj.back());
  ASSERT_EQ(last.size(), with.size());
  ASSERT_TRUE(summary.payload_estimate.has_value());
  EXPECT_NEAR(std::stod(last[without.size()]), summary.payload_estimate->mass, 1e-6 * summary.payload_estimate->mass);
  const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(s["payload_estimate"]["plant_mass_kg"], 20.0);
  EXPECT_EQ(s["payload_estimate"]["model_mass_kg"], 16.0);
  EXPECT_NEAR(s["payload_estimate"]["mass_kg"].get<double>(), summary.payload_estimate->mass, 1e-9);
  EXPECT_EQ(s["payload_sag"]["from_s"], 0.0);  // a 2 s run: the whole run is the window
  EXPECT_NEAR(s["payload_sag"]["mean_m"].get<double>(), summary.payload_sag, 1e-12);
}

TEST(RunWriter, SameScenarioTwiceGivesAByteIdenticalTrajectory) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const fs::path a = FreshDir("det_a"), b = FreshDir("det_b");
  RunInto(scenario, a);
  RunInto(LoadScenarioFile(TestScenario("short_push.yaml")), b);
  const std::string ta = ReadFile(a / "trajectory.csv"), tb = ReadFile(b / "trajectory.csv");
  ASSERT_GT(ta.size(), 100000u);
  EXPECT_TRUE(ta == tb) << "trajectory.csv differs between two runs of the same scenario";
  EXPECT_EQ(ReadFile(a / "config.json"), ReadFile(b / "config.json"));
}

TEST(RunWriter, ConfigJsonReproducesTheRun) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const fs::path a = FreshDir("repro_a"), b = FreshDir("repro_b");
  RunInto(scenario, a);
  const Scenario again = LoadScenarioFile((a / "config.json").string());
  RunInto(again, b);
  EXPECT_EQ(ReadFile(b / "config.json"), ReadFile(a / "config.json"));
  EXPECT_TRUE(ReadFile(a / "trajectory.csv") == ReadFile(b / "trajectory.csv"))
      << "running config.json does not reproduce the trajectory";
}

TEST(RunWriter, InterruptedRunKeepsWhatItWrote) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const fs::path dir = FreshDir("interrupted");
  const RunSummary summary = RunInto(scenario, dir, 0.5);
  EXPECT_EQ(summary.outcome, RunOutcome::kInterrupted);
  const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(s["outcome"], "interrupted");
  const auto traj = Lines(ReadFile(dir / "trajectory.csv"));
  EXPECT_EQ(traj.size(), 1u + 501u);  // t = 0 .. 0.5 s
  EXPECT_EQ(SplitCsv(traj.back())[0], "0.5");
}

TEST(RunWriter, FailedRunNamesTheCheckTheBodyAndTheTime) {
  const Scenario scenario = LoadScenarioFile(TestScenario("knockdown.yaml"));
  const fs::path dir = FreshDir("failed");
  const RunSummary summary = RunInto(scenario, dir);
  ASSERT_EQ(summary.outcome, RunOutcome::kFailed);
  ASSERT_TRUE(summary.failure.has_value());
  EXPECT_GT(summary.failure->time, 0.3);  // the shove starts at 0.3 s
  const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(s["outcome"], "failed");
  EXPECT_EQ(s["failure"]["check"], ToString(summary.failure->check));
  EXPECT_EQ(s["failure"]["body"], BodyName(summary.failure->body));
  EXPECT_DOUBLE_EQ(s["failure"]["time"].get<double>(), summary.failure->time);
  EXPECT_NE(s["failure"]["message"].get<std::string>().find(ToString(summary.failure->check)), std::string::npos);
  EXPECT_GE(s["failure_counts"][ToString(summary.failure->check)].get<long>(), 1);
  // The run stopped at the failure: the last row is the failing state.
  const auto traj = Lines(ReadFile(dir / "trajectory.csv"));
  EXPECT_NEAR(std::stod(SplitCsv(traj.back())[0]), summary.failure->time, 1e-9);
}

// An output that cannot take the header (trajectory.csv or mpc.csv is /dev/full, as on a full
// disk) ends the run before it starts, with the file and the OS error named.
TEST(RunWriter, AWriteToAFullDiskThrowsNamingTheFileAndTheOsError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  for (const char* name : {"trajectory.csv", "mpc.csv"}) {
    const fs::path dir = FreshDir(std::string("full_") + name);
    fs::create_symlink("/dev/full", dir / name);
    try {
      RunWriter writer(dir.string(), scenario);
      ADD_FAILURE() << "no error for " << name << " on /dev/full";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "cannot write " + (dir / name).string() + ": " + std::strerror(ENOSPC));
    }
  }
}

TEST(RunWriter, ARunningSummaryComesFirstAndTheFinalOneStatesTheRows) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  {
    const fs::path dir = FreshDir("running");
    RunWriter writer(dir.string(), scenario);
    const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
    EXPECT_EQ(s["outcome"], "running");
    EXPECT_EQ(s["scenario"], "short_push");
    EXPECT_FALSE(fs::exists(dir / "summary.json.tmp"));
    EXPECT_FALSE(fs::exists(dir / "config.json.tmp"));
  }
  const fs::path dir = FreshDir("rows");
  const RunSummary summary = RunInto(scenario, dir, 0.5);
  const auto s = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(s["outcome"], "interrupted");
  EXPECT_EQ(s["rows"]["trajectory"], 501);
  EXPECT_EQ(s["rows"]["mpc"], summary.mpc_steps);
  EXPECT_EQ(Lines(ReadFile(dir / "trajectory.csv")).size(), 1u + 501u);
  EXPECT_EQ(static_cast<long>(Lines(ReadFile(dir / "mpc.csv")).size()), 1 + summary.mpc_steps);
  EXPECT_FALSE(fs::exists(dir / "summary.json.tmp"));
}

TEST(RunWriter, UnfinishedRunReasonNamesWhatIsMissing) {
  const Scenario scenario = LoadScenarioFile(TestScenario("short_push.yaml"));
  const fs::path dir = FreshDir("unfinished");
  RunInto(scenario, dir, 0.2);
  EXPECT_EQ(UnfinishedRunReason(dir.string()), "");
  const std::string summary = ReadFile(dir / "summary.json");
  const std::string mpc = ReadFile(dir / "mpc.csv");

  // A row more in mpc.csv than the summary states.
  std::ofstream(dir / "mpc.csv", std::ios::app) << Lines(mpc).back() << "\n";
  EXPECT_NE(UnfinishedRunReason(dir.string()).find("mpc.csv has"), std::string::npos);
  std::ofstream(dir / "mpc.csv", std::ios::binary | std::ios::trunc) << mpc;

  std::ofstream(dir / "summary.json", std::ios::trunc) << RunningSummaryToJson(scenario);
  EXPECT_NE(UnfinishedRunReason(dir.string()).find("still running"), std::string::npos);
  std::ofstream(dir / "summary.json", std::ios::trunc) << "{\"outcome\": \"io_error\", \"io_error\": \"cannot write x: y\"}";
  EXPECT_NE(UnfinishedRunReason(dir.string()).find("write error (cannot write x: y)"), std::string::npos);
  std::ofstream(dir / "summary.json", std::ios::trunc) << "{\"outcome\": ";
  EXPECT_NE(UnfinishedRunReason(dir.string()).find("not valid JSON"), std::string::npos);
  // A summary from before the rows were stated is taken as it is.
  std::ofstream(dir / "summary.json", std::ios::trunc) << "{\"outcome\": \"completed\"}";
  EXPECT_EQ(UnfinishedRunReason(dir.string()), "");
  fs::remove(dir / "summary.json");
  EXPECT_NE(UnfinishedRunReason(dir.string()).find("no summary.json"), std::string::npos);
  std::ofstream(dir / "summary.json", std::ios::trunc) << summary;
  EXPECT_EQ(UnfinishedRunReason(dir.string()), "");
}

TEST(RunWriter, DefaultRunDirectoryNamesTheScenarioAndAvoidsExistingFolders) {
  const fs::path root = FreshDir("runs_root");
  const std::string a = DefaultRunDirectory("push", root.string());
  EXPECT_EQ(fs::path(a).parent_path(), root);
  EXPECT_EQ(fs::path(a).filename().string().rfind("push-", 0), 0u);
  fs::create_directories(a);
  const std::string b = DefaultRunDirectory("push", root.string());
  EXPECT_NE(a, b);
}

}  // namespace
}  // namespace caravan
