// WriteReplay on small run folders written here in the simulator's formats: both files are
// written, the data is embedded (downsampled, with the event rows kept), fig5.svg is well-formed,
// and a bad or missing folder gives a message instead of a crash.
#include "caravan/io/replay.hpp"

#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "caravan/model/presets.hpp"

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

// The full-body plant's joints per robot, in its column order: the Unitree legs, then the Z1 arm.
std::vector<std::string> JointNames() {
  std::vector<std::string> names;
  for (const char* leg : {"FL", "FR", "RL", "RR"}) {
    for (const char* part : {"hip", "thigh", "calf"}) names.push_back(std::string(leg) + "_" + part + "_joint");
  }
  for (int j = 1; j <= 6; ++j) names.push_back("joint" + std::to_string(j));
  return names;
}

// The angle that the full-body run below records for joint j of robot i at time t [rad].
double JointAngle(int i, std::size_t j, double t) { return 0.5 * std::sin(2.0 * t + static_cast<double>(j) + 0.3 * i); }

// A 2-robot run at 1 kHz: robot1's LF foot lifts off at row 1003 and lands at row 1207 (neither a
// multiple of the downsampling stride); robot1 is pushed over [1.2 s, 1.6 s). With `full_body`,
// the full-body plant's columns follow at the end: per robot and joint q and tau, then the grasp
// error and the planned contacts.
void WriteSmallRun(const fs::path& dir, const std::string& name = "small push", int rows = 2001, bool full_body = false) {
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
  const std::vector<std::string> joints = JointNames();
  if (full_body) {
    for (int i = 1; i <= 2; ++i) {
      const std::string r = "robot" + std::to_string(i);
      for (const std::string& j : joints) csv << ',' << r << '.' << j << ".q," << r << '.' << j << ".tau";
      csv << ',' << r << ".grasp.error";
      for (const char* f : kFeet) csv << ',' << r << '.' << f << ".planned_contact";
    }
  }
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
    csv << ",0," << (pushed ? 164 : 0) << ",0,0,0,0";
    if (full_body) {
      for (int i = 1; i <= 2; ++i) {
        for (std::size_t j = 0; j < joints.size(); ++j) csv << ',' << JointAngle(i, j, t) << ',' << 10.0 + j;
        csv << ",0.001";
        for (int f = 0; f < 4; ++f) csv << ',' << ((k / 250 + f) % 2);  // switches that are no contact
      }
    }
    csv << '\n';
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

std::vector<std::string> Columns(const json& table) {
  std::vector<std::string> out;
  for (const auto& c : table["columns"]) out.push_back(c.get<std::string>());
  return out;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Eigen::Vector3d Vec(const json& v) { return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()}; }
Eigen::Quaterniond Quat(const json& q) {
  return Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
}

// The page's chainFK (viewer/src/kinematics.js) on a shipped arm chain: the origins of the base and
// every joint, then the grasp point, in the robot's body frame.
std::vector<Eigen::Vector3d> ChainPoints(const json& chain, const std::vector<double>& angles) {
  Eigen::Vector3d p = Vec(chain["root"]["p"]);
  Eigen::Quaterniond q = Quat(chain["root"]["q"]);
  std::vector<Eigen::Vector3d> points = {p};
  for (std::size_t k = 0; k < chain["joints"].size(); ++k) {
    const json& j = chain["joints"][k];
    p += q * Vec(j["p"]);
    q = q * Quat(j["q"]);
    points.push_back(p);
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(angles[k], Vec(j["axis"]).normalized()));
  }
  points.push_back(p + q * Vec(chain["hand"]));
  return points;
}

// A run of the full-body plant ships its joint angles (not its joint torques, grasp errors or
// planned contacts) and, per robot, the arm's chain from the preset's URDF; the same run without
// the joint columns ships neither, and both embed the same rows.
TEST(Replay, FullBodyRunShipsJointAnglesAndArmChainsAndOtherRunsDoNot) {
  const fs::path srbd_dir = FreshDir("srbd_joints");
  WriteSmallRun(srbd_dir);
  ASSERT_EQ(WriteReplay(srbd_dir.string()), "");
  const json srbd = EmbeddedData(ReadText(srbd_dir / "replay.html"));
  const fs::path dir = FreshDir("full_body_joints");
  WriteSmallRun(dir, "full body", 2001, true);
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const json data = EmbeddedData(ReadText(dir / "replay.html"));

  const std::vector<std::string> without = Columns(srbd["trajectory"]);
  const std::vector<std::string> with = Columns(data["trajectory"]);
  for (const auto& c : without) {
    EXPECT_FALSE(EndsWith(c, ".q")) << c;
    EXPECT_EQ(c.find("joint"), std::string::npos) << c;
  }
  ASSERT_TRUE(srbd["arm_chains"].is_array());
  EXPECT_EQ(srbd["arm_chains"].size(), 2u);
  for (const auto& chain : srbd["arm_chains"]) EXPECT_TRUE(chain.is_null());

  // Exactly the 2 x 18 angle columns are added; none of the torques, grasp errors, planned contacts.
  EXPECT_EQ(with.size(), without.size() + 2 * JointNames().size());
  for (const auto& c : with) {
    EXPECT_FALSE(EndsWith(c, ".tau")) << c;
    EXPECT_EQ(c.find("grasp"), std::string::npos) << c;
    EXPECT_EQ(c.find("planned_contact"), std::string::npos) << c;
  }
  const std::vector<double> t = Column(data["trajectory"], "t");
  EXPECT_EQ(t, Column(srbd["trajectory"], "t")) << "the joint columns changed the embedded rows";
  for (int i = 1; i <= 2; ++i) {
    const auto joints = JointNames();
    for (std::size_t j = 0; j < joints.size(); ++j) {
      const std::string name = "robot" + std::to_string(i) + "." + joints[j] + ".q";
      const std::vector<double> q = Column(data["trajectory"], name);
      ASSERT_EQ(q.size(), t.size()) << name << " is not embedded";
      // 4 decimals (0.1 mrad) of the CSV's six significant digits.
      for (std::size_t k = 0; k < t.size(); ++k) ASSERT_NEAR(q[k], JointAngle(i, j, t[k]), 6e-5) << name << " at " << t[k];
    }
  }

  // The arm chains: Z1's six joints in order; at the preset's nominal angles the chain puts the
  // shoulder joint and the hand where the preset has them (body frame, relative to the lumped CoM).
  ASSERT_TRUE(data["arm_chains"].is_array());
  ASSERT_EQ(data["arm_chains"].size(), 2u);
  std::string error;
  const auto details = LoadRobotPresetDetails("laikago", &error);
  ASSERT_TRUE(details) << error;
  for (const json& chain : data["arm_chains"]) {
    ASSERT_TRUE(chain.is_object()) << chain.dump();
    ASSERT_EQ(chain["joints"].size(), 6u);
    std::vector<double> nominal;
    for (std::size_t k = 0; k < 6; ++k) {
      const std::string name = "joint" + std::to_string(k + 1);
      EXPECT_EQ(chain["joints"][k]["name"], name);
      EXPECT_EQ(chain["joints"][k]["type"], "revolute");
      nominal.push_back(details->arm_joints.count(name) ? details->arm_joints.at(name) : 0.0);
    }
    const auto points = ChainPoints(chain, nominal);
    ASSERT_EQ(points.size(), 8u);  // base, six joints, hand
    EXPECT_LT((points[2] - details->robot.shoulder_B).norm(), 1e-9) << points[2].transpose();
    EXPECT_LT((points.back() - details->robot.hand_offset_B).norm(), 1e-9) << points.back().transpose();
    // Turning joint1 (about the vertical) swings the hand about the shoulder, at the same height.
    std::vector<double> turned = nominal;
    turned[0] += 0.5;
    const auto swung = ChainPoints(chain, turned);
    EXPECT_LT((swung[2] - points[2]).norm(), 1e-9);
    EXPECT_GT((swung.back() - points.back()).norm(), 0.05);
    EXPECT_NEAR(swung.back().z(), points.back().z(), 1e-9);
  }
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

// SHA-256 (FIPS 180-4), for checking the page's Content-Security-Policy against its script.
std::string Sha256Base64(const std::string& text) {
  static constexpr std::uint32_t k[64] = {
      0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98,
      0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786,
      0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8,
      0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13,
      0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819,
      0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a,
      0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
      0xc67178f2};
  std::uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::string m = text;
  const std::uint64_t bits = static_cast<std::uint64_t>(text.size()) * 8;
  m += static_cast<char>(0x80);
  while (m.size() % 64 != 56) m += '\0';
  for (int i = 7; i >= 0; --i) m += static_cast<char>((bits >> (8 * i)) & 0xff);
  const auto rotr = [](std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); };
  for (std::size_t block = 0; block < m.size(); block += 64) {
    std::uint32_t w[64];
    for (int i = 0; i < 16; ++i) {
      w[i] = 0;
      for (int b = 0; b < 4; ++b) w[i] = (w[i] << 8) | static_cast<unsigned char>(m[block + 4 * i + b]);
    }
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], hh = h[7];
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t t1 = hh + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + k[i] + w[i];
      const std::uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
      hh = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
    }
    h[0] += a, h[1] += b, h[2] += c, h[3] += d, h[4] += e, h[5] += f, h[6] += g, h[7] += hh;
  }
  std::string digest;
  for (const std::uint32_t x : h) {
    for (int i = 3; i >= 0; --i) digest += static_cast<char>((x >> (8 * i)) & 0xff);
  }
  static constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < digest.size(); i += 3) {
    std::uint32_t v = static_cast<unsigned char>(digest[i]) << 16;
    if (i + 1 < digest.size()) v |= static_cast<unsigned char>(digest[i + 1]) << 8;
    if (i + 2 < digest.size()) v |= static_cast<unsigned char>(digest[i + 2]);
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < digest.size() ? kB64[(v >> 6) & 63] : '=';
    out += i + 2 < digest.size() ? kB64[v & 63] : '=';
  }
  return out;
}

std::size_t Count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(Replay, Sha256OfTheTestIsRight) {
  EXPECT_EQ(Sha256Base64(""), "47DEQpj8HBSa+/TImW+5JCeuQeRkm5NMpJWZG3hSuFU=");
  EXPECT_EQ(Sha256Base64("abc"), "ungWv48Bz+pBQUDeXa4iI7ADYaOWF3qctBD/YfIAFa0=");
  EXPECT_EQ(Sha256Base64(std::string(1000, 'a')), "Qe3s5C1j6Nm/UVqbppMuHCDLyfWl0TRkWttdsblzfqM=");
}

// Robot names, the scenario name and the description reach the page only inside the JSON data
// block, where no '<' is left: nothing in them can end the block, open a comment or add markup
// (issue 12, item 5). What the page then does with them is viewer/test/browser_test.mjs's part.
TEST(Replay, MarkupInRobotNamesAndTheDescriptionStaysInsideTheDataBlock) {
  const fs::path dir = FreshDir("escape_robots");
  WriteSmallRun(dir, "<img src=x onerror=\"window.__pwned=1\"> <!--");
  json config = SmallConfig("<img src=x onerror=\"window.__pwned=1\"> <!--");
  const std::vector<std::string> names = {"</script><script>alert(1)</script>", "<!--<script>alert(2)</script>--> </SCRIPT >"};
  config["robots"][0]["name"] = names[0];
  config["robots"][1]["name"] = names[1];
  config["description"] = "</script><script>alert(3)</script> <img src=x onerror=alert(4)>";
  WriteText(dir / "config.json", config.dump(2));
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const std::string html = ReadText(dir / "replay.html");

  const std::string open = "<script id=\"caravan-data\" type=\"application/json\">";
  const std::size_t a = html.find(open);
  ASSERT_NE(a, std::string::npos);
  const std::size_t b = html.find("</script>", a);
  ASSERT_NE(b, std::string::npos);
  const std::string block = html.substr(a + open.size(), b - a - open.size());
  EXPECT_EQ(block.find('<'), std::string::npos) << "a '<' from the data is in the page as markup";
  // Two scripts (the data and the viewer; only the data without the viewer, -DCARAVAN_VIEWER=OFF as in
  // the sanitized tree) and as many ends, whatever the data holds.
  const std::size_t scripts = ReplayHasViewer() ? 2U : 1U;
  EXPECT_EQ(Count(html, "<script"), scripts);
  EXPECT_EQ(Count(html, "</script"), scripts);
  EXPECT_EQ(Count(html, "<img"), 0U);

  const json data = EmbeddedData(html);
  EXPECT_EQ(data["config"]["robots"][0]["name"], names[0]);
  EXPECT_EQ(data["config"]["robots"][1]["name"], names[1]);
  EXPECT_EQ(data["config"]["description"], config["description"]);
  EXPECT_EQ(data["config"]["name"], config["name"]);
}

// The page carries a Content-Security-Policy ahead of its scripts that runs only its own script,
// named by hash (so inline event handlers and injected scripts are refused), and loads nothing.
TEST(Replay, PagePolicyRunsOnlyItsOwnScriptAndLoadsNothing) {
  const fs::path dir = FreshDir("policy");
  WriteSmallRun(dir, "evil </script><script>alert(1)</script>");
  ASSERT_EQ(WriteReplay(dir.string()), "");
  const std::string html = ReadText(dir / "replay.html");
  const std::string meta = "<meta http-equiv=\"Content-Security-Policy\" content=\"";
  const std::size_t at = html.find(meta);
  ASSERT_NE(at, std::string::npos) << "replay.html has no Content-Security-Policy";
  EXPECT_LT(at, html.find("<script")) << "the policy must come before the scripts it covers";
  EXPECT_LT(at, html.find("<style")) << "the policy must come before the style it covers";
  const std::size_t end = html.find('"', at + meta.size());
  ASSERT_NE(end, std::string::npos);
  const std::string csp = html.substr(at + meta.size(), end - at - meta.size());
  EXPECT_NE(csp.find("default-src 'none'"), std::string::npos) << csp;
  EXPECT_NE(csp.find("connect-src 'none'"), std::string::npos) << csp;
  EXPECT_EQ(csp.find("unsafe-"), std::string::npos) << csp;
  EXPECT_EQ(csp.find('*'), std::string::npos) << csp;
  EXPECT_EQ(csp.find("http"), std::string::npos) << csp;
  if (html.find("caravanReplay") == std::string::npos) GTEST_SKIP() << "built without the viewer (no node)";

  // script-src names exactly the hash of the viewer's script, as written.
  const std::string open = "<script>";
  const std::size_t s = html.find(open);
  ASSERT_NE(s, std::string::npos);
  const std::size_t e = html.find("</script>", s);
  const std::string script = html.substr(s + open.size(), e - s - open.size());
  const std::size_t src = csp.find("script-src ");
  ASSERT_NE(src, std::string::npos) << csp;
  const std::string sources = csp.substr(src, csp.find(';', src) - src);
  EXPECT_EQ(sources, "script-src 'sha256-" + Sha256Base64(script) + "'");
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
