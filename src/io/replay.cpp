// WriteReplay (issue 5): reads a run folder, downsamples the trajectory for the page, injects the
// data as JSON into the replay template (viewer/, three.js bundled at build time) and writes
// replay.html and the static Fig. 5 plot fig5.svg.
#include "caravan/io/replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "caravan/model/presets.hpp"
#include "caravan/model/urdf.hpp"
#include "replay_internal.hpp"

#if defined(CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
namespace caravan::replay_detail {
// Defined in the source that viewer/build.mjs generates (see viewer/CMakeLists.txt).
extern const char* const kTemplateChunks[];
extern const std::size_t kTemplateChunkCount;
}  // namespace caravan::replay_detail
#endif

namespace caravan {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using replay_detail::CsvTable;

constexpr std::string_view kDataMarker = "@@CARAVAN_DATA@@";
/// Rows per second of the trajectory embedded in the page (plus event rows).
constexpr double kReplayRateHz = 60.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

#if !defined(CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
// Used when the library was built without the viewer (-DCARAVAN_VIEWER=OFF): the data is still embedded, and the
// page says how to get the 3D replay. It runs no script and loads nothing (its policy says so).
constexpr std::string_view kFallbackTemplate = R"html(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; script-src 'none'; connect-src 'none'; base-uri 'none'; form-action 'none'">
<title>Caravan replay (no viewer)</title></head>
<body>
<h1>Caravan replay</h1>
<p>This library was built without the 3D viewer (configured with <code>-DCARAVAN_VIEWER=OFF</code>),
so this page holds the run's data but no 3D replay. Run <code>scripts/setup</code> (it bundles the
viewer), configure with <code>-DCARAVAN_VIEWER=ON</code>, rebuild, and run
<code>caravan replay RUN_DIR</code> again. The static plot is in <code>fig5.svg</code>.</p>
<script id="caravan-data" type="application/json">@@CARAVAN_DATA@@</script>
</body></html>
)html";
#endif

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

// The page draws poses, contacts, foot positions, forces and (full-body plant) joint angles
// robot<i>.<joint>.q; body velocities, torques (the hand's and the joints' robot<i>.<joint>.tau),
// grasp errors and planned contacts stay in the CSV (they would double the page for nothing it
// shows).
bool KeepTrajectoryColumn(std::string_view name) {
  for (const std::string_view drop : {".v.x", ".v.y", ".v.z", ".w.x", ".w.y", ".w.z", ".tau.x", ".tau.y", ".tau.z", ".tau",
                                      ".grasp.error", ".planned_contact"}) {
    if (EndsWith(name, drop)) return false;
  }
  return true;
}

// Decimals written per column: 0.1 mm for positions, 1e-5 for quaternions, 0.01 N for forces,
// 1 us for timings; -1 means six significant digits.
int Decimals(std::string_view name) {
  if (name == "t") return 4;
  if (EndsWith(name, ".contact") || name == "iterations" || name == "used_previous_plan") return 0;
  if (name.find(".q.") != std::string_view::npos) return 5;
  if (EndsWith(name, ".q")) return 4;  // joint angles [rad]: 0.04 mm at the end of a 0.4 m leg
  if (name.find(".f.") != std::string_view::npos) return 2;
  if (name.find(".p.") != std::string_view::npos || name.find("foothold") != std::string_view::npos) return 4;
  if (name.find("yaw") != std::string_view::npos) return 4;
  if (name.rfind("time.", 0) == 0) return 3;
  return -1;
}

void AppendNumber(std::string& out, double v, int decimals) {
  if (!std::isfinite(v)) {
    out += "null";  // JSON has no NaN; the page reads null as NaN
    return;
  }
  char buf[64];
  if (decimals < 0) {
    std::snprintf(buf, sizeof buf, "%.6g", v);
    out += buf;
    return;
  }
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string_view s(buf);
  if (s.find('.') != std::string_view::npos) {
    while (s.back() == '0') s.remove_suffix(1);
    if (s.back() == '.') s.remove_suffix(1);
  }
  if (s == "-0") s = "0";
  out += s;
}

// {"columns": [...], "data": [[column 0], [column 1], ...]} over the given rows (all when empty).
std::string TableJson(const CsvTable& table, const std::vector<std::size_t>* rows) {
  std::string out = "{\"columns\":[";
  for (std::size_t c = 0; c < table.names.size(); ++c) {
    if (c) out += ',';
    out += json(table.names[c]).dump(-1, ' ', false, json::error_handler_t::replace);
  }
  out += "],\"data\":[";
  const std::size_t count = rows ? rows->size() : table.rows;
  for (std::size_t c = 0; c < table.names.size(); ++c) {
    if (c) out += ',';
    out += '[';
    const int decimals = Decimals(table.names[c]);
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t r = rows ? (*rows)[i] : i;
      if (i) out += ',';
      if (!table.text[c].empty()) {
        out += json(table.text[c][r]).dump(-1, ' ', false, json::error_handler_t::replace);
      } else {
        AppendNumber(out, table.values[c][r], decimals);
      }
    }
    out += ']';
  }
  out += "]}";
  return out;
}

std::string ReadFile(const fs::path& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return path.string() + ": cannot open";
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) return path.string() + ": read error";
  out = os.str();
  return "";
}

std::string ReadJson(const fs::path& path, json& out) {
  std::string text;
  if (std::string error = ReadFile(path, text); !error.empty()) return error;
  try {
    out = json::parse(text);
  } catch (const json::parse_error& e) {
    return path.string() + ": not valid JSON (" + e.what() + ")";
  }
  return "";
}

}  // namespace

bool ReplayHasViewer() {
#if defined(CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
  return true;
#else
  return false;
#endif
}

namespace {

// The template: $CARAVAN_REPLAY_TEMPLATE when set (viewer development), else the one compiled in,
// else a page without the 3D viewer.
std::string LoadTemplate(std::string& out) {
  if (const char* path = std::getenv("CARAVAN_REPLAY_TEMPLATE"); path != nullptr && *path != '\0') {
    return ReadFile(path, out);
  }
#if defined(CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
  out.clear();
  for (std::size_t i = 0; i < replay_detail::kTemplateChunkCount; ++i) out += replay_detail::kTemplateChunks[i];
#else
  out = std::string(kFallbackTemplate);
#endif
  return "";
}

// Writes through a temporary file and a rename, so a failed write never leaves half a file.
std::string WriteFileAtomically(const fs::path& path, const std::string& content) {
  fs::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return tmp.string() + ": cannot write";
    out << content;
    out.close();
    if (!out) return tmp.string() + ": write failed";
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return path.string() + ": cannot write (rename failed)";
  }
  return "";
}

double Number(const json& j, const char* key, double fallback) {
  if (!j.is_object()) return fallback;
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

std::vector<double> Gather(const std::vector<double>& column, const std::vector<std::size_t>& rows, double sign = 1.0) {
  std::vector<double> out;
  out.reserve(rows.size());
  for (const std::size_t r : rows) out.push_back(sign * column[r]);
  return out;
}

json Vector(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json Quaternion(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return json::array({q.w(), q.x(), q.y(), q.z()});
}

// The arm of a preset as the page draws it from recorded joint angles (viewer/src/kinematics.js,
// chainFK): its root frame in the robot's body frame (origin at the lumped CoM, trunk axes, as
// the full-body plant estimates the robot's pose), every movable joint from the root down to the
// hand link with its origin in the previous joint's frame (fixed joints folded in), axis and
// type, and the grasp point in the last joint's frame. Null when the preset or its arm's URDF
// cannot be read (the page then draws the arm by IK).
json ArmChainUnchecked(const std::string& preset) {
  std::string error;
  const auto details = LoadRobotPresetDetails(preset, &error);
  if (!details) return nullptr;
  const auto arm = ReadUrdf(details->arm_urdf, &error);
  if (!arm) return nullptr;
  // The joints from the hand link up to the root.
  std::vector<const UrdfJoint*> path;
  for (std::string link = details->hand_link; path.size() <= arm->joints.size();) {
    const auto it = std::find_if(arm->joints.begin(), arm->joints.end(), [&](const UrdfJoint& j) { return j.child == link; });
    if (it == arm->joints.end()) break;
    path.push_back(&*it);
    link = it->parent;
  }
  if (path.size() > arm->joints.size()) return nullptr;  // a cycle: not a tree
  std::reverse(path.begin(), path.end());
  json joints = json::array();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();  // since the last movable joint
  for (const UrdfJoint* j : path) {
    X = X * j->X_PJ;
    if (j->type == JointType::kFixed) continue;
    joints.push_back({{"name", j->name},
                      {"type", j->type == JointType::kPrismatic ? "prismatic" : "revolute"},
                      {"p", Vector(X.translation())},
                      {"q", Quaternion(X.linear())},
                      {"axis", Vector(j->axis)}});
    X = Eigen::Isometry3d::Identity();
  }
  if (joints.empty()) return nullptr;
  return {{"root", {{"p", Vector(details->arm_mount.translation() - details->com_T)},
                    {"q", Quaternion(details->arm_mount.linear())}}},
          {"joints", std::move(joints)},
          {"hand", Vector(X * details->hand_point)}};
}

json ArmChain(const std::string& preset) {
  try {
    return ArmChainUnchecked(preset);
  } catch (const std::exception&) {
    return nullptr;  // an unreadable preset costs the replay its drawn arm, not the page
  }
}

// Per robot, its arm chain when the run recorded joint angles for it (robot<i>.<joint>.q, the
// full-body plant) and config.json names its preset; else null.
json ArmChains(const json& config, const CsvTable& trajectory, int robots) {
  json out = json::array();
  for (int i = 1; i <= robots; ++i) {
    const std::string prefix = "robot" + std::to_string(i) + ".";
    const bool has_joints = std::any_of(trajectory.names.begin(), trajectory.names.end(), [&](const std::string& n) {
      return n.rfind(prefix, 0) == 0 && EndsWith(n, ".q");
    });
    const json* robot = config.contains("robots") && config["robots"].is_array() &&
                                config["robots"].size() >= static_cast<std::size_t>(i)
                            ? &config["robots"][static_cast<std::size_t>(i - 1)]
                            : nullptr;
    const bool has_preset = robot != nullptr && robot->is_object() && robot->contains("preset") &&
                            (*robot)["preset"].is_string();
    out.push_back(has_joints && has_preset ? ArmChain((*robot)["preset"].get<std::string>()) : json(nullptr));
  }
  return out;
}

int CountRobots(const json& config, const CsvTable& trajectory) {
  int n = 0;
  while (trajectory.Find("robot" + std::to_string(n + 1) + ".p.x") >= 0) ++n;
  if (config.contains("robots") && config["robots"].is_array()) n = std::max(n, static_cast<int>(config["robots"].size()));
  return n;
}

// Fig. 5: hand forces on the payload (x, y; the payload receives -hand.f) and y of every body.
std::string Fig5(const json& config, const json& summary, const CsvTable& tr, const std::vector<std::size_t>& rows) {
  using replay_detail::SvgPanel;
  using replay_detail::SvgSeries;
  const std::vector<double> t = Gather(*tr.Column("t"), rows);
  const int robots = CountRobots(config, tr);
  std::vector<SvgPanel> panels;
  for (const char axis : {'x', 'y'}) {
    SvgPanel panel{std::string("Hand force on the payload, ") + axis, "N", {}};
    for (int i = 1; i <= robots; ++i) {
      const std::string name = "robot" + std::to_string(i);
      if (const auto* f = tr.Column(name + ".hand.f." + axis)) {
        panel.series.push_back({name, replay_detail::RobotColor(static_cast<std::size_t>(i - 1)), t, Gather(*f, rows, -1.0)});
      }
    }
    panels.push_back(std::move(panel));
  }
  SvgPanel positions{"y position of every body", "m", {}};
  if (const auto* y = tr.Column("payload.p.y")) {
    positions.series.push_back({"payload", std::string(replay_detail::kPayloadColor), t, Gather(*y, rows)});
  }
  for (int i = 1; i <= robots; ++i) {
    const std::string name = "robot" + std::to_string(i);
    if (const auto* y = tr.Column(name + ".p.y")) {
      positions.series.push_back({name, replay_detail::RobotColor(static_cast<std::size_t>(i - 1)), t, Gather(*y, rows)});
    }
  }
  panels.push_back(std::move(positions));

  std::vector<replay_detail::SvgMark> marks;
  if (config.contains("disturbances") && config["disturbances"].is_array()) {
    for (const auto& d : config["disturbances"]) {
      const double start = Number(d, "at", Number(d, "start", Number(d, "start_time", kNaN)));
      const double duration = Number(d, "duration", 0.0);
      if (!std::isfinite(start)) continue;
      const std::string body = d.contains("body") && d["body"].is_string() ? d["body"].get<std::string>() : "";
      marks.push_back({start, start + std::max(duration, 0.0), "push on " + body, "#e6007e"});
    }
  }
  if (summary.is_object() && summary.contains("failure") && summary["failure"].is_object()) {
    const double time = Number(summary["failure"], "time", kNaN);
    if (std::isfinite(time)) marks.push_back({time, time, "failure", "#d62728"});
  }
  const std::string name = config.contains("name") && config["name"].is_string() ? config["name"].get<std::string>() : "run";
  const double t0 = t.empty() ? 0.0 : t.front();
  const double t1 = t.empty() ? Number(config, "duration", 1.0) : t.back();
  return replay_detail::FigureSvg("Fig. 5: " + name, panels, t0, t1, marks);
}

std::string WriteReplayUnchecked(const std::string& run_dir) {
  const fs::path dir(run_dir);
  std::error_code ec;
  if (run_dir.empty()) return "replay: no run folder given";
  if (!fs::is_directory(dir, ec)) return "replay: run folder '" + run_dir + "' does not exist";

  json config;
  if (std::string e = ReadJson(dir / "config.json", config); !e.empty()) return "replay: " + e;
  if (!config.is_object()) return "replay: " + (dir / "config.json").string() + ": not a JSON object";
  // An interrupted run may have no summary, and a run without MPC steps no mpc.csv.
  json summary = nullptr;
  if (fs::exists(dir / "summary.json", ec)) {
    if (std::string e = ReadJson(dir / "summary.json", summary); !e.empty()) return "replay: " + e;
  }
  CsvTable trajectory;
  if (std::string e = replay_detail::ReadCsv((dir / "trajectory.csv").string(), KeepTrajectoryColumn, trajectory);
      !e.empty()) {
    return "replay: " + e;
  }
  if (trajectory.Find("t") < 0) return "replay: " + (dir / "trajectory.csv").string() + ": no column 't'";
  if (trajectory.Find("payload.p.x") < 0) return "replay: " + (dir / "trajectory.csv").string() + ": no column 'payload.p.x'";
  if (trajectory.rows == 0) return "replay: " + (dir / "trajectory.csv").string() + ": no rows";
  CsvTable mpc;
  if (fs::exists(dir / "mpc.csv", ec)) {
    if (std::string e = replay_detail::ReadCsv((dir / "mpc.csv").string(), nullptr, mpc); !e.empty()) return "replay: " + e;
  }

  std::vector<double> events;
  if (summary.is_object() && summary.contains("failure") && summary["failure"].is_object()) {
    events.push_back(Number(summary["failure"], "time", kNaN));
  }
  if (config.contains("disturbances") && config["disturbances"].is_array()) {
    for (const auto& d : config["disturbances"]) {
      const double start = Number(d, "at", Number(d, "start", Number(d, "start_time", kNaN)));
      events.push_back(start);
      events.push_back(start + Number(d, "duration", 0.0));
    }
  }
  const std::vector<std::size_t> rows = replay_detail::DownsampleRows(trajectory, kReplayRateHz, events);

  std::string data = "{\"format\":1,\"config\":";
  data += config.dump(-1, ' ', false, json::error_handler_t::replace);
  data += ",\"summary\":";
  data += summary.dump(-1, ' ', false, json::error_handler_t::replace);
  data += ",\"trajectory\":";
  data += TableJson(trajectory, &rows);
  data += ",\"mpc\":";
  data += TableJson(mpc, nullptr);
  data += ",\"arm_chains\":";
  data += ArmChains(config, trajectory, CountRobots(config, trajectory)).dump(-1, ' ', false, json::error_handler_t::replace);
  data += ",\"source\":{\"trajectory_rows\":" + std::to_string(trajectory.rows) +
          ",\"embedded_rows\":" + std::to_string(rows.size()) + "}}";
  // Inside <script>, "</script>" or "<!--" in a string would end the element: '<' occurs only in
  // JSON strings, where \u003c means the same.
  std::string safe;
  safe.reserve(data.size() + 64);
  for (const char c : data) {
    if (c == '<') {
      safe += "\\u003c";
    } else {
      safe += c;
    }
  }

  std::string page;
  if (std::string e = LoadTemplate(page); !e.empty()) return "replay: template " + e;
  const std::size_t at = page.find(kDataMarker);
  if (at == std::string::npos) return "replay: the replay template has no data marker";
  page.replace(at, kDataMarker.size(), safe);

  if (std::string e = WriteFileAtomically(dir / "fig5.svg", Fig5(config, summary, trajectory, rows)); !e.empty()) {
    return "replay: " + e;
  }
  if (std::string e = WriteFileAtomically(dir / "replay.html", page); !e.empty()) return "replay: " + e;
  return "";
}

}  // namespace

std::string WriteReplay(const std::string& run_dir) {
  // Never throws: a broken run folder (or no memory) is a message for the caller to print.
  try {
    return WriteReplayUnchecked(run_dir);
  } catch (const std::exception& e) {
    return "replay: " + run_dir + ": " + e.what();
  }
}

}  // namespace caravan
