// WriteReplay on small run folders written here in the simulator's formats: both files are
// written, the data is embedded (downsampled, with the event rows kept), fig5.svg is well-formed,
// and a bad or missing folder gives a message instead of a crash.
#include "caravan/io/replay.hpp"

#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace caravan {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFeet[4] = {"LF", "RF", "LH", "RH"};

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(CARAVAN_BINARY_DIR) / "io_replay_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

json SmallConfig(const std::string& name) {
  json robot = {{"name", "laikago"},       {"preset", "laikago"},       {"mass", 25.2},
                {"hips", {{0.2, 0.08, 0}, {0.2, -0.08, 0}, {-0.2, 0.08, 0}, {-0.2, -0.08, 0}}},
                {"thigh_length", 0.25},    {"calf_length", 0.25},       {"hip_offset", 0.04},
                {"body_size", {0.56, 0.17, 0.19}},                      {"shoulder", {0.2, 0, 0.1}},
                {"arm_reach", 0.4},        {"hand_offset", {0.25, 0, 0.35}},
                {"gait", {{{"at", 0.0}, {"gait", "trot"}, {"period", 0.5}, {"duty", 0.6},
                           {"phase_offset", {0, 0.5, 0.5, 0}}}}}};
  json config = {{"name", name},
                 {"duration", 2.0},
                 {"plant_rate", 1000},
                 {"mpc", {{"rate", 30}, {"horizon", 15}, {"dt", 1.0 / 30}}},
                 {"payload", {{"mass", 16}, {"size", {3.0, 0.15, 0.15}}}},
                 {"robots", json::array()},
                 {"terrain", {{"kind", "flat"}, {"height", 0.0}}},
                 {"ditches", json::array()},
                 {"regions", json::array()},
                 {"disturbances", {{{"body", "robot1"}, {"at", 1.2}, {"duration", 0.4}, {"force", {0, 164, 0}}}}}};
  for (int i = 0; i < 2; ++i) {
    json r = robot;
    r["handle"] = {i == 0 ? -1.2 : 1.2, 0, 0};
    config["robots"].push_back(r);
  }
  return config;
}

// A 2-robot run at 1 kHz: robot1's LF foot lifts off at row 1003 and lands at row 1207 (neither a
// multiple of the downsampling stride); robot1 is pushed over [1.2 s, 1.6 s).
void WriteSmallRun(const fs::path& dir, const std::string& name = "small push", int rows = 2001) {
  WriteText(dir / "config.json", SmallConfig(name).dump(2));
  std::ostringstream csv;
  csv << "t";
  auto body = [&](const std::string& b) {
    for (const char* c : {"p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z", "v.x", "v.y", "v.z", "w.x", "w.y", "w.z"}) {
      csv << ',' << b << '.' << c;
    }
  };
  body("payload");
  csv << ",payload.ref.p.x,payload.ref.p.y,payload.ref.p.z,payload.ref.yaw";
  for (int i = 1; i <= 2; ++i) {
    const std::string r = "robot" + std::to_string(i);
    body(r);
    for (const char* f : kFeet) {
      csv << ',' << r << '.' << f << ".contact";
      for (const char* c : {"p.x", "p.y", "p.z", "f.x", "f.y", "f.z"}) csv << ',' << r << '.' << f << '.' << c;
    }
    for (const char* c : {"hand.f.x", "hand.f.y", "hand.f.z", "hand.tau.x", "hand.tau.y", "hand.tau.z"}) {
      csv << ',' << r << '.' << c;
    }
  }
  for (const char* c : {"f.x", "f.y", "f.z", "tau.x", "tau.y", "tau.z"}) csv << ",robot1.disturbance." << c;
  csv << '\n';
  for (int k = 0; k < rows; ++k) {
    const double t = k * 1e-3;
    csv << t;
    auto pose = [&](double x, double y, double z) { csv << ',' << x << ',' << y << ',' << z << ",1,0,0,0,0,0,0,0,0,0"; };
    pose(0.0, 0.001 * std::sin(t), 0.77);
    csv << ",0,0,0.77,0";
    for (int i = 1; i <= 2; ++i) {
      const double x = i == 1 ? -1.2 : 1.2;
      pose(x, -0.25, 0.42);
      for (int f = 0; f < 4; ++f) {
        const bool swing = i == 1 && f == 0 && k >= 1003 && k < 1207;
        csv << ',' << (swing ? 0 : 1) << ',' << x + (f < 2 ? 0.2 : -0.2) << ',' << (f % 2 ? -0.33 : -0.17) << ','
            << (swing ? "0.05" : "0") << ",0,0," << (swing ? 0.0 : 80.0);
      }
      csv << ",0," << (i == 1 ? -20.0 * std::sin(t) : 0.0) << ",-78.5,0,0,0";
    }
    const bool pushed = t >= 1.2 && t < 1.6;
    csv << ",0," << (pushed ? 164 : 0) << ",0,0,0,0\n";
  }
  WriteText(dir / "trajectory.csv", csv.str());
  std::ostringstream mpc;
  mpc << "t,status,iterations,cost,viol.dynamics,time.derivatives_ms,time.qp_ms,time.line_search_ms,time.total_ms,"
         "used_previous_plan,robot1.LF.foothold.t,robot1.LF.foothold.x,robot1.LF.foothold.y,robot1.LF.foothold.z\n";
  for (int k = 0; k <= (rows - 1) * 30 / 1000; ++k) {
    mpc << k / 30.0 << (k == 3 ? ",max_iterations," : ",converged,") << "1,12.5,1e-7,0.4,0.5,0.1,1.0,0,"
        << (k > 25 && k < 37 ? "1.207,-1.0,-0.17,0" : "nan,nan,nan,nan") << '\n';
  }
  WriteText(dir / "mpc.csv", mpc.str());
  WriteText(dir / "summary.json", R"({"outcome": "completed", "duration": 2.0})");
}

// The JSON that replay.html carries.
json EmbeddedData(const std::string& html) {
  const std::string open = "<script id=\"caravan-data\" type=\"application/json\">";
  const std::size_t a = html.find(open);
  if (a == std::string::npos) return nullptr;
  const std::size_t b = html.find("</script>", a);
  return json::parse(html.substr(a + open.size(), b - a - open.size()));
}

std::vector<double> Column(const json& table, const std::string& name) {
  const auto& cols = table["columns"];
  for (std::size_t c = 0; c < cols.size(); ++c) {
    if (cols[c] == name) {
      std::vector<double> out;
      for (const auto& v : table["data"][c]) out.push_back(v.is_null() ? NAN : v.get<double>());
      return out;
    }
  }
  return {};
}

bool Contains(const std::vector<double>& v, double x) {
  for (const double y : v) {
    if (std::abs(y - x) < 1e-9) return true;
  }
  return false;
}

TEST(Replay, WritesPageAndFigureWithTheRunEmbedded) {
  const fs::path dir = FreshDir("writes");
  WriteSmallRun(dir);
  ASSERT_EQ(WriteReplay(dir.string()), "");
  ASSERT_TRUE(fs::exists(dir / "replay.html"));
  ASSERT_TRUE(fs::exists(dir / "fig5.svg"));
  EXPECT_FALSE(fs::exists(dir / "replay.html.tmp"));
  const std::string html = ReadText(dir / "replay.html");
  EXPECT_EQ(html.find("@@CARAVAN_DATA@@"), std::string::npos);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  const json data = EmbeddedData(html);
  ASSERT_TRUE(data.is_object());
  EXPECT_EQ(data["config"]["name"], "small push");
  EXPECT_EQ(data["summary"]["outcome"], "completed");
  EXPECT_EQ(data["config"]["robots"].size(), 2u);
  // Velocities and torques stay in the CSV; poses, contacts and forces are embedded.
  const auto& cols = data["trajectory"]["columns"];
  auto has = [&](const std::string& c) { return std::find(cols.begin(), cols.end(), c) != cols.end(); };
  EXPECT_TRUE(has("robot2.RH.f.z"));
  EXPECT_TRUE(has("robot1.hand.f.y"));
  EXPECT_TRUE(has("robot1.disturbance.f.y"));
  EXPECT_TRUE(has("payload.ref.p.x"));
  EXPECT_FALSE(has("payload.v.x"));
  EXPECT_FALSE(has("robot1.hand.tau.x"));
  // The MPC log is whole, the status text kept, missing footholds null.
  EXPECT_EQ(Column(data["mpc"], "t").size(), 61u);
  const auto& mcols = data["mpc"]["columns"];
  const auto status = std::find(mcols.begin(), mcols.end(), "status") - mcols.begin();
  EXPECT_EQ(data["mpc"]["data"][static_cast<std::size_t>(status)][3], "max_iterations");
  EXPECT_TRUE(std::isnan(Column(data["mpc"], "robot1.LF.foothold.x")[0]));
  EXPECT_DOUBLE_EQ(Column(data["mpc"], "robot1.LF.foothold.x")[30], -1.0);
}

TEST(Replay, DownsamplesToAboutSixtyHertzAndKeepsEventRows) {
  const fs::path dir = FreshDir("downsample");
  WriteSmallRun(dir);
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const json data = EmbeddedData(ReadText(dir / "replay.html"));
  const std::vector<double> t = Column(data["trajectory"], "t");
  EXPECT_EQ(data["source"]["trajectory_rows"], 2001);
  // 2 s at ~60 Hz is ~118 rows; contact and push switches add a few.
  EXPECT_GT(t.size(), 110u);
  EXPECT_LT(t.size(), 140u);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.back(), 2.0);
  for (std::size_t k = 1; k < t.size(); ++k) ASSERT_GT(t[k], t[k - 1]);
  // Liftoff (last stance row 1002, first swing row 1003), touchdown (1206, 1207), push on and off.
  for (const double te : {1.002, 1.003, 1.206, 1.207, 1.199, 1.2, 1.599, 1.6}) EXPECT_TRUE(Contains(t, te)) << te;
  const std::vector<double> contact = Column(data["trajectory"], "robot1.LF.contact");
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_EQ(contact[k], (t[k] >= 1.0025 && t[k] < 1.2065) ? 0.0 : 1.0) << t[k];
  }
}

TEST(Replay, FigureIsWellFormedSvgWithThreePanels) {
  const fs::path dir = FreshDir("svg");
  WriteSmallRun(dir);
  ASSERT_EQ(WriteReplay(dir.string()), "");
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile((dir / "fig5.svg").string().c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
  const tinyxml2::XMLElement* svg = doc.RootElement();
  ASSERT_NE(svg, nullptr);
  EXPECT_STREQ(svg->Name(), "svg");
  EXPECT_STREQ(svg->Attribute("xmlns"), "http://www.w3.org/2000/svg");
  int panels = 0, polylines = 0;
  std::string text;
  for (const auto* g = svg->FirstChildElement("g"); g != nullptr; g = g->NextSiblingElement("g")) {
    ++panels;
    for (const auto* p = g->FirstChildElement("polyline"); p != nullptr; p = p->NextSiblingElement("polyline")) {
      ++polylines;
      EXPECT_GT(std::string(p->Attribute("points")).size(), 100u);
    }
    for (const auto* e = g->FirstChildElement("text"); e != nullptr; e = e->NextSiblingElement("text")) {
      if (e->GetText()) text += std::string(e->GetText()) + "|";
    }
  }
  EXPECT_EQ(panels, 3);
  EXPECT_EQ(polylines, 2 + 2 + 3);  // hand force x, y per robot; y of payload and robots
  EXPECT_NE(text.find("Hand force on the payload, x [N]"), std::string::npos);
  EXPECT_NE(text.find("y position of every body [m]"), std::string::npos);
  EXPECT_NE(text.find("payload|"), std::string::npos);
  EXPECT_NE(text.find("push on robot1"), std::string::npos);
}

TEST(Replay, ScriptEndingTextInTheConfigCannotBreakThePage) {
  const fs::path dir = FreshDir("escape");
  WriteSmallRun(dir, "evil </script><script>alert(1)</script> & <!-- name");
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const std::string html = ReadText(dir / "replay.html");
  EXPECT_EQ(html.find("</script><script>alert"), std::string::npos);
  EXPECT_EQ(html.find("<!-- name"), std::string::npos);
  EXPECT_EQ(EmbeddedData(html)["config"]["name"], "evil </script><script>alert(1)</script> & <!-- name");
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile((dir / "fig5.svg").string().c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
}

TEST(Replay, InterruptedRunWithoutSummaryAndWithACutLastLineStillReplays) {
  const fs::path dir = FreshDir("interrupted");
  WriteSmallRun(dir, "cut", 600);
  fs::remove(dir / "summary.json");
  fs::remove(dir / "mpc.csv");
  std::ofstream(dir / "trajectory.csv", std::ios::app) << "0.6,0.0,0.001,0.7";  // cut mid-row
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const json data = EmbeddedData(ReadText(dir / "replay.html"));
  EXPECT_TRUE(data["summary"].is_null());
  EXPECT_EQ(data["source"]["trajectory_rows"], 600);
}

TEST(Replay, MissingFolderNamesIt) {
  const std::string error = WriteReplay((fs::path(CARAVAN_BINARY_DIR) / "no" / "such" / "run").string());
  EXPECT_NE(error.find("does not exist"), std::string::npos) << error;
  EXPECT_NE(WriteReplay("").find("no run folder"), std::string::npos);
}

TEST(Replay, MissingOrBrokenFilesAreNamedAndNothingIsWritten) {
  const fs::path dir = FreshDir("broken");
  EXPECT_NE(WriteReplay(dir.string()).find("config.json: cannot open"), std::string::npos);

  WriteSmallRun(dir);
  WriteText(dir / "config.json", "{\"name\": ");
  EXPECT_NE(WriteReplay(dir.string()).find("config.json: not valid JSON"), std::string::npos);

  WriteSmallRun(dir);
  fs::remove(dir / "trajectory.csv");
  EXPECT_NE(WriteReplay(dir.string()).find("trajectory.csv: cannot open"), std::string::npos);

  WriteText(dir / "trajectory.csv", "t,payload.p.x\n0,1\n0.001\n0.002,1\n");
  const std::string short_line = WriteReplay(dir.string());
  EXPECT_NE(short_line.find("trajectory.csv: line 3 has 1 fields, the header has 2"), std::string::npos) << short_line;

  WriteText(dir / "trajectory.csv", "time,x\n0,1\n");
  EXPECT_NE(WriteReplay(dir.string()).find("no column 't'"), std::string::npos);

  WriteText(dir / "trajectory.csv", "t,payload.p.x\n");
  EXPECT_NE(WriteReplay(dir.string()).find("no rows"), std::string::npos);

  WriteSmallRun(dir);
  WriteText(dir / "summary.json", "not json");
  EXPECT_NE(WriteReplay(dir.string()).find("summary.json: not valid JSON"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "replay.html"));
  EXPECT_FALSE(fs::exists(dir / "fig5.svg"));
}

}  // namespace
}  // namespace caravan
