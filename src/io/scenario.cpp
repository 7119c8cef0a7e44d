#include "caravan/io/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>

#include "caravan/model/presets.hpp"
#include "caravan/ocp/references.hpp"

namespace caravan {

namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }
constexpr double kPi = 3.14159265358979323846;

std::string Where(const std::string& file, int line, int column, const std::string& key, const std::string& problem) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line) + ":" + std::to_string(column);
  s += ": ";
  if (!key.empty()) s += key + ": ";
  return s + problem;
}

std::string Join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
std::string Index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// Reads values out of the YAML tree; every failure names the file, the node's position and the key.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key, const std::string& problem) const {
    int line = 0, column = 0;
    if (node.IsDefined()) {
      const YAML::Mark m = node.Mark();
      if (m.line >= 0) {
        line = m.line + 1;
        column = m.column + 1;
      }
    }
    throw ScenarioError(file_, line, column, key, problem);
  }

  void ExpectMap(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) Fail(node, key, "expected a map of keys, got " + Describe(node));
  }
  void ExpectSequence(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence()) Fail(node, key, "expected a list, got " + Describe(node));
  }

  /// Every key of `map` must be in `allowed`, and appear once.
  void CheckKeys(const YAML::Node& map, const std::string& path, std::initializer_list<const char*> allowed) const {
    ExpectMap(map, path.empty() ? "(top level)" : path);
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      const YAML::Node k = it->first;
      if (!k.IsScalar()) Fail(k, path, "keys must be plain names");
      const std::string name = k.Scalar();
      bool known = false;
      for (const char* a : allowed) known = known || name == a;
      if (!known) {
        std::string best;
        size_t best_d = 3;
        std::vector<std::string> names;
        for (const char* a : allowed) {
          names.emplace_back(a);
          const size_t d = EditDistance(name, a);
          if (d < best_d) {
            best_d = d;
            best = a;
          }
        }
        std::string msg = "unknown key";
        if (!best.empty()) msg += "; did you mean " + Quote(best) + "?";
        msg += " (allowed here: " + JoinNames(names) + ")";
        Fail(k, Join(path, name), msg);
      }
      if (!seen.insert(name).second) Fail(k, Join(path, name), "appears twice");
    }
  }

  double Number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a number, got " + Describe(node));
    if (node.Tag() == "!") Fail(node, key, "expected a number, got the quoted string " + Quote(node.Scalar()));
    std::string_view s = node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) {
      Fail(node, key, "expected a number, got " + Quote(node.Scalar()));
    }
    if (!std::isfinite(v)) Fail(node, key, "must be finite, got " + Quote(node.Scalar()));
    return v;
  }
  double Positive(const YAML::Node& node, const std::string& key) const {
    const double v = Number(node, key);
    if (!(v > 0.0)) Fail(node, key, "must be positive, got " + node.Scalar());
    return v;
  }
  double NonNegative(const YAML::Node& node, const std::string& key) const {
    const double v = Number(node, key);
    if (!(v >= 0.0)) Fail(node, key, "must not be negative, got " + node.Scalar());
    return v;
  }
  long Integer(const YAML::Node& node, const std::string& key, long min_value) const {
    if (!node.IsScalar() || node.Tag() == "!") Fail(node, key, "expected a whole number, got " + Describe(node));
    std::string_view s = node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    long v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) {
      Fail(node, key, "expected a whole number, got " + Quote(node.Scalar()));
    }
    if (v < min_value) Fail(node, key, "must be at least " + std::to_string(min_value) + ", got " + node.Scalar());
    return v;
  }
  bool Bool(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && node.Tag() != "!") {
      const std::string& s = node.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    Fail(node, key, "expected true or false, got " + Describe(node));
  }
  std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a string, got " + Describe(node));
    return node.Scalar();
  }
  std::vector<double> Numbers(const YAML::Node& node, const std::string& key, size_t size) const {
    if (!node.IsSequence() || node.size() != size) {
      Fail(node, key, "expected a list of " + std::to_string(size) + " numbers, got " + Describe(node));
    }
    std::vector<double> v;
    for (size_t i = 0; i < size; ++i) v.push_back(Number(node[i], Index(key, i)));
    return v;
  }
  Vec3 Vector3(const YAML::Node& node, const std::string& key) const {
    const auto v = Numbers(node, key, 3);
    return Vec3(v[0], v[1], v[2]);
  }
  Vec2 Vector2(const YAML::Node& node, const std::string& key) const {
    const auto v = Numbers(node, key, 2);
    return Vec2(v[0], v[1]);
  }
  /// [a, b, c] (a diagonal) or [[3], [3], [3]]; symmetric positive definite.
  Mat3 Inertia(const YAML::Node& node, const std::string& key) const {
    Mat3 m = Mat3::Zero();
    if (node.IsSequence() && node.size() == 3 && node[0].IsSequence()) {
      for (size_t r = 0; r < 3; ++r) m.row(static_cast<Eigen::Index>(r)) = Vector3(node[r], Index(key, r)).transpose();
    } else if (node.IsSequence() && node.size() == 3) {
      m = Vector3(node, key).asDiagonal();
    } else {
      Fail(node, key, "expected 3 diagonal entries or a 3x3 matrix, got " + Describe(node));
    }
    if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + m.norm())) Fail(node, key, "must be symmetric");
    Eigen::LLT<Mat3> llt(m);
    if (llt.info() != Eigen::Success) Fail(node, key, "must be positive definite");
    return m;
  }

  static std::string Describe(const YAML::Node& node) {
    if (!node.IsDefined() || node.IsNull()) return "nothing";
    if (node.IsScalar()) return Quote(node.Scalar());
    if (node.IsSequence()) return "a list of " + std::to_string(node.size());
    if (node.IsMap()) return "a map";
    return "something else";
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

// ---- Sections -------------------------------------------------------------------------------------

void ReadWeights(const Reader& in, const YAML::Node& n, const std::string& path, CostWeights& w) {
  in.CheckKeys(n, path, {"W_p", "w_q", "W_pdot", "W_omega", "W_r", "W_f", "W_tau", "w0", "wN"});
  auto positive3 = [&](const char* key, Vec3& v) {
    if (const YAML::Node c = n[key]) {
      v = in.Vector3(c, Join(path, key));
      if (!(v.array() > 0.0).all()) in.Fail(c, Join(path, key), "every entry must be positive");
    }
  };
  auto positive = [&](const char* key, double& v) {
    if (const YAML::Node c = n[key]) v = in.Positive(c, Join(path, key));
  };
  positive3("W_p", w.W_p);
  positive("w_q", w.w_q);
  positive3("W_pdot", w.W_pdot);
  positive3("W_omega", w.W_omega);
  positive3("W_r", w.W_r);
  positive3("W_f", w.W_f);
  positive3("W_tau", w.W_tau);
  positive("w0", w.w0);
  positive("wN", w.wN);
}

void ReadMpc(const Reader& in, const YAML::Node& n, SimulationConfig& c) {
  const std::string path = "mpc";
  in.CheckKeys(n, path, {"rate", "horizon", "dt", "mu", "reference_leash", "delay_by_solve_time", "weights", "penalty",
                         "constraints", "sqp"});
  OcpSettings& o = c.mpc.ocp;
  if (const YAML::Node x = n["rate"]) c.mpc_rate = in.Positive(x, "mpc.rate");
  if (const YAML::Node x = n["horizon"]) o.horizon = static_cast<int>(in.Integer(x, "mpc.horizon", 1));
  if (const YAML::Node x = n["dt"]) o.dt = in.Positive(x, "mpc.dt");
  if (const YAML::Node x = n["mu"]) o.mu = in.Positive(x, "mpc.mu");
  if (const YAML::Node x = n["reference_leash"]) o.reference_leash = in.Number(x, "mpc.reference_leash");
  if (const YAML::Node x = n["delay_by_solve_time"]) c.delay_by_solve_time = in.Bool(x, "mpc.delay_by_solve_time");
  if (const YAML::Node x = n["weights"]) ReadWeights(in, x, "mpc.weights", o.weights);
  if (const YAML::Node x = n["penalty"]) {
    in.CheckKeys(x, "mpc.penalty", {"K", "eps"});
    PenaltySettings all = o.penalty[PenaltyFamily::kLegReach];
    if (const YAML::Node y = x["K"]) all.K = in.Positive(y, "mpc.penalty.K");
    if (const YAML::Node y = x["eps"]) all.eps = in.Positive(y, "mpc.penalty.eps");
    o.penalty.SetAll(all);
  }
  if (const YAML::Node x = n["constraints"]) {
    in.CheckKeys(x, "mpc.constraints", {"leg_reach", "arm_reach", "unilateral", "friction", "ditches", "regions"});
    ConstraintSwitches& s = o.constraints;
    for (auto [key, flag] : std::initializer_list<std::pair<const char*, bool*>>{
             {"leg_reach", &s.leg_reach}, {"arm_reach", &s.arm_reach}, {"unilateral", &s.unilateral},
             {"friction", &s.friction}, {"ditches", &s.ditches}, {"regions", &s.regions}}) {
      if (const YAML::Node y = x[key]) *flag = in.Bool(y, Join("mpc.constraints", key));
    }
  }
  if (const YAML::Node x = n["sqp"]) {
    const std::string p = "mpc.sqp";
    in.CheckKeys(x, p, {"max_iterations", "max_iterations_first", "step_tolerance", "constraint_tolerance",
                        "merit_equality_weight", "armijo", "backtrack", "max_backtracks", "qp_backend",
                        "rti_line_search"});
    SqpSettings& s = c.mpc.sqp;
    if (const YAML::Node y = x["rti_line_search"]) s.rti_line_search = in.Bool(y, p + ".rti_line_search");
    if (const YAML::Node y = x["max_iterations"]) s.max_iterations = static_cast<int>(in.Integer(y, p + ".max_iterations", 1));
    if (const YAML::Node y = x["max_iterations_first"]) {
      s.max_iterations_first = static_cast<int>(in.Integer(y, p + ".max_iterations_first", 1));
    }
    if (const YAML::Node y = x["step_tolerance"]) s.step_tolerance = in.Positive(y, p + ".step_tolerance");
    if (const YAML::Node y = x["constraint_tolerance"]) {
      s.constraint_tolerance = in.Positive(y, p + ".constraint_tolerance");
    }
    if (const YAML::Node y = x["merit_equality_weight"]) {
      s.merit_equality_weight = in.Positive(y, p + ".merit_equality_weight");
    }
    auto unit_open = [&](const YAML::Node& y, const std::string& key) {
      const double v = in.Number(y, key);
      if (!(v > 0.0 && v < 1.0)) in.Fail(y, key, "must lie strictly between 0 and 1, got " + y.Scalar());
      return v;
    };
    if (const YAML::Node y = x["armijo"]) s.armijo = unit_open(y, p + ".armijo");
    if (const YAML::Node y = x["backtrack"]) s.backtrack = unit_open(y, p + ".backtrack");
    if (const YAML::Node y = x["max_backtracks"]) s.max_backtracks = static_cast<int>(in.Integer(y, p + ".max_backtracks", 0));
    if (const YAML::Node y = x["qp_backend"]) {
      s.qp_backend = in.String(y, p + ".qp_backend");
      if (s.qp_backend != "riccati" && s.qp_backend != "sparse_kkt") {
        in.Fail(y, p + ".qp_backend", "unknown back-end " + Quote(s.qp_backend) + " (known: riccati, sparse_kkt)");
      }
    }
  }
  if (auto e = c.mpc.Validate(); !e.empty()) in.Fail(n, "mpc", e);
}

void ReadFailures(const Reader& in, const YAML::Node& n, FailureThresholds& th) {
  const std::string p = "failures";
  in.CheckKeys(n, p, {"grip_margin", "leg_margin", "fall_height_fraction", "max_tilt_deg", "fatal"});
  if (const YAML::Node x = n["grip_margin"]) th.grip_margin = in.NonNegative(x, p + ".grip_margin");
  if (const YAML::Node x = n["leg_margin"]) th.leg_margin = in.NonNegative(x, p + ".leg_margin");
  if (const YAML::Node x = n["fall_height_fraction"]) {
    th.fall_height_fraction = in.NonNegative(x, p + ".fall_height_fraction");
    if (th.fall_height_fraction >= 1.0) in.Fail(x, p + ".fall_height_fraction", "must be below 1");
  }
  if (const YAML::Node x = n["max_tilt_deg"]) {
    const double deg = in.Positive(x, p + ".max_tilt_deg");
    if (deg > 180.0) in.Fail(x, p + ".max_tilt_deg", "must be at most 180");
    th.max_tilt = deg * kPi / 180.0;
  }
  if (const YAML::Node x = n["fatal"]) {
    in.ExpectSequence(x, p + ".fatal");
    th.fatal.fill(false);
    for (size_t i = 0; i < x.size(); ++i) {
      const std::string name = in.String(x[i], Index(p + ".fatal", i));
      const auto check = FailureCheckFromString(name);
      if (!check) {
        std::vector<std::string> names;
        for (int c = 0; c < kNumFailureChecks; ++c) names.emplace_back(ToString(static_cast<FailureCheck>(c)));
        in.Fail(x[i], Index(p + ".fatal", i), "unknown check " + Quote(name) + " (known: " + JoinNames(names) + ")");
      }
      th.fatal[Z(static_cast<int>(*check))] = true;
    }
  }
}

std::shared_ptr<const HeightMap> ReadTerrain(const Reader& in, const YAML::Node& n) {
  const std::string p = "terrain";
  in.ExpectMap(n, p);
  std::string kind = "flat";
  if (const YAML::Node k = n["kind"]) kind = in.String(k, p + ".kind");
  try {
    if (kind == "flat") {
      in.CheckKeys(n, p, {"kind", "height"});
      double height = 0.0;
      if (const YAML::Node x = n["height"]) height = in.Number(x, p + ".height");
      return std::make_shared<FlatTerrain>(height);
    }
    if (kind == "ramp") {
      in.CheckKeys(n, p, {"kind", "H", "kappa", "x_g", "base"});
      double H = 1.6, kappa = 0.8, x_g = 0.0, base = 0.0;  // Table I
      if (const YAML::Node x = n["H"]) H = in.Positive(x, p + ".H");
      if (const YAML::Node x = n["kappa"]) kappa = in.Number(x, p + ".kappa");
      if (const YAML::Node x = n["x_g"]) {
        x_g = in.Number(x, p + ".x_g");
      } else {
        in.Fail(n, p + ".x_g", "a ramp needs its centre x_g");
      }
      if (const YAML::Node x = n["base"]) base = in.Number(x, p + ".base");
      return std::make_shared<RampTerrain>(H, kappa, x_g, base);
    }
    if (kind == "heightfield") {
      in.CheckKeys(n, p, {"kind", "origin", "spacing", "nx", "ny", "heights"});
      for (const char* req : {"origin", "spacing", "nx", "ny", "heights"}) {
        if (!n[req]) in.Fail(n, Join(p, req), "a height field needs origin, spacing, nx, ny and heights");
      }
      const Vec2 origin = in.Vector2(n["origin"], p + ".origin");
      const double spacing = in.Positive(n["spacing"], p + ".spacing");
      const long nx = in.Integer(n["nx"], p + ".nx", 2);
      const long ny = in.Integer(n["ny"], p + ".ny", 2);
      const YAML::Node h = n["heights"];
      in.ExpectSequence(h, p + ".heights");
      std::vector<double> heights;
      if (h.size() > 0 && h[0].IsSequence()) {
        if (static_cast<long>(h.size()) != ny) in.Fail(h, p + ".heights", "needs ny = " + std::to_string(ny) + " rows");
        for (size_t r = 0; r < h.size(); ++r) {
          const auto row = in.Numbers(h[r], Index(p + ".heights", r), Z(static_cast<int>(nx)));
          heights.insert(heights.end(), row.begin(), row.end());
        }
      } else {
        heights = in.Numbers(h, p + ".heights", Z(static_cast<int>(nx * ny)));
      }
      return std::make_shared<HeightFieldTerrain>(origin, spacing, static_cast<int>(nx), static_cast<int>(ny),
                                                  std::move(heights));
    }
  } catch (const std::invalid_argument& e) {
    in.Fail(n, p, e.what());
  }
  in.Fail(n["kind"], p + ".kind", "unknown terrain " + Quote(kind) + " (known: flat, ramp, heightfield)");
}

// Uniform in [0, 1) from the standard-specified mt19937_64 sequence (std::uniform_real_distribution
// differs between standard libraries).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

std::vector<Ditch> RandomDitches(const Reader& in, const YAML::Node& n, const std::string& p) {
  in.CheckKeys(n, p, {"count", "max_width", "min_width", "x_range", "min_gap", "seed"});
  for (const char* req : {"count", "max_width", "x_range"}) {
    if (!n[req]) in.Fail(n, Join(p, req), "random ditches need count, max_width and x_range");
  }
  const long count = in.Integer(n["count"], p + ".count", 1);
  const double max_width = in.Positive(n["max_width"], p + ".max_width");
  double min_width = 0.5 * max_width;
  if (const YAML::Node x = n["min_width"]) min_width = in.Positive(x, p + ".min_width");
  if (min_width > max_width) in.Fail(n["min_width"], p + ".min_width", "must not exceed max_width");
  const Vec2 range = in.Vector2(n["x_range"], p + ".x_range");
  if (!(range[1] > range[0])) in.Fail(n["x_range"], p + ".x_range", "needs lo < hi");
  double min_gap = 0.3;
  if (const YAML::Node x = n["min_gap"]) min_gap = in.NonNegative(x, p + ".min_gap");
  std::uint64_t seed = 0;
  if (const YAML::Node x = n["seed"]) seed = static_cast<std::uint64_t>(in.Integer(x, p + ".seed", 0));

  std::mt19937_64 rng(seed);
  std::vector<double> widths(Z(static_cast<int>(count)));
  double total = 0.0;
  for (double& w : widths) {
    w = min_width + (max_width - min_width) * Uniform(rng);
    total += w;
  }
  const double free = (range[1] - range[0]) - total - static_cast<double>(count - 1) * min_gap;
  if (free < 0.0) {
    std::ostringstream os;
    os << "is too short for " << count << " ditches with min_gap " << min_gap << " (needs at least "
       << (range[1] - range[0]) - free << " m)";
    in.Fail(n["x_range"], p + ".x_range", os.str());
  }
  // Slack before, between and after the ditches: uniform on the simplex (normalized exponentials).
  std::vector<double> slack(widths.size() + 1);
  double slack_sum = 0.0;
  for (double& s : slack) {
    s = -std::log(1.0 - Uniform(rng));
    slack_sum += s;
  }
  std::vector<Ditch> ditches;
  double x = range[0];
  for (size_t j = 0; j < widths.size(); ++j) {
    x += slack[j] / slack_sum * free + (j > 0 ? min_gap : 0.0);
    Ditch d;
    d.a = 1.0;
    d.b = 0.0;
    d.c = -(x + 0.5 * widths[j]);  // along the y axis, centred at x + w/2
    d.width = widths[j];
    ditches.push_back(d);
    x += widths[j];
  }
  return ditches;
}

std::vector<Ditch> ReadDitches(const Reader& in, const YAML::Node& n) {
  const std::string p = "ditches";
  if (n.IsMap()) {
    in.CheckKeys(n, p, {"random"});
    if (!n["random"]) in.Fail(n, p, "expected a list of ditches or {random: {...}}");
    return RandomDitches(in, n["random"], p + ".random");
  }
  in.ExpectSequence(n, p);
  std::vector<Ditch> ditches;
  for (size_t i = 0; i < n.size(); ++i) {
    const YAML::Node d = n[i];
    const std::string q = Index(p, i);
    in.CheckKeys(d, q, {"x", "a", "b", "c", "width"});
    Ditch ditch;
    if (!d["width"]) in.Fail(d, q + ".width", "every ditch needs a width");
    ditch.width = in.Positive(d["width"], q + ".width");
    if (const YAML::Node x = d["x"]) {
      if (d["a"] || d["b"] || d["c"]) in.Fail(x, q + ".x", "give either x (a ditch along y) or a, b, c, not both");
      ditch.a = 1.0;
      ditch.b = 0.0;
      ditch.c = -in.Number(x, q + ".x");
    } else {
      if (!d["a"] || !d["b"] || !d["c"]) in.Fail(d, q, "needs x, or all of a, b, c");
      ditch.a = in.Number(d["a"], q + ".a");
      ditch.b = in.Number(d["b"], q + ".b");
      ditch.c = in.Number(d["c"], q + ".c");
    }
    try {
      ditch.Validate();
    } catch (const std::invalid_argument& e) {
      in.Fail(d, q, e.what());
    }
    ditches.push_back(ditch);
  }
  return ditches;
}

std::vector<ConvexRegion> ReadRegions(const Reader& in, const YAML::Node& n) {
  const std::string p = "regions";
  in.ExpectSequence(n, p);
  std::vector<ConvexRegion> regions;
  for (size_t i = 0; i < n.size(); ++i) {
    const YAML::Node r = n[i];
    const std::string q = Index(p, i);
    in.CheckKeys(r, q, {"faces", "x", "y"});
    ConvexRegion region;
    if (const YAML::Node faces = r["faces"]) {
      if (r["x"] || r["y"]) in.Fail(faces, q + ".faces", "give either faces or x and y bounds, not both");
      in.ExpectSequence(faces, q + ".faces");
      for (size_t j = 0; j < faces.size(); ++j) {
        const std::string fq = Index(q + ".faces", j);
        in.CheckKeys(faces[j], fq, {"a", "b"});
        if (!faces[j]["a"] || !faces[j]["b"]) in.Fail(faces[j], fq, "a face needs a and b (a . p + b <= 0)");
        region.faces.push_back(HalfSpace{in.Vector3(faces[j]["a"], fq + ".a"), in.Number(faces[j]["b"], fq + ".b")});
      }
    } else {
      if (!r["x"] || !r["y"]) in.Fail(r, q, "needs faces, or x: [lo, hi] and y: [lo, hi]");
      const Vec2 x = in.Vector2(r["x"], q + ".x");
      const Vec2 y = in.Vector2(r["y"], q + ".y");
      if (!(x[1] > x[0])) in.Fail(r["x"], q + ".x", "needs lo < hi");
      if (!(y[1] > y[0])) in.Fail(r["y"], q + ".y", "needs lo < hi");
      region.faces = {HalfSpace{-Vec3::UnitX(), x[0]}, HalfSpace{Vec3::UnitX(), -x[1]},
                      HalfSpace{-Vec3::UnitY(), y[0]}, HalfSpace{Vec3::UnitY(), -y[1]}};
    }
    try {
      region.Validate();
    } catch (const std::invalid_argument& e) {
      in.Fail(r, q, e.what());
    }
    regions.push_back(std::move(region));
  }
  return regions;
}

// One gait: a name, or {gait: name, period, duty, phase_offset} (`at` read by the caller).
Gait ReadGait(const Reader& in, const YAML::Node& n, const std::string& p) {
  auto by_name = [&](const YAML::Node& node, const std::string& key) {
    const std::string name = in.String(node, key);
    auto g = Gait::FromName(name);
    if (!g) in.Fail(node, key, "unknown gait " + Quote(name) + " (known: " + JoinNames(Gait::BuiltinNames()) + ")");
    return *g;
  };
  if (n.IsScalar()) return by_name(n, p);
  in.CheckKeys(n, p, {"at", "gait", "period", "duty", "phase_offset"});
  if (!n["gait"]) in.Fail(n, p + ".gait", "needs the gait's name");
  Gait g = by_name(n["gait"], p + ".gait");
  if (const YAML::Node x = n["period"]) g.period = in.Positive(x, p + ".period");
  if (const YAML::Node x = n["duty"]) {
    g.duty_factor = in.Positive(x, p + ".duty");
    if (g.duty_factor > 1.0) in.Fail(x, p + ".duty", "must be at most 1");
  }
  if (const YAML::Node x = n["phase_offset"]) {
    const auto v = in.Numbers(x, p + ".phase_offset", kNumFeet);
    for (int f = 0; f < kNumFeet; ++f) {
      if (!(v[Z(f)] >= 0.0 && v[Z(f)] < 1.0)) in.Fail(x[Z(f)], Index(p + ".phase_offset", Z(f)), "must be in [0, 1)");
      g.phase_offset[Z(f)] = v[Z(f)];
    }
  }
  if (auto e = g.Validate(); !e.empty()) in.Fail(n, p, e);
  return g;
}

GaitSchedule ReadGaitSchedule(const Reader& in, const YAML::Node& n, const std::string& p, double phase_shift) {
  try {
    if (!n.IsSequence()) {
      if (n.IsMap() && n["at"] && in.NonNegative(n["at"], p + ".at") != 0.0) {
        in.Fail(n["at"], p + ".at", "a single gait starts at 0; give a list of gaits to change gait later");
      }
      return GaitSchedule(ReadGait(in, n, p), phase_shift);
    }
    if (n.size() == 0) in.Fail(n, p, "needs at least one gait");
    GaitSchedule schedule;
    double last = 0.0;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string q = Index(p, i);
      const YAML::Node seg = n[i];
      double at = 0.0;
      if (seg.IsMap() && seg["at"]) {
        at = in.NonNegative(seg["at"], q + ".at");
      } else if (i > 0) {
        in.Fail(seg, q + ".at", "every gait after the first needs its start time `at`");
      }
      const Gait g = ReadGait(in, seg, q);
      if (i == 0) {
        if (at != 0.0) in.Fail(seg["at"], q + ".at", "the first gait must start at 0");
        schedule = GaitSchedule(g, phase_shift);
      } else {
        if (!(at > last)) in.Fail(seg["at"], q + ".at", "gait changes must be in increasing time order");
        schedule.ChangeGait(at, g);
      }
      last = at;
    }
    return schedule;
  } catch (const std::invalid_argument& e) {
    in.Fail(n, p, e.what());
  }
}

struct RobotEntry {
  RobotDescription robot;
  HandAttachment handle;
  GaitSchedule gait;
  std::string preset;
};

RobotEntry ReadRobot(const Reader& in, const YAML::Node& n, size_t index) {
  const std::string p = Index("robots", index);
  in.CheckKeys(n, p, {"preset", "name", "handle", "handle_orientation", "mass", "inertia", "hips", "leg_reach",
                      "shoulder", "arm_reach", "hand_offset", "nominal_height", "hip_offset", "thigh_length",
                      "calf_length", "body_size", "gait", "phase_shift"});
  RobotEntry e;
  RobotDescription& r = e.robot;
  r.name = "robot" + std::to_string(index + 1);
  if (const YAML::Node x = n["preset"]) {
    e.preset = in.String(x, p + ".preset");
    const auto names = RobotPresetNames();
    if (std::find(names.begin(), names.end(), e.preset) == names.end()) {
      in.Fail(x, p + ".preset", "unknown preset " + Quote(e.preset) + " (known: " + JoinNames(names) + ")");
    }
    std::string error;
    const auto preset = LoadRobotPreset(e.preset, &error);
    if (!preset) in.Fail(x, p + ".preset", "cannot load preset " + Quote(e.preset) + ": " + error);
    r = *preset;
  }
  if (const YAML::Node x = n["name"]) r.name = in.String(x, p + ".name");
  if (const YAML::Node x = n["mass"]) r.mass = in.Positive(x, p + ".mass");
  if (const YAML::Node x = n["inertia"]) r.inertia = in.Inertia(x, p + ".inertia");
  if (const YAML::Node x = n["hips"]) {
    if (!x.IsSequence() || x.size() != kNumFeet) in.Fail(x, p + ".hips", "expected 4 hips (LF, RF, LH, RH) of [x, y, z]");
    for (int f = 0; f < kNumFeet; ++f) r.hip_B[Z(f)] = in.Vector3(x[Z(f)], Index(p + ".hips", Z(f)));
  }
  if (const YAML::Node x = n["leg_reach"]) r.leg_reach = in.Positive(x, p + ".leg_reach");
  if (const YAML::Node x = n["shoulder"]) r.shoulder_B = in.Vector3(x, p + ".shoulder");
  if (const YAML::Node x = n["arm_reach"]) r.arm_reach = in.Positive(x, p + ".arm_reach");
  if (const YAML::Node x = n["hand_offset"]) r.hand_offset_B = in.Vector3(x, p + ".hand_offset");
  if (const YAML::Node x = n["nominal_height"]) r.nominal_height = in.Positive(x, p + ".nominal_height");
  if (const YAML::Node x = n["hip_offset"]) r.hip_offset = in.NonNegative(x, p + ".hip_offset");
  if (const YAML::Node x = n["thigh_length"]) r.thigh_length = in.Positive(x, p + ".thigh_length");
  if (const YAML::Node x = n["calf_length"]) r.calf_length = in.Positive(x, p + ".calf_length");
  if (const YAML::Node x = n["body_size"]) {
    r.body_size = in.Vector3(x, p + ".body_size");
    if (!(r.body_size.array() > 0.0).all()) in.Fail(x, p + ".body_size", "every entry must be positive");
  }
  const double reach = (r.hand_offset_B - r.shoulder_B).norm();
  if (reach > r.arm_reach) {
    std::ostringstream os;
    os << "puts the hand " << reach << " m from the shoulder, beyond arm_reach " << r.arm_reach << " m";
    const YAML::Node at = n["hand_offset"] ? n["hand_offset"] : n;
    in.Fail(at, p + ".hand_offset", os.str());
  }
  if (!n["handle"]) in.Fail(n, p + ".handle", "every robot needs its handle: [x, y, z] in the payload frame");
  e.handle.p_B0 = in.Vector3(n["handle"], p + ".handle");
  if (const YAML::Node x = n["handle_orientation"]) {
    const auto v = in.Numbers(x, p + ".handle_orientation", 4);
    e.handle.q_B0 = Quat(v[0], v[1], v[2], v[3]);
    if (std::abs(e.handle.q_B0.norm() - 1.0) > 1e-6) {
      in.Fail(x, p + ".handle_orientation", "must be a unit quaternion [w, x, y, z]");
    }
  }
  double phase_shift = 0.0;
  if (const YAML::Node x = n["phase_shift"]) phase_shift = in.Number(x, p + ".phase_shift");
  if (const YAML::Node x = n["gait"]) {
    e.gait = ReadGaitSchedule(in, x, p + ".gait", phase_shift);
  } else {
    e.gait = GaitSchedule(Gait::Stand(), phase_shift);
  }
  return e;
}

int ReadBody(const Reader& in, const YAML::Node& n, const std::string& key, int num_robots) {
  const std::string name = in.String(n, key);
  if (name == "payload") return 0;
  if (name.rfind("robot", 0) == 0) {
    int i = 0;
    const char* first = name.data() + 5;
    const char* last = name.data() + name.size();
    const auto [ptr, ec] = std::from_chars(first, last, i);
    if (ec == std::errc() && ptr == last && first != last && i >= 1 && i <= num_robots) return i;
  }
  in.Fail(n, key,
          "unknown body " + Quote(name) + " (known: payload, robot1 .. robot" + std::to_string(num_robots) + ")");
}

Scenario ReadScenario(const Reader& in, const YAML::Node& root, const std::string& default_name) {
  in.CheckKeys(root, "", {"name", "description", "duration", "plant_rate", "velocity_error_from", "gravity", "mpc",
                          "plant", "failures", "payload", "robots", "terrain", "ditches", "regions", "commands",
                          "disturbances", "mismatch"});
  Scenario s;
  SimulationConfig& c = s.config;
  s.name = default_name;
  if (const YAML::Node x = root["name"]) s.name = in.String(x, "name");
  if (s.name.empty() || s.name.find_first_of("/\\") != std::string::npos) {
    in.Fail(root["name"], "name", "must be a non-empty name without slashes");
  }
  if (const YAML::Node x = root["description"]) s.description = in.String(x, "description");
  if (const YAML::Node x = root["duration"]) c.duration = in.Positive(x, "duration");
  if (const YAML::Node x = root["plant_rate"]) c.plant.rate = in.Positive(x, "plant_rate");
  if (const YAML::Node x = root["velocity_error_from"]) c.velocity_error_from = in.NonNegative(x, "velocity_error_from");
  if (const YAML::Node x = root["gravity"]) c.team.gravity = in.Vector3(x, "gravity");
  if (const YAML::Node x = root["mpc"]) ReadMpc(in, x, c);
  if (c.mpc_rate > c.plant.rate) {
    in.Fail(root["mpc"]["rate"] ? root["mpc"]["rate"] : root, "mpc.rate", "must not exceed plant_rate");
  }
  c.plant.mu = c.mpc.ocp.mu;  // the same ground unless the plant says otherwise
  if (const YAML::Node x = root["plant"]) {
    in.CheckKeys(x, "plant", {"mu", "swing_clearance"});
    if (const YAML::Node y = x["mu"]) c.plant.mu = in.NonNegative(y, "plant.mu");
    if (const YAML::Node y = x["swing_clearance"]) c.plant.swing_clearance = in.NonNegative(y, "plant.swing_clearance");
  }
  if (const YAML::Node x = root["failures"]) ReadFailures(in, x, c.failures);

  if (const YAML::Node x = root["terrain"]) c.terrain.height = ReadTerrain(in, x);
  if (const YAML::Node x = root["ditches"]) c.terrain.ditches = ReadDitches(in, x);
  if (const YAML::Node x = root["regions"]) c.terrain.allowed_regions = ReadRegions(in, x);

  // Payload.
  PayloadDescription& pl = c.team.payload;
  YAML::Node initial_position(YAML::NodeType::Undefined);
  if (const YAML::Node x = root["payload"]) {
    in.CheckKeys(x, "payload", {"mass", "inertia", "size", "initial_position", "initial_yaw"});
    if (const YAML::Node y = x["mass"]) pl.mass = in.Positive(y, "payload.mass");
    if (const YAML::Node y = x["inertia"]) pl.inertia = in.Inertia(y, "payload.inertia");
    if (const YAML::Node y = x["size"]) {
      pl.size = in.Vector3(y, "payload.size");
      if (!(pl.size.array() > 0.0).all()) in.Fail(y, "payload.size", "every entry must be positive");
    }
    if (const YAML::Node y = x["initial_yaw"]) c.payload_initial_yaw = in.Number(y, "payload.initial_yaw");
    initial_position = x["initial_position"];
  }

  // Robots.
  const YAML::Node robots = root["robots"];
  if (!robots) in.Fail(root, "robots", "a scenario needs at least one robot");
  in.ExpectSequence(robots, "robots");
  if (robots.size() == 0) in.Fail(robots, "robots", "a scenario needs at least one robot");
  for (size_t i = 0; i < robots.size(); ++i) {
    RobotEntry e = ReadRobot(in, robots[i], i);
    c.team.robots.push_back(std::move(e.robot));
    pl.handles.push_back(e.handle);
    c.gaits.push_back(std::move(e.gait));
    s.presets.push_back(e.preset);
  }
  const int R = c.team.num_robots();
  if (auto e = ValidateTeam(c.team); !e.empty()) in.Fail(robots, "robots", e);

  // Initial payload pose: given, or resting at the height the controller's reference would pick.
  c.payload_initial_position = Vec3(0.0, 0.0, std::numeric_limits<double>::quiet_NaN());
  if (initial_position.IsDefined()) {
    if (initial_position.IsSequence() && initial_position.size() == 2) {
      c.payload_initial_position.head<2>() = in.Vector2(initial_position, "payload.initial_position");
    } else {
      c.payload_initial_position = in.Vector3(initial_position, "payload.initial_position");
    }
  }
  if (!std::isfinite(c.payload_initial_position.z())) {
    PlanarPose pose;
    pose.xy = c.payload_initial_position.head<2>();
    pose.yaw = c.payload_initial_yaw;
    c.payload_initial_position.z() = PayloadPoseOnTerrain(c.team, c.terrain, pose).p.z();
  }

  // Commands.
  if (const YAML::Node x = root["commands"]) {
    const bool single = x.IsMap();
    if (!single) in.ExpectSequence(x, "commands");
    const size_t count = single ? 1 : x.size();
    for (size_t i = 0; i < count; ++i) {
      const YAML::Node cmd = single ? x : x[i];
      const std::string q = single ? std::string("commands") : Index("commands", i);
      in.CheckKeys(cmd, q, {"at", "vx", "vy", "yaw_rate"});
      CommandSegment seg;
      if (const YAML::Node y = cmd["at"]) seg.start_time = in.NonNegative(y, q + ".at");
      if (const YAML::Node y = cmd["vx"]) seg.command.vx = in.Number(y, q + ".vx");
      if (const YAML::Node y = cmd["vy"]) seg.command.vy = in.Number(y, q + ".vy");
      if (const YAML::Node y = cmd["yaw_rate"]) seg.command.yaw_rate = in.Number(y, q + ".yaw_rate");
      if (!c.commands.empty() && seg.start_time < c.commands.back().start_time) {
        in.Fail(cmd["at"] ? cmd["at"] : cmd, q + ".at", "commands must be in time order");
      }
      c.commands.push_back(seg);
    }
  }
  if (c.commands.empty()) c.commands.push_back(CommandSegment{});

  // Disturbances.
  if (const YAML::Node x = root["disturbances"]) {
    in.ExpectSequence(x, "disturbances");
    for (size_t i = 0; i < x.size(); ++i) {
      const std::string q = Index("disturbances", i);
      const YAML::Node d = x[i];
      in.CheckKeys(d, q, {"body", "at", "duration", "force", "torque"});
      for (const char* req : {"body", "at", "duration"}) {
        if (!d[req]) in.Fail(d, Join(q, req), "a disturbance needs body, at and duration");
      }
      Disturbance dist;
      dist.body = ReadBody(in, d["body"], q + ".body", R);
      dist.start_time = in.NonNegative(d["at"], q + ".at");
      dist.duration = in.NonNegative(d["duration"], q + ".duration");
      if (const YAML::Node y = d["force"]) dist.force_W = in.Vector3(y, q + ".force");
      if (const YAML::Node y = d["torque"]) dist.torque_W = in.Vector3(y, q + ".torque");
      c.disturbances.push_back(dist);
    }
  }

  // Model mismatch: the plant's payload.
  if (const YAML::Node x = root["mismatch"]) {
    in.CheckKeys(x, "mismatch", {"payload_mass", "payload_inertia"});
    if (const YAML::Node y = x["payload_mass"]) c.mismatch.payload_mass = in.Positive(y, "mismatch.payload_mass");
    if (const YAML::Node y = x["payload_inertia"]) {
      c.mismatch.payload_inertia = in.Inertia(y, "mismatch.payload_inertia");
    }
  }

  if (auto e = c.Validate(); !e.empty()) in.Fail(root, "", e);
  return s;
}

// ---- config.json ----------------------------------------------------------------------------------

using Json = nlohmann::ordered_json;

Json ToJson(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }
Json ToJson(const Vec2& v) { return Json::array({v.x(), v.y()}); }
Json ToJson(const Mat3& m) { return Json::array({ToJson(Vec3(m.row(0))), ToJson(Vec3(m.row(1))), ToJson(Vec3(m.row(2)))}); }

Json GaitToJson(const GaitSchedule& schedule) {
  Json list = Json::array();
  for (const GaitSegment& seg : schedule.segments()) {
    Json g;
    g["at"] = seg.start_time;
    g["gait"] = seg.gait.name;
    g["period"] = seg.gait.period;
    g["duty"] = seg.gait.duty_factor;
    g["phase_offset"] = Json::array();
    for (double o : seg.gait.phase_offset) g["phase_offset"].push_back(o);
    list.push_back(g);
  }
  return list;
}

Json TerrainToJson(const HeightMap& h) {
  Json t;
  t["kind"] = h.Kind();
  if (const auto* flat = dynamic_cast<const FlatTerrain*>(&h)) {
    t["height"] = flat->height();
  } else if (const auto* ramp = dynamic_cast<const RampTerrain*>(&h)) {
    t["H"] = ramp->H();
    t["kappa"] = ramp->kappa();
    t["x_g"] = ramp->x_g();
    t["base"] = ramp->base();
  } else if (const auto* field = dynamic_cast<const HeightFieldTerrain*>(&h)) {
    t["origin"] = ToJson(field->origin());
    t["spacing"] = field->spacing();
    t["nx"] = field->nx();
    t["ny"] = field->ny();
    t["heights"] = field->heights();
  }
  return t;
}

}  // namespace

ScenarioError::ScenarioError(std::string file, int line, int column, std::string key, const std::string& problem)
    : std::runtime_error(Where(file, line, column, key, problem)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)) {}

Scenario LoadScenarioText(const std::string& text, const std::string& source) {
  const Reader in(source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ScenarioError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.mark.column >= 0 ? e.mark.column + 1 : 0,
                        "", "not valid YAML: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull()) throw ScenarioError(source, 0, 0, "", "the scenario is empty");
  const std::string stem = std::filesystem::path(source).stem().string();
  try {
    Scenario s = ReadScenario(in, root, stem.empty() || stem.front() == '<' ? "scenario" : stem);
    s.source = source;
    return s;
  } catch (const YAML::Exception& e) {
    // A malformed tree that the checks above did not anticipate.
    throw ScenarioError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.mark.column >= 0 ? e.mark.column + 1 : 0,
                        "", e.msg);
  }
}

Scenario LoadScenarioFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ScenarioError(path, 0, 0, "", "cannot open the file");
  std::ostringstream text;
  text << file.rdbuf();
  return LoadScenarioText(text.str(), path);
}

const char* DefaultScenarioYaml() {
  // Kept identical to scenarios/push.yaml (a test compares the two).
  return R"(# The paper's disturbance rejection (§IV-B, Fig. 5): two Laikagos trot in place holding a beam still;
# at t = 3.2 s robot 1 is pushed with 164 N along y for 0.8 s. The payload must stay where it is
# (within 5 cm) and no robot may fall or lose its grip. This is also `caravan run`'s built-in default.
name: push
description: >-
  Two Laikagos trot in place holding a beam still; at t = 3.2 s robot 1 is pushed with 164 N along y
  for 0.8 s.
duration: 8.0
plant_rate: 1000
mpc:
  # The paper's rate and horizon (30 Hz, 15 x 1/30 s), with three SQP iterations per step (a step
  # takes about 2.5 ms): with one, the plan catches up with the push too late and a stance leg ends
  # beyond its reach when the push ends.
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  # A 2 cm blend keeps the optimum off the reach limits (the plant allows 1 cm beyond them).
  penalty: {K: 1000.0, eps: 0.02}
  # Weaker foothold regularization lets the feet step out under the push.
  weights: {W_r: [3.0, 3.0, 3.0]}
  sqp: {max_iterations: 3}
payload:
  mass: 16.0
  inertia: [1.6, 24.0, 1.6]
  size: [4.2, 0.15, 0.15]
  initial_position: [0.0, 0.0]   # height: resting on the robots' hands
robots:
  # A slightly crouched stance (0.40 m instead of the preset's 0.455 m) leaves the legs room to
  # step sideways under the push.
  - {preset: laikago, handle: [1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
commands:
  - {at: 0.0, vx: 0.0, vy: 0.0, yaw_rate: 0.0}
disturbances:
  - {body: robot1, at: 3.2, duration: 0.8, force: [0.0, 164.0, 0.0]}
)";
}

Scenario DefaultScenario() { return LoadScenarioText(DefaultScenarioYaml(), "<built-in default>"); }

std::string ScenarioToJson(const Scenario& s) {
  const SimulationConfig& c = s.config;
  const OcpSettings& o = c.mpc.ocp;
  const SqpSettings& q = c.mpc.sqp;
  Json j;
  j["name"] = s.name;
  j["description"] = s.description;
  j["duration"] = c.duration;
  j["plant_rate"] = c.plant.rate;
  j["velocity_error_from"] = c.velocity_error_from;
  j["gravity"] = ToJson(c.team.gravity);
  Json& m = j["mpc"];
  m["rate"] = c.mpc_rate;
  m["horizon"] = o.horizon;
  m["dt"] = o.dt;
  m["mu"] = o.mu;
  m["reference_leash"] = o.reference_leash;
  m["delay_by_solve_time"] = c.delay_by_solve_time;
  const CostWeights& w = o.weights;
  m["weights"] = Json{{"W_p", ToJson(w.W_p)},         {"w_q", w.w_q},   {"W_pdot", ToJson(w.W_pdot)},
                      {"W_omega", ToJson(w.W_omega)}, {"W_r", ToJson(w.W_r)}, {"W_f", ToJson(w.W_f)},
                      {"W_tau", ToJson(w.W_tau)},     {"w0", w.w0},     {"wN", w.wN}};
  m["penalty"] = Json{{"K", o.penalty[PenaltyFamily::kLegReach].K}, {"eps", o.penalty[PenaltyFamily::kLegReach].eps}};
  const ConstraintSwitches& cs = o.constraints;
  m["constraints"] = Json{{"leg_reach", cs.leg_reach}, {"arm_reach", cs.arm_reach}, {"unilateral", cs.unilateral},
                          {"friction", cs.friction},   {"ditches", cs.ditches},     {"regions", cs.regions}};
  m["sqp"] = Json{{"max_iterations", q.max_iterations},
                  {"max_iterations_first", q.max_iterations_first},
                  {"step_tolerance", q.step_tolerance},
                  {"constraint_tolerance", q.constraint_tolerance},
                  {"merit_equality_weight", q.merit_equality_weight},
                  {"armijo", q.armijo},
                  {"backtrack", q.backtrack},
                  {"max_backtracks", q.max_backtracks},
                  {"qp_backend", q.qp_backend},
                  {"rti_line_search", q.rti_line_search}};
  j["plant"] = Json{{"mu", c.plant.mu}, {"swing_clearance", c.plant.swing_clearance}};
  Json& f = j["failures"];
  f["grip_margin"] = c.failures.grip_margin;
  f["leg_margin"] = c.failures.leg_margin;
  f["fall_height_fraction"] = c.failures.fall_height_fraction;
  f["max_tilt_deg"] = c.failures.max_tilt * 180.0 / kPi;
  f["fatal"] = Json::array();
  for (int k = 0; k < kNumFailureChecks; ++k) {
    if (c.failures.fatal[Z(k)]) f["fatal"].push_back(ToString(static_cast<FailureCheck>(k)));
  }
  const PayloadDescription& pl = c.team.payload;
  j["payload"] = Json{{"mass", pl.mass},
                      {"inertia", ToJson(pl.inertia)},
                      {"size", ToJson(pl.size)},
                      {"initial_position", ToJson(c.payload_initial_position)},
                      {"initial_yaw", c.payload_initial_yaw}};
  Json& robots = j["robots"] = Json::array();
  for (int i = 0; i < c.team.num_robots(); ++i) {
    const RobotDescription& r = c.team.robots[Z(i)];
    const HandAttachment& h = pl.handles[Z(i)];
    Json rj;
    if (Z(i) < s.presets.size() && !s.presets[Z(i)].empty()) rj["preset"] = s.presets[Z(i)];
    rj["name"] = r.name;
    rj["handle"] = ToJson(h.p_B0);
    rj["handle_orientation"] = Json::array({h.q_B0.w(), h.q_B0.x(), h.q_B0.y(), h.q_B0.z()});
    rj["mass"] = r.mass;
    rj["inertia"] = ToJson(r.inertia);
    rj["hips"] = Json::array();
    for (const Vec3& hip : r.hip_B) rj["hips"].push_back(ToJson(hip));
    rj["leg_reach"] = r.leg_reach;
    rj["shoulder"] = ToJson(r.shoulder_B);
    rj["arm_reach"] = r.arm_reach;
    rj["hand_offset"] = ToJson(r.hand_offset_B);
    rj["nominal_height"] = r.nominal_height;
    rj["hip_offset"] = r.hip_offset;
    rj["thigh_length"] = r.thigh_length;
    rj["calf_length"] = r.calf_length;
    rj["body_size"] = ToJson(r.body_size);
    rj["gait"] = GaitToJson(c.gaits[Z(i)]);
    rj["phase_shift"] = c.gaits[Z(i)].phase_shift();
    robots.push_back(rj);
  }
  j["terrain"] = TerrainToJson(*c.terrain.height);
  Json& ditches = j["ditches"] = Json::array();
  for (const Ditch& d : c.terrain.ditches) ditches.push_back(Json{{"a", d.a}, {"b", d.b}, {"c", d.c}, {"width", d.width}});
  Json& regions = j["regions"] = Json::array();
  for (const ConvexRegion& r : c.terrain.allowed_regions) {
    Json faces = Json::array();
    for (const HalfSpace& hs : r.faces) faces.push_back(Json{{"a", ToJson(hs.a)}, {"b", hs.b}});
    regions.push_back(Json{{"faces", faces}});
  }
  Json& commands = j["commands"] = Json::array();
  for (const CommandSegment& seg : c.commands) {
    commands.push_back(Json{{"at", seg.start_time},
                            {"vx", seg.command.vx},
                            {"vy", seg.command.vy},
                            {"yaw_rate", seg.command.yaw_rate}});
  }
  Json& dist = j["disturbances"] = Json::array();
  for (const Disturbance& d : c.disturbances) {
    dist.push_back(Json{{"body", BodyName(d.body)},
                        {"at", d.start_time},
                        {"duration", d.duration},
                        {"force", ToJson(d.force_W)},
                        {"torque", ToJson(d.torque_W)}});
  }
  const TeamDescription plant = PlantTeam(c);
  j["mismatch"] = Json{{"payload_mass", plant.payload.mass}, {"payload_inertia", ToJson(plant.payload.inertia)}};
  return j.dump(2) + "\n";
}

}  // namespace caravan
