// `caravan sweep`: randomized robustness trials of one scenario (see caravan/io/sweep.hpp).
#include "caravan/io/sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "caravan/sim/failures.hpp"
#include "replay_internal.hpp"

extern char** environ;

namespace caravan {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr double kPi = 3.14159265358979323846;
constexpr long kMaxTrials = 1000000;

// The shortest text that reads back as the same double ("nan" for NaN).
std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string TrialName(long index) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%04ld", index);
  return buf;
}

// 'text' for /bin/sh: single quotes, each ' written as '\''.
std::string ShellQuote(const std::string& text) {
  std::string out = "'";
  for (const char c : text) {
    if (c == '\'') {
      out.append("'\\''");
    } else {
      out.push_back(c);
    }
  }
  out.push_back('\'');
  return out;
}

bool ParseDouble(const std::string& text, double* v) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  const auto res = std::from_chars(begin, end, *v);
  return res.ec == std::errc() && res.ptr == end && std::isfinite(*v);
}

// "LO:HI" or "V" into `range`; "" on success, else the problem.
std::string ParseRange(const std::string& option, const std::string& text, SweepRange* range) {
  const size_t colon = text.find(':');
  const std::string lo = colon == std::string::npos ? text : text.substr(0, colon);
  const std::string hi = colon == std::string::npos ? text : text.substr(colon + 1);
  std::string prefix = option;
  prefix.append(": '").append(text).append("': ");
  if (!ParseDouble(lo, &range->lo) || !ParseDouble(hi, &range->hi)) {
    return prefix + "expected a number V or a range LO:HI of finite numbers";
  }
  if (range->lo > range->hi) return prefix + "LO must not exceed HI";
  return "";
}

// One uniform in [0, 1) from the generator's raw output: its top 53 bits.
double Uniform01(std::mt19937_64& gen) { return static_cast<double>(gen() >> 11) * 0x1.0p-53; }

double Draw(std::mt19937_64& gen, const SweepRange& r) {
  const double u = Uniform01(gen);  // drawn even when fixed: the draws after it stay where they are
  return r.Fixed() ? r.lo : r.lo + (r.hi - r.lo) * u;
}

std::uint64_t SplitMix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double PlantPayloadMass(const SimulationConfig& config) {
  return config.mismatch.payload_mass.value_or(config.team.payload.mass);
}

std::string WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) return "cannot write " + path.string();
  return "";
}

bool ReadText(const fs::path& path, std::string* text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  *text = s.str();
  return true;
}

// A number of summary.json; null (how it writes NaN, e.g. a velocity error of a run shorter than
// velocity_error_from) is NaN.
double Number(const Json& j, const char* key) {
  const Json& v = j.at(key);
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  return v.get<double>();
}

Json RangeJson(const SweepRange& r) { return Json::array({r.lo, r.hi}); }

bool RangeFromJson(const Json& j, SweepRange* r) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number()) return false;
  r->lo = j[0].get<double>();
  r->hi = j[1].get<double>();
  return true;
}

// The parameters as trials.csv and the plots name them.
struct ParamInfo {
  const char* name;    // "push_magnitude"
  const char* column;  // "push_magnitude_N"
  const char* label;   // "push magnitude [N]"
  SweepRange SweepSpec::*range;  // nullptr for push_body
  double SweepTrial::*value;
};

const std::vector<ParamInfo>& Params() {
  static const std::vector<ParamInfo> params = {
      {"push_body", "push_body", "pushed body", nullptr, nullptr},
      {"push_magnitude", "push_magnitude_N", "push magnitude [N]", &SweepSpec::push_magnitude,
       &SweepTrial::push_magnitude},
      {"push_direction", "push_direction_deg", "push direction [deg]", &SweepSpec::push_direction,
       &SweepTrial::push_direction},
      {"push_start", "push_start_s", "push start [s]", &SweepSpec::push_start, &SweepTrial::push_start},
      {"push_duration", "push_duration_s", "push duration [s]", &SweepSpec::push_duration,
       &SweepTrial::push_duration},
      {"mass_error", "mass_error", "plant payload mass error (fraction)", &SweepSpec::mass_error,
       &SweepTrial::mass_error},
      {"friction", "friction", "plant friction mu", &SweepSpec::friction, &SweepTrial::friction},
  };
  return params;
}

// About sqrt(n) bins, 1 to 10.
int BinCount(long finished) {
  return std::clamp(static_cast<int>(std::lround(std::sqrt(static_cast<double>(std::max(finished, 1L))))), 1, 10);
}

}  // namespace

std::string ResolveSweepSpec(const SweepArgs& args, const Scenario& scenario, SweepSpec* spec) {
  const SimulationConfig& config = scenario.config;
  SweepSpec s;
  if (args.trials < 1 || args.trials > kMaxTrials) {
    return "--trials: " + std::to_string(args.trials) + ": must be from 1 to " + std::to_string(kMaxTrials);
  }
  s.trials = args.trials;
  s.seed = args.seed;

  // Defaults from the scenario: its first push's start and duration, robot 1's gait period there.
  double t0 = 0.4 * config.duration;
  double duration = 0.8;
  if (!config.disturbances.empty()) {
    const auto first = std::min_element(config.disturbances.begin(), config.disturbances.end(),
                                        [](const Disturbance& a, const Disturbance& b) {
                                          return a.start_time < b.start_time;
                                        });
    t0 = first->start_time;
    duration = first->duration;
  }
  const double period = config.gaits.empty() ? 0.5 : config.gaits[0].GaitAt(t0).period;
  t0 = std::min(t0, config.duration);
  s.push_magnitude = {0.0, 400.0};
  s.push_direction = {0.0, 360.0};
  s.push_start = {t0, std::min(t0 + period, config.duration)};
  s.push_duration = {duration, duration};
  const double plant_mass = PlantPayloadMass(config);
  s.mass_error.lo = s.mass_error.hi = plant_mass / config.team.payload.mass - 1.0;
  s.friction.lo = s.friction.hi = config.plant.mu;
  for (int i = 1; i <= config.team.num_robots(); ++i) s.push_bodies.push_back("robot" + std::to_string(i));

  struct Option {
    const char* name;
    const std::string* text;
    SweepRange* range;
  };
  for (const Option& o : {Option{"--push-magnitude", &args.push_magnitude, &s.push_magnitude},
                          Option{"--push-direction", &args.push_direction, &s.push_direction},
                          Option{"--push-start", &args.push_start, &s.push_start},
                          Option{"--push-duration", &args.push_duration, &s.push_duration},
                          Option{"--mass-error", &args.mass_error, &s.mass_error},
                          Option{"--friction", &args.friction, &s.friction}}) {
    if (o.text->empty()) continue;
    if (std::string e = ParseRange(o.name, *o.text, o.range); !e.empty()) return e;
  }
  s.set_mass = !args.mass_error.empty();
  s.set_friction = !args.friction.empty();
  auto bad = [](const char* option, const std::string& text, const char* problem) {
    std::string m = option;
    m.append(": '").append(text).append("': ").append(problem);
    return m;
  };
  if (s.push_magnitude.lo < 0.0) return bad("--push-magnitude", args.push_magnitude, "must be >= 0 (newtons)");
  if (s.push_duration.lo < 0.0) return bad("--push-duration", args.push_duration, "must be >= 0 (seconds)");
  if (s.push_start.lo < 0.0 || s.push_start.hi > config.duration) {
    std::string m = "must lie in [0, ";
    m.append(Num(config.duration)).append("] s, the scenario's duration");
    return bad("--push-start", args.push_start.empty() ? Num(s.push_start.lo) + ":" + Num(s.push_start.hi)
                                                         : args.push_start,
               m.c_str());
  }
  if (s.mass_error.lo <= -1.0) {
    return bad("--mass-error", args.mass_error, "must be > -1 (a fraction of the payload mass; -1 is no mass)");
  }
  if (s.friction.lo < 0.0) return bad("--friction", args.friction, "must be >= 0");

  if (!args.push_body.empty()) {
    s.push_bodies.clear();
    std::stringstream list(args.push_body);
    std::string body;
    while (std::getline(list, body, ',')) {
      bool known = body == "payload";
      if (body.rfind("robot", 0) == 0 && body.size() > 5) {
        int i = 0;
        const auto res = std::from_chars(body.data() + 5, body.data() + body.size(), i);
        known = res.ec == std::errc() && res.ptr == body.data() + body.size() && i >= 1 &&
                i <= config.team.num_robots() && body[5] != '0';
      }
      if (!known) {
        std::string m = "unknown body '";
        m.append(body).append("': expected payload or robot1 to robot").append(std::to_string(config.team.num_robots()));
        return bad("--push-body", args.push_body, m.c_str());
      }
      if (std::find(s.push_bodies.begin(), s.push_bodies.end(), body) != s.push_bodies.end()) {
        return bad("--push-body", args.push_body, ("'" + body + "' is given twice").c_str());
      }
      s.push_bodies.push_back(body);
    }
    if (s.push_bodies.empty() || args.push_body.back() == ',') {
      return bad("--push-body", args.push_body, "expected a comma-separated list of payload | robot<i>");
    }
  }
  *spec = s;
  return "";
}

std::uint64_t TrialSeed(std::uint64_t seed, long index) {
  return SplitMix64(SplitMix64(seed) ^ static_cast<std::uint64_t>(index));
}

SweepTrial SampleTrial(const SweepSpec& spec, long index) {
  SweepTrial t;
  t.index = index;
  t.seed = TrialSeed(spec.seed, index);
  std::mt19937_64 gen(t.seed);
  const size_t k = spec.push_bodies.size();
  const size_t body = std::min(static_cast<size_t>(Uniform01(gen) * static_cast<double>(k)), k - 1);
  t.push_body = spec.push_bodies[body];
  t.push_magnitude = Draw(gen, spec.push_magnitude);
  t.push_direction = Draw(gen, spec.push_direction);
  t.push_start = Draw(gen, spec.push_start);
  t.push_duration = Draw(gen, spec.push_duration);
  t.mass_error = Draw(gen, spec.mass_error);
  t.friction = Draw(gen, spec.friction);
  return t;
}

std::string TrialScenarioYaml(const std::string& scenario_yaml, const Scenario& scenario, const SweepSpec& spec,
                              const SweepTrial& trial) {
  YAML::Node root = YAML::Load(scenario_yaml);
  // The push in the horizontal plane, direction measured from +x towards +y.
  const double angle = trial.push_direction * kPi / 180.0;
  YAML::Node force(YAML::NodeType::Sequence);
  force.push_back(Num(trial.push_magnitude * std::cos(angle)));
  force.push_back(Num(trial.push_magnitude * std::sin(angle)));
  force.push_back("0");
  force.SetStyle(YAML::EmitterStyle::Flow);
  YAML::Node push(YAML::NodeType::Map);
  push["body"] = trial.push_body;
  push["at"] = Num(trial.push_start);
  push["duration"] = Num(trial.push_duration);
  push["force"] = force;
  push.SetStyle(YAML::EmitterStyle::Flow);
  YAML::Node disturbances(YAML::NodeType::Sequence);
  disturbances.push_back(push);
  root["disturbances"] = disturbances;
  if (spec.set_mass) {
    // The plant's payload only: the controller keeps payload.mass.
    root["mismatch"]["payload_mass"] = Num((1.0 + trial.mass_error) * scenario.config.team.payload.mass);
  }
  if (spec.set_friction) {
    // The plant's ground only (plant.mu): the controller's friction cone keeps mpc.mu.
    YAML::Node plant = root["plant"];
    if (plant && plant.IsScalar()) {
      const std::string model = plant.as<std::string>();
      YAML::Node map(YAML::NodeType::Map);
      map["model"] = model;
      root["plant"] = map;
    }
    root["plant"]["mu"] = Num(trial.friction);
  }
  YAML::Emitter out;
  out << root;
  std::string text = "# caravan sweep: trial ";
  text.append(std::to_string(trial.index)).append(" of ").append(scenario.name);
  text.append(" (trial seed ").append(std::to_string(trial.seed)).append(")\n");
  text.append(out.c_str()).append("\n");
  return text;
}

std::string EmitSweep(const std::string& dir, const std::string& scenario_yaml, const Scenario& scenario,
                      const SweepSpec& spec, const std::string& caravan_path) {
  std::error_code ec;
  if (fs::exists(dir, ec) && (!fs::is_directory(dir, ec) || !fs::is_empty(dir, ec))) {
    return "the sweep folder " + dir + " exists and is not an empty folder; choose another";
  }
  // Every trial's scenario first, each loaded back: a bad one stops the sweep before anything is written.
  std::vector<SweepTrial> trials;
  std::vector<std::string> texts;
  for (long i = 0; i < spec.trials; ++i) {
    trials.push_back(SampleTrial(spec, i));
    texts.push_back(TrialScenarioYaml(scenario_yaml, scenario, spec, trials.back()));
    try {
      LoadScenarioText(texts.back(), "trial " + std::to_string(i));
    } catch (const ScenarioError& e) {
      return std::string("a trial's scenario does not load: ") + e.what();
    }
  }
  fs::create_directories(fs::path(dir) / "trials", ec);
  if (ec) return "cannot create " + dir + "/trials: " + ec.message();

  Json j;
  j["scenario"] = scenario.name;
  j["source"] = scenario.source;
  j["trials"] = spec.trials;
  j["seed"] = spec.seed;
  Json& ranges = j["ranges"] = Json::object();
  for (const ParamInfo& p : Params()) {
    if (p.range) ranges[p.name] = RangeJson(spec.*p.range);
  }
  j["push_bodies"] = spec.push_bodies;
  j["set_mass"] = spec.set_mass;
  j["set_friction"] = spec.set_friction;
  Json& list = j["trial_parameters"] = Json::array();
  std::string tasks;
  for (size_t i = 0; i < trials.size(); ++i) {
    const SweepTrial& t = trials[i];
    Json row{{"index", t.index}, {"seed", t.seed}, {"push_body", t.push_body}};
    for (const ParamInfo& p : Params()) {
      if (p.value) row[p.name] = t.*p.value;
    }
    list.push_back(row);
    const std::string name = TrialName(t.index);
    const fs::path trial_dir = fs::path(dir) / "trials" / name;
    fs::create_directories(trial_dir, ec);
    if (ec) return "cannot create " + trial_dir.string() + ": " + ec.message();
    if (std::string e = WriteText(trial_dir / "scenario.yaml", texts[i]); !e.empty()) return e;
    const std::string rel = "trials/" + name;
    tasks.append(ShellQuote(caravan_path)).append(" run ").append(rel).append("/scenario.yaml --out ");
    tasks.append(rel).append("/run --overwrite --summary-only > ").append(rel).append("/log.txt 2>&1\n");
  }
  if (std::string e = WriteText(fs::path(dir) / "sweep.json", j.dump(2) + "\n"); !e.empty()) return e;
  if (std::string e = WriteText(fs::path(dir) / "tasks.txt", tasks); !e.empty()) return e;
  const std::string abs_dir = fs::absolute(dir, ec).lexically_normal().string();
  std::string slurm = "#!/bin/sh\n# caravan sweep: one trial per Slurm array task (line $SLURM_ARRAY_TASK_ID of tasks.txt).\n";
  slurm.append("# Submit with: sbatch slurm.sh   then: caravan sweep --collect ").append(ShellQuote(abs_dir)).append("\n");
  slurm.append("#SBATCH --job-name=caravan-sweep\n#SBATCH --array=1-").append(std::to_string(spec.trials)).append("\n");
  slurm.append("cd \"${CARAVAN_SWEEP_DIR:-").append(abs_dir).append("}\" || exit 2\n");
  slurm.append("line=$(sed -n \"${SLURM_ARRAY_TASK_ID}p\" tasks.txt)\n");
  slurm.append("[ -n \"$line\" ] || { echo \"slurm.sh: no line ${SLURM_ARRAY_TASK_ID} in tasks.txt\" >&2; exit 2; }\n");
  slurm.append("exec /bin/sh -c \"$line\"\n");
  if (std::string e = WriteText(fs::path(dir) / "slurm.sh", slurm); !e.empty()) return e;
  fs::permissions(fs::path(dir) / "slurm.sh", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add, ec);
  return "";
}

long RunSweepTasks(const std::string& dir, int jobs, const volatile std::sig_atomic_t* stop,
                   const SweepProgress& progress) {
  std::vector<std::string> lines;
  {
    std::ifstream in(fs::path(dir) / "tasks.txt");
    for (std::string line; std::getline(in, line);) {
      if (!line.empty()) lines.push_back(line);
    }
  }
  const long total = static_cast<long>(lines.size());
  jobs = std::max(jobs, 1);
  std::vector<pid_t> running;
  long next = 0, finished = 0;
  bool forwarded = false;
  while (true) {
    while (*stop == 0 && static_cast<int>(running.size()) < jobs && next < total) {
      const std::string& line = lines[static_cast<size_t>(next++)];
      posix_spawn_file_actions_t actions;
      posix_spawnattr_t attr;
      posix_spawn_file_actions_init(&actions);
      posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
      posix_spawnattr_init(&attr);
      // Its own process group: a terminal's Ctrl-C reaches the sweep only, which lets the trial finish.
      posix_spawnattr_setpgroup(&attr, 0);
      sigset_t defaults;
      sigemptyset(&defaults);
      sigaddset(&defaults, SIGINT);
      sigaddset(&defaults, SIGTERM);
      posix_spawnattr_setsigdefault(&attr, &defaults);
      posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);
      std::string sh = "/bin/sh", dash_c = "-c", cmd = line;
      char* argv[] = {sh.data(), dash_c.data(), cmd.data(), nullptr};
      pid_t pid = 0;
      const int rc = posix_spawn(&pid, "/bin/sh", &actions, &attr, argv, environ);
      posix_spawn_file_actions_destroy(&actions);
      posix_spawnattr_destroy(&attr);
      if (rc == 0) {
        running.push_back(pid);
      } else {
        ++finished;  // collect reports it as not run
      }
    }
    if (running.empty()) break;
    if (*stop >= 2 && !forwarded) {
      for (const pid_t pid : running) ::kill(-pid, SIGINT);
      forwarded = true;
    }
    bool reaped = false;
    for (size_t i = 0; i < running.size();) {
      int status = 0;
      const pid_t r = ::waitpid(running[i], &status, WNOHANG);
      if (r == running[i] || (r < 0 && errno == ECHILD)) {
        running.erase(running.begin() + static_cast<std::ptrdiff_t>(i));
        ++finished;
        reaped = true;
      } else {
        ++i;
      }
    }
    if (progress) progress(finished, total, static_cast<long>(running.size()));
    if (!reaped) {
      const timespec pause{0, 50 * 1000 * 1000};
      nanosleep(&pause, nullptr);
    }
  }
  if (progress) progress(finished, total, 0);
  return next;
}

std::optional<SweepTable> CollectSweep(const std::string& dir, std::string* error) {
  const fs::path sweep_path = fs::path(dir) / "sweep.json";
  std::string text;
  if (!ReadText(sweep_path, &text)) {
    *error = "cannot read " + sweep_path.string() + " (not a sweep folder written by caravan sweep --emit?)";
    return std::nullopt;
  }
  SweepTable table;
  try {
    const Json j = Json::parse(text);
    table.scenario = j.at("scenario").get<std::string>();
    table.spec.trials = j.at("trials").get<long>();
    table.spec.seed = j.at("seed").get<std::uint64_t>();
    for (const ParamInfo& p : Params()) {
      if (p.range && !RangeFromJson(j.at("ranges").at(p.name), &(table.spec.*p.range))) {
        throw std::runtime_error(std::string("ranges.") + p.name + " is not [lo, hi]");
      }
    }
    table.spec.push_bodies = j.at("push_bodies").get<std::vector<std::string>>();
    table.spec.set_mass = j.at("set_mass").get<bool>();
    table.spec.set_friction = j.at("set_friction").get<bool>();
    for (const Json& row : j.at("trial_parameters")) {
      SweepResult r;
      r.trial.index = row.at("index").get<long>();
      r.trial.seed = row.at("seed").get<std::uint64_t>();
      r.trial.push_body = row.at("push_body").get<std::string>();
      for (const ParamInfo& p : Params()) {
        if (p.value) r.trial.*p.value = row.at(p.name).get<double>();
      }
      table.rows.push_back(r);
    }
  } catch (const std::exception& e) {
    *error = sweep_path.string() + ": " + e.what();
    return std::nullopt;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (SweepResult& r : table.rows) {
    r.failure_time = nan;
    const fs::path summary_path = fs::path(dir) / "trials" / TrialName(r.trial.index) / "run" / "summary.json";
    std::string summary_text;
    if (!ReadText(summary_path, &summary_text)) {
      r.outcome = "not_run";
      continue;
    }
    try {
      const Json s = Json::parse(summary_text);
      r.outcome = s.at("outcome").get<std::string>();
      if (r.outcome == "running") {
        r.outcome = "unfinished";
        continue;
      }
      if (s.contains("failure")) {
        const Json& f = s["failure"];
        r.failure_check = f.at("check").get<std::string>();
        r.failure_body = f.at("body").get<std::string>();
        r.failure_time = Number(f, "time");
      }
      r.simulated_time = Number(s, "simulated_time");
      const Json& p = s.at("payload_tracking");
      r.payload_max_displacement = Number(p, "max_displacement_m");
      r.position_error_max = Number(p, "position_error_max_m");
      r.position_error_rms = Number(p, "position_error_rms_m");
      r.yaw_error_max = Number(p, "yaw_error_max_rad");
      r.velocity_error_mean = Number(p, "velocity_error_mean_mps");
    } catch (const std::exception&) {
      const SweepTrial trial = r.trial;
      r = SweepResult{};
      r.trial = trial;
      r.failure_time = nan;
      r.outcome = "bad_summary";
    }
  }
  return table;
}

std::string SweepTableCsv(const SweepTable& table) {
  std::string csv = "index,seed";
  for (const ParamInfo& p : Params()) csv.append(",").append(p.column);
  csv.append(",outcome,survived,failure_check,failure_body,failure_time_s,simulated_time_s,payload_max_displacement_m,"
             "position_error_max_m,position_error_rms_m,yaw_error_max_rad,velocity_error_mean_mps\n");
  for (const SweepResult& r : table.rows) {
    csv.append(std::to_string(r.trial.index)).append(",").append(std::to_string(r.trial.seed)).append(",");
    csv.append(r.trial.push_body);
    for (const ParamInfo& p : Params()) {
      if (p.value) csv.append(",").append(Num(r.trial.*p.value));
    }
    csv.append(",").append(r.outcome).append(",").append(r.Finished() ? (r.Survived() ? "1" : "0") : "");
    csv.append(",").append(r.failure_check).append(",").append(r.failure_body);
    if (r.Finished()) {
      for (const double v : {r.failure_time, r.simulated_time, r.payload_max_displacement, r.position_error_max,
                             r.position_error_rms, r.yaw_error_max, r.velocity_error_mean}) {
        csv.append(",").append(Num(v));
      }
    } else {
      csv.append(",,,,,,,");
    }
    csv.append("\n");
  }
  return csv;
}

std::vector<SurvivalBin> SurvivalByValue(const std::vector<double>& value, const std::vector<bool>& survived,
                                         double lo, double hi, int bins) {
  bins = std::max(bins, 1);
  std::vector<SurvivalBin> out(static_cast<size_t>(bins));
  const double width = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) {
    SurvivalBin& bin = out[static_cast<size_t>(b)];
    bin.lo = lo + width * b;
    bin.hi = b + 1 == bins ? hi : lo + width * (b + 1);
    bin.label = Num(bin.lo) + "-" + Num(bin.hi);
  }
  for (size_t i = 0; i < value.size() && i < survived.size(); ++i) {
    if (value[i] < lo || value[i] > hi) continue;
    int b = width > 0.0 ? static_cast<int>((value[i] - lo) / width) : 0;
    b = std::clamp(b, 0, bins - 1);
    ++out[static_cast<size_t>(b)].trials;
    if (survived[i]) ++out[static_cast<size_t>(b)].survived;
  }
  return out;
}

std::optional<double> LargestValueSurvivedAtRate(const std::vector<double>& value, const std::vector<bool>& survived,
                                                 double rate) {
  std::vector<std::pair<double, bool>> trials;
  for (size_t i = 0; i < value.size() && i < survived.size(); ++i) trials.emplace_back(value[i], survived[i]);
  std::sort(trials.begin(), trials.end());
  std::optional<double> best;
  long count = 0, alive = 0;
  for (size_t i = 0; i < trials.size(); ++i) {
    ++count;
    if (trials[i].second) ++alive;
    // Equal values are counted together: the rate is of every trial at or below the value.
    if (i + 1 < trials.size() && trials[i + 1].first == trials[i].first) continue;
    if (static_cast<double>(alive) >= rate * static_cast<double>(count)) best = trials[i].first;
  }
  return best;
}

std::vector<std::string> VariedParameters(const SweepSpec& spec) {
  std::vector<std::string> out;
  for (const ParamInfo& p : Params()) {
    const bool varied = p.range ? !(spec.*p.range).Fixed() : spec.push_bodies.size() > 1;
    if (varied) out.emplace_back(p.name);
  }
  return out;
}

namespace {

// The finished rows' values of a numeric parameter and whether each survived.
void FinishedValues(const SweepTable& table, double SweepTrial::*value, std::vector<double>* values,
                    std::vector<bool>* survived) {
  for (const SweepResult& r : table.rows) {
    if (!r.Finished()) continue;
    values->push_back(r.trial.*value);
    survived->push_back(r.Survived());
  }
}

std::vector<SurvivalBin> BinsOf(const SweepTable& table, const ParamInfo& p) {
  if (!p.range) {
    std::vector<SurvivalBin> bins;
    for (const std::string& body : table.spec.push_bodies) {
      SurvivalBin bin;
      bin.label = body;
      for (const SweepResult& r : table.rows) {
        if (!r.Finished() || r.trial.push_body != body) continue;
        ++bin.trials;
        if (r.Survived()) ++bin.survived;
      }
      bins.push_back(bin);
    }
    return bins;
  }
  std::vector<double> values;
  std::vector<bool> survived;
  FinishedValues(table, p.value, &values, &survived);
  const SweepRange& range = table.spec.*p.range;
  return SurvivalByValue(values, survived, range.lo, range.hi, BinCount(static_cast<long>(values.size())));
}

std::string Percent(long k, long n) {
  if (n == 0) return "-";
  char buf[16];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * static_cast<double>(k) / static_cast<double>(n));
  return buf;
}

std::string Fixed1(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

}  // namespace

std::string SurvivalSvg(const SweepTable& table, const std::string& param) {
  const auto it = std::find_if(Params().begin(), Params().end(), [&](const ParamInfo& p) { return param == p.name; });
  if (it == Params().end()) return "";
  const std::vector<SurvivalBin> bins = BinsOf(table, *it);
  constexpr double kW = 720.0, kH = 400.0, kLeft = 64.0, kRight = 20.0, kTop = 48.0, kBottom = 64.0;
  const double plot_w = kW - kLeft - kRight, plot_h = kH - kTop - kBottom;
  const double bar_w = plot_w / static_cast<double>(std::max<size_t>(bins.size(), 1));
  long finished = 0;
  for (const SurvivalBin& b : bins) finished += b.trials;
  using replay_detail::XmlEscape;
  std::string svg = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"";
  svg.append(Fixed1(kW)).append("\" height=\"").append(Fixed1(kH)).append("\" viewBox=\"0 0 ");
  svg.append(Fixed1(kW)).append(" ").append(Fixed1(kH)).append("\" font-family=\"sans-serif\" font-size=\"12\">\n");
  svg.append("<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
  std::string title = "Survival vs ";
  title.append(it->label).append(": ").append(table.scenario).append(", ").append(std::to_string(finished));
  title.append(" finished trials (k/n above each bar)");
  svg.append("<text x=\"").append(Fixed1(kW / 2)).append("\" y=\"24\" text-anchor=\"middle\" font-size=\"14\">");
  svg.append(XmlEscape(title)).append("</text>\n");
  // Axes and the 0-100 % grid.
  for (int pct = 0; pct <= 100; pct += 25) {
    const double y = kTop + plot_h * (1.0 - pct / 100.0);
    svg.append("<line x1=\"").append(Fixed1(kLeft)).append("\" y1=\"").append(Fixed1(y)).append("\" x2=\"");
    svg.append(Fixed1(kLeft + plot_w)).append("\" y2=\"").append(Fixed1(y)).append("\" stroke=\"#ddd\"/>\n");
    svg.append("<text x=\"").append(Fixed1(kLeft - 6)).append("\" y=\"").append(Fixed1(y + 4));
    svg.append("\" text-anchor=\"end\">").append(std::to_string(pct)).append(" %</text>\n");
  }
  for (size_t b = 0; b < bins.size(); ++b) {
    const SurvivalBin& bin = bins[b];
    const double x = kLeft + bar_w * static_cast<double>(b);
    if (bin.trials > 0) {
      const double rate = static_cast<double>(bin.survived) / static_cast<double>(bin.trials);
      const double h = plot_h * rate;
      svg.append("<rect x=\"").append(Fixed1(x + 0.1 * bar_w)).append("\" y=\"").append(Fixed1(kTop + plot_h - h));
      svg.append("\" width=\"").append(Fixed1(0.8 * bar_w)).append("\" height=\"").append(Fixed1(h));
      svg.append("\" fill=\"#2ca02c\"><title>").append(XmlEscape(bin.label)).append(": ");
      svg.append(std::to_string(bin.survived)).append(" of ").append(std::to_string(bin.trials));
      svg.append(" survived</title></rect>\n");
    }
    svg.append("<text x=\"").append(Fixed1(x + bar_w / 2)).append("\" y=\"");
    svg.append(Fixed1(kTop + plot_h - plot_h * (bin.trials > 0 ? static_cast<double>(bin.survived) /
                                                                       static_cast<double>(bin.trials)
                                                                 : 0.0) - 4));
    svg.append("\" text-anchor=\"middle\">").append(std::to_string(bin.survived)).append("/");
    svg.append(std::to_string(bin.trials)).append("</text>\n");
    if (!it->range) {
      svg.append("<text x=\"").append(Fixed1(x + bar_w / 2)).append("\" y=\"").append(Fixed1(kTop + plot_h + 16));
      svg.append("\" text-anchor=\"middle\">").append(XmlEscape(bin.label)).append("</text>\n");
    } else {
      char edge[32];
      std::snprintf(edge, sizeof edge, "%.4g", bin.lo);
      svg.append("<text x=\"").append(Fixed1(x)).append("\" y=\"").append(Fixed1(kTop + plot_h + 16));
      svg.append("\" text-anchor=\"middle\">").append(edge).append("</text>\n");
      if (b + 1 == bins.size()) {
        std::snprintf(edge, sizeof edge, "%.4g", bin.hi);
        svg.append("<text x=\"").append(Fixed1(x + bar_w)).append("\" y=\"").append(Fixed1(kTop + plot_h + 16));
        svg.append("\" text-anchor=\"middle\">").append(edge).append("</text>\n");
      }
    }
  }
  svg.append("<line x1=\"").append(Fixed1(kLeft)).append("\" y1=\"").append(Fixed1(kTop + plot_h)).append("\" x2=\"");
  svg.append(Fixed1(kLeft + plot_w)).append("\" y2=\"").append(Fixed1(kTop + plot_h)).append("\" stroke=\"black\"/>\n");
  svg.append("<text x=\"").append(Fixed1(kLeft + plot_w / 2)).append("\" y=\"").append(Fixed1(kH - 20));
  svg.append("\" text-anchor=\"middle\">").append(XmlEscape(it->label)).append("</text>\n");
  svg.append("<text transform=\"translate(16 ").append(Fixed1(kTop + plot_h / 2));
  svg.append(") rotate(-90)\" text-anchor=\"middle\">survival rate</text>\n</svg>\n");
  return svg;
}

std::string SweepSummaryText(const SweepTable& table) {
  long finished = 0, survived = 0;
  std::vector<std::string> unfinished;
  for (const SweepResult& r : table.rows) {
    if (r.Finished()) {
      ++finished;
      if (r.Survived()) ++survived;
    } else {
      unfinished.push_back(TrialName(r.trial.index) + " " + r.outcome);
    }
  }
  std::string out = "sweep of ";
  out.append(table.scenario).append(": ").append(std::to_string(table.rows.size())).append(" trials, ");
  out.append(std::to_string(finished)).append(" finished");
  if (!unfinished.empty()) {
    out.append(", ").append(std::to_string(unfinished.size())).append(" not (");
    for (size_t i = 0; i < unfinished.size() && i < 8; ++i) out.append(i ? ", " : "").append(unfinished[i]);
    if (unfinished.size() > 8) out.append(", ...");
    out.append(")");
  }
  out.append("\nsurvived: ").append(std::to_string(survived)).append(" of ").append(std::to_string(finished));
  out.append(" (").append(Percent(survived, finished)).append(")\n");
  const ParamInfo& magnitude = Params()[1];
  out.append("push magnitude [N]   trials  survived  rate\n");
  for (const SurvivalBin& b : BinsOf(table, magnitude)) {
    char line[128];
    std::snprintf(line, sizeof line, "  %7.1f - %7.1f  %6ld  %8ld  %s\n", b.lo, b.hi, b.trials, b.survived,
                  Percent(b.survived, b.trials).c_str());
    out.append(line);
  }
  std::vector<double> values;
  std::vector<bool> alive;
  FinishedValues(table, &SweepTrial::push_magnitude, &values, &alive);
  const std::optional<double> margin = LargestValueSurvivedAtRate(values, alive, 0.95);
  out.append("largest push magnitude survived in >= 95 % of the trials at or below it: ");
  if (margin) {
    const long below = std::count_if(values.begin(), values.end(), [&](double v) { return v <= *margin; });
    out.append(Fixed1(*margin)).append(" N (").append(std::to_string(below)).append(" trials at or below it)\n");
  } else {
    out.append("none\n");
  }
  return out;
}

std::string WriteSweepOutputs(const std::string& dir, const SweepTable& table) {
  if (std::string e = WriteText(fs::path(dir) / "trials.csv", SweepTableCsv(table)); !e.empty()) return e;
  for (const std::string& param : VariedParameters(table.spec)) {
    if (std::string e = WriteText(fs::path(dir) / ("survival_" + param + ".svg"), SurvivalSvg(table, param));
        !e.empty()) {
      return e;
    }
  }
  return "";
}

}  // namespace caravan
