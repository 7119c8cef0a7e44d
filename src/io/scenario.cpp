#include "caravan/io/scenario.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>

#include "caravan/model/presets.hpp"
#include "caravan/ocp/references.hpp"

// The schema is one table, the Fill* functions below: each key is described once, by its name, its codec
// (type and range, how a value is read and written), the member it binds to, its unit and a one-line doc.
// The reader (Table::Read), the config.json writer (Table::Write) and docs/scenario.md (Table::Document)
// all derive from it. A key's default is its value in the default-constructed target unless it documents
// another.

namespace caravan {

namespace {

namespace fs = std::filesystem;

using Json = nlohmann::ordered_json;
inline size_t Z(long i) { return static_cast<size_t>(i); }
constexpr double kPi = 3.14159265358979323846;

std::string Where(const std::string& file, int line, int column, const std::string& key,
                  const std::string& problem) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line) + ":" + std::to_string(column);
  s += ": ";
  if (!key.empty()) s += key + ": ";
  return s + problem;
}

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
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

std::string JoinNames(const std::vector<std::string>& names, const char* separator = ", ") {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? separator : "") + names[i];
  return s;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

std::string Describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return Quote(node.Scalar());
  if (node.IsSequence()) return "a list of " + std::to_string(node.size());
  if (node.IsMap()) return "a map";
  return "something else";
}

/// "unknown key; did you mean 'x'? (allowed here: ...)"
std::string UnknownKey(const std::string& name, const std::vector<std::string>& allowed) {
  std::string best;
  size_t best_d = 3;
  for (const std::string& a : allowed) {
    if (const size_t d = EditDistance(name, a); d < best_d) best_d = d, best = a;
  }
  return "unknown key" + (best.empty() ? "" : "; did you mean " + Quote(best) + "?") + " (allowed here: " +
         JoinNames(allowed) + ")";
}

struct Reader {
  std::string file;
  Scenario* scenario;  ///< being read: takes the warnings; keys may refer to what was read before them
};

// A node of the file and its key path; every failure names the file, the position and the key. A missing
// key has an undefined node, and its errors point at the enclosing map.
struct At {
  const Reader* in;
  YAML::Node node;
  std::string path;
  YAML::Mark mark;

  explicit operator bool() const { return node.IsDefined(); }
  At operator[](const std::string& key) const {
    return Child(node.IsMap() ? node[key] : Undefined(), Join(path, key));
  }
  At operator[](size_t i) const { return Child(node.IsSequence() ? node[i] : Undefined(), Index(path, i)); }
  At Child(const YAML::Node& n, std::string p) const {
    return n.IsDefined() ? At{in, n, std::move(p), n.Mark()} : At{in, Undefined(), std::move(p), mark};
  }
  static YAML::Node Undefined() { return YAML::Node(YAML::NodeType::Undefined); }
  size_t size() const { return node.size(); }

  int line() const { return mark.line >= 0 ? mark.line + 1 : 0; }
  int column() const { return mark.line >= 0 ? mark.column + 1 : 0; }
  [[noreturn]] void Fail(const std::string& problem) const {
    throw ScenarioError(in->file, line(), column(), path, problem);
  }
  void Warn(const std::string& message) const {
    in->scenario->warnings.push_back(Where(in->file, line(), column(), "", "warning: " + message));
  }
  void ExpectMap() const {
    const std::string what = path.empty() ? "(top level)" : path;
    if (!node.IsMap()) At{in, node, what, mark}.Fail("expected a map of keys, got " + Describe(node));
  }
  void ExpectList() const {
    if (!node.IsSequence()) Fail("expected a list, got " + Describe(node));
  }
  /// Every key must be in `allowed`, and appear once.
  void CheckKeys(const std::vector<std::string>& allowed) const {
    ExpectMap();
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar()) Child(it->first, path).Fail("keys must be plain names");
      const std::string name = it->first.Scalar();
      const At key = Child(it->first, Join(path, name));
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) key.Fail(UnknownKey(name, allowed));
      if (!seen.insert(name).second) key.Fail("appears twice");
    }
  }
};

// ---- Values ---------------------------------------------------------------------------------------

/// `what`: "a number" (a double) or "a whole number" (an integer); a quoted string is neither.
template <class N>
N ParseScalar(const At& a, const std::string& what) {
  if (!a.node.IsScalar()) a.Fail("expected " + what + ", got " + Describe(a.node));
  const std::string& text = a.node.Scalar();
  const std::string expected = "expected " + what + ", got ";
  if (a.node.Tag() == "!") {
    a.Fail(expected + (std::is_integral_v<N> ? "" : "the quoted string ") + Quote(text));
  }
  std::string_view s = text;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  N v{};
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) a.Fail(expected + Quote(text));
  return v;
}

double ParseNumber(const At& a) {
  const double v = ParseScalar<double>(a, "a number");
  if (!std::isfinite(v)) a.Fail("must be finite, got " + Quote(a.node.Scalar()));
  return v;
}

std::vector<double> ParseNumbers(const At& a, size_t size) {
  if (!a.node.IsSequence() || a.size() != size) {
    a.Fail("expected a list of " + std::to_string(size) + " numbers, got " + Describe(a.node));
  }
  std::vector<double> v;
  for (size_t i = 0; i < size; ++i) v.push_back(ParseNumber(a[i]));
  return v;
}

template <int N>
Json ToJson(const Eigen::Matrix<double, N, 1>& v) {
  Json j = Json::array();
  for (const double x : v) j.push_back(x);
  return j;
}
Json ToJson(const Mat3& m) {
  return Json::array({ToJson<3>(m.row(0)), ToJson<3>(m.row(1)), ToJson<3>(m.row(2))});
}

/// One kind of value: its type and range as documented, how it is read and written.
template <class V>
struct Codec {
  std::string type;
  std::function<V(const At&)> read;
  std::function<Json(const V&)> write = [](const V& v) { return Json(v); };
};

const Codec<double> kNumber{"number", ParseNumber};
/// `base`, then a range check failing with "<problem>, got <value>".
Codec<double> Limit(const Codec<double>& base, std::string type, std::string problem, bool (*ok)(double)) {
  return {std::move(type), [base, ok, problem](const At& a) {
            const double v = base.read(a);
            if (!ok(v)) a.Fail(problem + ", got " + a.node.Scalar());
            return v;
          }};
}
const auto kPositive = Limit(kNumber, "number > 0", "must be positive", [](double v) { return v > 0.0; });
const auto kNonNegative =
    Limit(kNumber, "number >= 0", "must not be negative", [](double v) { return v >= 0.0; });
const auto kUnitOpen = Limit(kNumber, "number in (0, 1)", "must lie strictly between 0 and 1",
                             [](double v) { return v > 0.0 && v < 1.0; });
const auto kDuty =
    Limit(kPositive, "number in (0, 1]", "must be at most 1", [](double v) { return v <= 1.0; });
const auto kFraction =
    Limit(kNonNegative, "number in [0, 1)", "must be below 1", [](double v) { return v < 1.0; });
const auto kUnitClosed = Limit(kNonNegative, "number in [0, 1]", "must be at most 1", [](double v) { return v <= 1.0; });
const auto kTilt =
    Limit(kPositive, "number in (0, 180]", "must be at most 180", [](double v) { return v <= 180.0; });

/// An integer in [min, max], checked before any conversion (so 4294967297 never wraps to 1).
template <class I>
Codec<I> Int(long min, long max) {
  return {"integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]", [min, max](const At& a) {
            const long v = ParseScalar<long>(a, "a whole number");
            if (v < min) a.Fail("must be at least " + std::to_string(min) + ", got " + a.node.Scalar());
            if (v > max) a.Fail("must be at most " + std::to_string(max) + ", got " + a.node.Scalar());
            return static_cast<I>(v);
          }};
}

// Documented limits on what a scenario may ask for, so that no input runs away with time or memory.
constexpr long kMaxHorizon = 300;             // stages (10 s at the paper's 1/30 s)
constexpr long kMaxIterations = 1000;         // SQP iterations per step
constexpr long kMaxGridSide = 4096;           // height-field samples along x or y
constexpr long kMaxGridCells = 4L * 1024 * 1024;
constexpr long kMaxRandomDitches = 10000;
constexpr double kMaxDuration = 86400.0;      // s
constexpr double kMaxPlantRate = 100000.0;    // Hz
constexpr double kMaxPlantSteps = 1e9;        // duration x plant_rate
constexpr long kMaxRobots = 16;
constexpr size_t kMaxFileBytes = 16u << 20;   // a scenario file, checked before it is parsed

bool ParseBool(const At& a) {
  const std::string s = a.node.IsScalar() && a.node.Tag() != "!" ? a.node.Scalar() : "";
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s != "false" && s != "False" && s != "FALSE") a.Fail("expected true or false, got " + Describe(a.node));
  return false;
}
/// A string without control characters (NUL included); `text` also allows tabs and line breaks.
std::string ParseString(const At& a, bool text) {
  if (!a.node.IsScalar()) a.Fail("expected a string, got " + Describe(a.node));
  const std::string& s = a.node.Scalar();
  for (size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if ((c < 0x20 || c == 0x7f) && !(text && (c == '\t' || c == '\n'))) {
      std::ostringstream os;
      os << "must not contain control characters, got byte 0x" << std::hex << std::setw(2) << std::setfill('0')
         << static_cast<int>(c) << " at offset " << std::dec << i;
      a.Fail(os.str());
    }
  }
  return s;
}
const Codec<bool> kBool{"true | false", ParseBool};
const Codec<std::string> kString{"string, no control characters", [](const At& a) { return ParseString(a, false); }};
const Codec<std::string> kText{"string (tabs and line breaks allowed)", [](const At& a) { return ParseString(a, true); }};
/// One of `names`; anything else fails with "unknown <what> 'x' (known: ...)".
Codec<std::string> OneOf(std::vector<std::string> names, std::string what) {
  return {JoinNames(names, " | "), [names, what](const At& a) {
            std::string s = kString.read(a);
            if (std::find(names.begin(), names.end(), s) == names.end()) {
              a.Fail("unknown " + what + " " + Quote(s) + " (known: " + JoinNames(names) + ")");
            }
            return s;
          }};
}
const Codec<FrictionModel> kFrictionModel{
    "pyramid | inner_octagon",
    [](const At& a) {
      const std::string s = OneOf({"pyramid", "inner_octagon"}, "friction model").read(a);
      return s == "pyramid" ? FrictionModel::kPyramid : FrictionModel::kInnerOctagon;
    },
    [](const FrictionModel& m) { return Json(ToString(m)); }};

template <int N>
Codec<Eigen::Matrix<double, N, 1>> Vector(std::string type, bool positive = false) {
  return {std::move(type),
          [positive](const At& a) {
            const Eigen::Matrix<double, N, 1> v(ParseNumbers(a, N).data());
            if (positive && !(v.array() > 0.0).all()) a.Fail("every entry must be positive");
            return v;
          },
          [](const Eigen::Matrix<double, N, 1>& v) { return ToJson<N>(v); }};
}
/// Exactly N values of `codec`.
template <size_t N, class V>
Codec<std::array<V, N>> Each(const Codec<V>& codec, std::string type, std::string wrong_size) {
  return {std::move(type),
          [codec, wrong_size](const At& a) {
            if (!a.node.IsSequence() || a.size() != N) a.Fail(wrong_size + Describe(a.node));
            std::array<V, N> v;
            for (size_t i = 0; i < N; ++i) v[i] = codec.read(a[i]);
            return v;
          },
          [codec](const std::array<V, N>& v) {
            Json j = Json::array();
            for (const V& x : v) j.push_back(codec.write(x));
            return j;
          }};
}
const auto kVec2 = Vector<2>("[x, y]");
const auto kVec3 = Vector<3>("[x, y, z]");
const auto kPositiveVec3 = Vector<3>("[x, y, z], each > 0", true);
const Codec<Vec2> kInterval{"[lo, hi], lo < hi",
                            [](const At& a) {
                              const Vec2 v = kVec2.read(a);
                              if (!(v[1] > v[0])) a.Fail("needs lo < hi");
                              return v;
                            },
                            kVec2.write};

/// [a, b, c] (a diagonal) or [[3], [3], [3]]; symmetric positive definite.
Mat3 ParseInertia(const At& a) {
  Mat3 m = Mat3::Zero();
  if (a.node.IsSequence() && a.size() == 3 && a.node[0].IsSequence()) {
    for (size_t r = 0; r < 3; ++r) m.row(static_cast<Eigen::Index>(r)) = kVec3.read(a[r]).transpose();
  } else if (a.node.IsSequence() && a.size() == 3) {
    m = kVec3.read(a).asDiagonal();
  } else {
    a.Fail("expected 3 diagonal entries or a 3x3 matrix, got " + Describe(a.node));
  }
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + m.norm())) a.Fail("must be symmetric");
  if (Eigen::LLT<Mat3>(m).info() != Eigen::Success) a.Fail("must be positive definite");
  return m;
}
const Codec<Mat3> kInertia{"[xx, yy, zz] | [[3], [3], [3]], symmetric positive definite", ParseInertia,
                           [](const Mat3& m) { return ToJson(m); }};

// ---- Tables ---------------------------------------------------------------------------------------

/// The documentation being written: the sections, and the rows of the table of deprecated keys.
struct Doc {
  std::string md, deprecated;
  /// The keys allowed in each map, by its path with "[]" for list indices, for the check before the tree
  /// is built (Screen). A map reachable by several tables allows the keys of them all: terrain (one table
  /// per kind), a single map given for a list (`commands`, a robot's `gait`) and `ditches: {random: ...}`.
  std::map<std::string, std::vector<std::string>> keys;
  /// The keys of each table of such a path by the value of its map's `kind` (terrain).
  std::map<std::string, std::map<std::string, std::vector<std::string>>> by_kind;

  /// Allows `names` (too) in the map at `path`.
  void Allow(const std::string& path, const std::vector<std::string>& names) {
    std::vector<std::string>& allowed = keys[path];
    for (const std::string& n : names) {
      if (std::find(allowed.begin(), allowed.end(), n) == allowed.end()) allowed.push_back(n);
    }
  }
  /// The keys allowed in the map at `path` whose `kind` is `kind` ("" when not given before the key);
  /// null for a map the schema does not document.
  const std::vector<std::string>* Allowed(const std::string& path, const std::string& kind) const {
    if (const auto it = by_kind.find(path); it != by_kind.end()) {
      if (const auto k = it->second.find(kind); k != it->second.end()) return &k->second;
    }
    const auto it = keys.find(path);
    return it == keys.end() ? nullptr : &it->second;
  }
};

/// A default for the docs: "[0, 0, -9.81]", "1e-08", "true".
std::string Pretty(const Json& j) {
  if (j.is_array() || j.is_object()) {
    std::string s;
    for (auto it = j.begin(); it != j.end(); ++it) {
      s += (s.empty() ? "" : ", ") + (j.is_object() ? it.key() + ": " : "") + Pretty(*it);
    }
    return j.is_array() ? "[" + s + "]" : "{" + s + "}";
  }
  std::ostringstream os;
  if (j.is_number_float()) os << std::setprecision(6) << j.get<double>();
  if (j.is_string()) os << (j.get<std::string>().empty() ? "\"\"" : j.get<std::string>());
  return j.is_number_float() || j.is_string() ? os.str() : j.dump();
}

/// A Markdown table cell.
std::string Cell(const std::string& s) {
  std::string cell;
  for (const char c : s) cell += c == '|' ? std::string("\\|") : std::string(1, c);
  return cell;
}

template <class T>
using ReadFn = std::function<void(const At&, T&)>;
using DocFn = std::function<void(const std::string& path, int level, Doc&)>;

/// One key of a map whose values land in a T.
template <class T>
struct Key {
  std::string name, type, unit, doc;
  ReadFn<T> read;                            ///< when the key is present (or `always`)
  std::function<Json(const T&)> write = {};  ///< empty: never written (shorthands, deprecated keys)
  DocFn sub = {};                            ///< documents the maps nested under it
  std::optional<std::string> def = {};       ///< the default as documented, when not the default T's
  std::string required = {};                 ///< the error when it is missing; empty: optional
  std::string replaced_by = {};              ///< deprecated, replaced by this (relative) key; read first
  bool always = false;                       ///< read even when absent (a nested map: its checks apply)

  Key& Required(std::string message) { return required = std::move(message), *this; }
  Key& Default(std::string text) { return def = std::move(text), *this; }
  Key& Deprecated(std::string replacement) { return replaced_by = std::move(replacement), *this; }
  Key& Sub(DocFn f) { return sub = std::move(f), *this; }
};

/// Binds a key to a member of the target: AT(mpc.ocp.dt).
#define AT(member) \
  [](auto& x) -> auto& { return x.member; }

template <class T>
struct Table {
  std::string note;          ///< for the docs
  std::vector<Key<T>> keys;  ///< in the order they are read, written and documented
  ReadFn<T> before, after;   ///< around the keys (also when the map is absent)
  std::string deprecation;   ///< why the deprecated keys are, and what follows their replacements
  std::string deprecation_hint;

  Key<T>& Custom(std::string name, std::string type, std::string unit, std::string doc, ReadFn<T> read,
                 std::function<Json(const T&)> write = {}) {
    return keys.emplace_back(Key<T>{std::move(name), std::move(type), std::move(unit), std::move(doc),
                                    std::move(read), std::move(write)});
  }
  template <class V, class Get>
  Key<T>& Field(std::string name, const Codec<V>& codec, Get get, std::string unit, std::string doc) {
    return Custom(
        std::move(name), codec.type, std::move(unit), std::move(doc),
        [codec, get](const At& a, T& t) { get(t) = codec.read(a); },
        [codec, get](const T& t) { return codec.write(get(t)); });
  }
  template <class U, class Get>
  Key<T>& Map(std::string name, const Table<U>& table, Get get, std::string doc) {
    Key<T>& k = Custom(
        std::move(name), "map", "", std::move(doc),
        [&table, get](const At& a, T& t) { table.Read(a, get(t)); },
        [&table, get](const T& t) { return table.Write(get(t)); });
    k.always = true;
    return k.Sub([&table](const std::string& p, int level, Doc& d) { table.Document(p, "", level, d); });
  }
  template <class E, class Get>
  Key<T>& List(std::string name, const Table<E>& table, Get get, std::string doc, bool or_one = false) {
    return Custom(
               std::move(name), or_one ? "list of maps, or one map" : "list of maps", "", std::move(doc),
               [&table, get, or_one](const At& a, T& t) { get(t) = table.ReadList(a, or_one); },
               [&table, get](const T& t) { return table.WriteList(get(t)); })
        .Sub([&table, or_one](const std::string& p, int level, Doc& d) {
          table.Document(p + "[]", "", level, d);
          if (or_one) d.Allow(p, table.KeyNames());  // one map instead of the list
        });
  }

  std::vector<std::string> KeyNames() const {
    std::vector<std::string> names;
    for (const Key<T>& k : keys) names.push_back(k.name);
    return names;
  }

  /// `a` may be absent: then only `before`, `after` and the `always` keys run.
  void Read(const At& a, T& t) const {
    if (a) {
      a.CheckKeys(KeyNames());
      for (const Key<T>& k : keys) {
        if (!k.required.empty() && !a[k.name]) a[k.name].Fail(k.required);
      }
    }
    if (before) before(a, t);
    std::vector<At> old;
    std::vector<std::string> paths, uses;
    for (const bool deprecated : {true, false}) {  // the deprecated keys first: the others override them
      for (const Key<T>& k : keys) {
        if (k.replaced_by.empty() == deprecated) continue;
        const At x = a[k.name];
        if (x || k.always) k.read(x, t);
        if (x && deprecated) {
          old.push_back(x);
          paths.push_back(x.path);
          uses.push_back(Join(a.path, k.replaced_by));
        }
      }
    }
    if (!old.empty()) {  // one warning for all of them
      old[0].Warn(JoinNames(paths, " and ") + (old.size() == 1 ? " is" : " are") +
                  " deprecated: " + deprecation + "; use " + JoinNames(uses, " and ") + deprecation_hint);
    }
    if (after) after(a, t);
  }
  std::vector<T> ReadList(const At& a, bool or_one = false) const {
    std::vector<T> v;
    if (or_one && a.node.IsMap()) {
      Read(a, v.emplace_back());
    } else {
      a.ExpectList();
      for (size_t i = 0; i < a.size(); ++i) Read(a[i], v.emplace_back());
    }
    return v;
  }

  Json Write(const T& t) const {
    Json j = Json::object();
    for (const Key<T>& k : keys) {
      if (!k.write) continue;
      if (Json v = k.write(t); !v.is_discarded()) j[k.name] = std::move(v);
    }
    return j;
  }
  Json WriteList(const std::vector<T>& v) const {
    Json j = Json::array();
    for (const T& e : v) j.push_back(Write(e));
    return j;
  }

  /// A section for this map at heading `level`, then one for each map nested in it.
  void Document(const std::string& path, const std::string& title, int level, Doc& d) const {
    d.md +=
        std::string(Z(std::min(level, 6)), '#') + " " + (title.empty() ? "`" + path + "`" : title) + "\n\n";
    if (!note.empty()) d.md += note + "\n\n";
    d.Allow(path, KeyNames());
    d.md += "| key | type | unit | default | meaning |\n|---|---|---|---|---|\n";
    const T defaults{};
    for (const Key<T>& k : keys) {
      std::string def = !k.required.empty() ? "required" : k.def.value_or("");
      if (k.required.empty() && !k.def && k.write && !k.always) def = "`" + Pretty(k.write(defaults)) + "`";
      std::string doc = k.doc;
      if (!k.replaced_by.empty()) {
        const std::string by = "`" + Join(path, k.replaced_by) + "`";
        doc += "; **deprecated**: use " + by;
        d.deprecated += "| `" + Join(path, k.name) + "` | " + by + " (" + deprecation + ") |\n";
      }
      d.md += "| `" + Join(path, k.name) + "` | `" + Cell(k.type) + "` | " + k.unit + " | " + Cell(def) +
              " | " + Cell(doc) + " |\n";
    }
    d.md += "\n";
    for (const Key<T>& k : keys) {
      if (k.sub) k.sub(Join(path, k.name), level + 1, d);
    }
  }
};

/// Runs `f`; a std::invalid_argument it throws (a constructor's check) fails at `a`.
template <class F>
void OrFail(const At& a, F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    a.Fail(e.what());
  }
}

/// The table filled by `Fill`, built once.
template <class T>
T TargetOf(void (*)(Table<T>&));
template <auto Fill>
const auto& Of() {
  static const auto table = [] {
    Table<decltype(TargetOf(Fill))> t;
    Fill(t);
    return t;
  }();
  return table;
}
/// A T read by the table filled by `Fill`.
template <auto Fill>
auto ReadSpec(const At& a) {
  decltype(TargetOf(Fill)) spec;
  Of<Fill>().Read(a, spec);
  return spec;
}

// ---- The schema -----------------------------------------------------------------------------------

void FillWeights(Table<CostWeights>& t) {
  t.note = "Weights of the cost (12a)-(13b); diagonal matrices by their diagonals, every entry > 0.";
  t.Field("W_p", kPositiveVec3, AT(W_p), "", "(12a) body positions");
  t.Field("w_q", kPositive, AT(w_q), "", "(12b) body orientations");
  t.Field("W_pdot", kPositiveVec3, AT(W_pdot), "", "(12c) linear velocities");
  t.Field("W_omega", kPositiveVec3, AT(W_omega), "", "(12d) angular velocities");
  t.Field("W_r", kPositiveVec3, AT(W_r), "", "(13a) footholds");
  t.Field("W_f", kPositiveVec3, AT(W_f), "", "(13a), (13b) foot and hand forces");
  t.Field("W_tau", kPositiveVec3, AT(W_tau), "", "(13b) hand torques");
  t.Field("w0", kPositive, AT(w0), "", "payload priority w^0");
  t.Field("wN", kPositive, AT(wN), "", "terminal weight w_N");
  t.Field("squeeze", kNonNegative, AT(w_squeeze), "1/N²",
          "internal squeeze: the part of the hand forces with zero net wrench on the payload (not in the "
          "paper; teams of 2 to 4 robots); 0: off");
}

void FillPenaltySettings(Table<PenaltySettings>& t) {
  t.Field("K", kPositive, AT(K), "cost/unit²", "stiffness of the penalty (15)");
  t.Field("eps", kPositive, AT(eps), "unit", "blend width of the penalty (15)");
}

void FillPenalty(Table<PenaltyFamilies>& t) {
  t.note =
      "The C² penalty (15) per inequality family, in the family's unit (metres, newtons or newton metres). The deprecated "
      "`K` "
      "and `eps` directly under `mpc.penalty` set every family; when both forms appear, they apply first and "
      "the per-family keys override them.";
  const char* what[] = {
      "(8a) leg reach, metres",      "(8b) arm reach, metres", "(9) unilateral contact, newtons",
      "(10) friction cone, newtons", "(11) ditches, metres",   "convex allowed regions, metres",
      "actuator limits (hip-abduction and hand torque; not in the paper), newton metres"};
  std::vector<std::string> families;
  for (int f = 0; f < kNumPenaltyFamilies; ++f) {
    const auto family = static_cast<PenaltyFamily>(f);
    families.emplace_back(ToString(family));
    t.Map(
        ToString(family), Of<FillPenaltySettings>(), [family](auto& p) -> auto& { return p[family]; },
        what[f]);
  }
  for (auto [name, member] : {std::pair{"K", &PenaltySettings::K}, std::pair{"eps", &PenaltySettings::eps}}) {
    t.Custom(name, kPositive.type, "", std::string(name) + " of every family",
             [m = member](const At& a, PenaltyFamilies& p) {  // clang 14 cannot capture a binding
               for (PenaltySettings& s : p.family) s.*m = kPositive.read(a);
             })
        .Deprecated("<family>." + std::string(name));
  }
  t.deprecation = "the old form sets every family alike";
  t.deprecation_hint = " (" + JoinNames(families) + ")";
}

void FillConstraints(Table<ConstraintSwitches>& t) {
  t.note = "Which inequality families the controller enforces.";
  t.Field("leg_reach", kBool, AT(leg_reach), "", "(8a) hip-to-foot reach");
  t.Field("arm_reach", kBool, AT(arm_reach), "", "(8b) shoulder-to-hand reach");
  t.Field("unilateral", kBool, AT(unilateral), "", "(9) feet push, never pull");
  t.Field("friction", kBool, AT(friction), "", "(10) friction pyramid");
  t.Field("ditches", kBool, AT(ditches), "", "(11) no stance foot in a ditch");
  t.Field("regions", kBool, AT(regions), "", "stance feet inside the allowed regions");
  t.Field("actuator", kBool, AT(actuator), "",
          "stance legs' joint torques within the robots' hip/thigh/calf_torque_limit and hand torques within "
          "hand_torque_limit (not in the paper)");
  t.Field("arm_joints", kBool, AT(arm_joints), "",
          "each arm joint's load from the hand wrench, at the preset's nominal arm pose, within its URDF "
          "effort (penalty family actuator; not in the paper)");
}

void FillTolerances(Table<ConstraintTolerances>& t) {
  t.note =
      "The largest violation of each constraint kind that a plan may have and still count as a success, in "
      "the kind's unit; a plan beyond one is reported as `over_tolerance` in mpc.csv, after up to "
      "`max_extra_iterations` further iterations tried to bring it back.";
  const char* what[] = {"(1c) dynamics defect per interval, largest entry (m, rad, m/s, rad/s)",
                        "(6) touchdown height, metres",
                        "(7) stance foot motion, metres",
                        "(8a) leg reach, metres",
                        "(8b) arm reach, metres",
                        "(9) pulling force, newtons",
                        "(10) friction cone, newtons",
                        "(11) ditch, metres",
                        "allowed regions, metres",
                        "actuator limits, newton metres"};
  static_assert(std::size(what) == kNumConstraintKinds);
  for (int k = 0; k < kNumConstraintKinds; ++k) {
    t.Field(ToString(static_cast<ConstraintKind>(k)), kPositive,
            [k](auto& x) -> auto& { return x.value[static_cast<size_t>(k)]; }, "", what[k]);
  }
}

void FillCapturePoint(Table<CapturePointSettings>& t) {
  t.note =
      "Capture-point foothold references (push recovery, not in the paper): every reference foothold of a robot "
      "moves by gain * sqrt(h / g) * e (h its nominal height, e its horizontal velocity error, blended with the "
      "payload's), at most max_shift.";
  t.Field("gain", kNonNegative, AT(gain), "", "k_cp: 1 puts the footholds at the capture point; 0 turns it off");
  t.Field("payload_weight", kUnitClosed, AT(payload_weight), "",
          "share of the payload's velocity error in e (the rest is the robot's own)");
  t.Field("max_shift", kPositive, AT(max_shift), "m", "cap on the shift's length");
  t.Field("use_plan", kBool, AT(use_plan), "",
          "the velocity error of later stages from the warm-started plan (else the measured one at every stage)");
}

void FillSqp(Table<SqpSettings>& t) {
  t.Field("max_iterations", Int<int>(1, kMaxIterations), AT(max_iterations), "", "per MPC step (1: real-time iteration)");
  t.Field("max_iterations_first", Int<int>(1, kMaxIterations), AT(max_iterations_first), "", "for the first (cold) solve");
  t.Field("step_tolerance", kPositive, AT(step_tolerance), "", "converged: max abs(step) below this ...");
  t.Field("constraint_tolerance", kPositive, AT(constraint_tolerance), "", "... and every dynamics defect");
  t.Field("merit_equality_weight", kPositive, AT(merit_equality_weight), "",
          "initial defect weight in the merit");
  t.Field("armijo", kUnitOpen, AT(armijo), "", "sufficient-decrease constant of the line search");
  t.Field("backtrack", kUnitOpen, AT(backtrack), "", "step shrink factor of the line search");
  t.Field("max_backtracks", Int<int>(0, 100), AT(max_backtracks), "", "line-search steps before giving up");
  t.Field("qp_backend", OneOf({"riccati", "sparse_kkt"}, "back-end"), AT(qp_backend), "", "the QP solver");
  t.Field("rti_line_search", kBool, AT(rti_line_search), "", "line search after the first solve too");
  t.Field("first_line_search", kBool, AT(first_line_search), "",
          "line search in the first (cold) solve; false with max_iterations_first: 1 bounds it to one full step");
  t.Field("max_extra_iterations", Int<int>(0, kMaxIterations), AT(max_extra_iterations), "",
          "further iterations, with the line search, while the plan is over a tolerance (0: none)");
  t.Field("active_set_refinements", Int<int>(0, kMaxIterations), AT(active_set_refinements), "",
          "QP re-solves per iteration with the active set the step predicts (0: none)");
  t.Field("refine_trigger", kNonNegative, AT(refine_trigger), "",
          "re-solve when the step drives an inactive penalty above this fraction of its kind's tolerance");
  t.Field("proximal_retries", Int<int>(0, 16), AT(proximal_retries), "",
          "QP re-solves with a proximal term rho |du|^2 after a failed line search, rho growing 100x each (0: none)");
  t.Field("proximal_weight", kPositive, AT(proximal_weight), "cost/unit^2", "rho of the first proximal re-solve");
  t.Map("tolerance", Of<FillTolerances>(), AT(tolerance), "largest violation per constraint kind of a successful plan");
}

void FillSolveTime(Table<SimulationConfig::SolveTimeModel>& t) {
  t.Field("source", OneOf({"model", "wall_clock"}, "source"), AT(source), "",
          "model: fixed_ms + per_iteration_ms * iterations (reproducible); wall_clock: measured (not reproducible)");
  t.Field("fixed_ms", kNonNegative, AT(fixed_ms), "ms", "modelled solve time per MPC step");
  t.Field("per_iteration_ms", kNonNegative, AT(per_iteration_ms), "ms", "modelled solve time per SQP iteration");
  t.Field("first_solve", OneOf({"delayed", "before_start"}, "first_solve"), AT(first_solve), "",
          "delayed: the first (cold) solve waits like every other, the robots standing meanwhile; before_start: "
          "it is done before t = 0 (a controller ready before the robots start)");
  t.Field("compensate", kBool, AT(compensate), "",
          "plan from the state predicted one expected solve time (the last step's delay) ahead, rolled forward "
          "with the plan in force; the plan starts there");
}

void FillPayloadEstimation(Table<PayloadEstimatorSettings>& t) {
  t.note =
      "Online estimation of the payload's mass and CoM offset (not in the paper; README \"Payload estimation\"): "
      "exponentially weighted least squares on m (a - g) = F (the hands' forces) and on the torque balance about "
      "the CoM, from the hand wrenches (srbd: applied; mujoco: measured at the welds) and the payload frame's "
      "measured motion; every MPC step hands the estimate to the controller (Mpc::SetPayload: mass, inertia "
      "scaled with it, handles relative to the CoM). Off by default.";
  t.Field("enabled", kBool, AT(enabled), "", "estimate the payload and feed the estimate to the controller");
  t.Field("time_constant", kPositive, AT(time_constant), "s",
          "forgetting: a sample's weight decays as exp(-age / time_constant); longer is steadier under pushes");
  t.Field("filter_time_constant", kNonNegative, AT(filter_time_constant), "s",
          "low-pass on velocities and wrenches before the accelerations are differenced (0: none)");
  t.Field("mass_min", kPositive, AT(mass_min), "", "lower bound of the mass estimate, fraction of payload.mass (<= 1)");
  t.Field("mass_max", kPositive, AT(mass_max), "", "upper bound of the mass estimate, fraction of payload.mass (>= 1)");
  t.Field("max_com_offset", kNonNegative, AT(max_com_offset), "m", "bound on the estimated CoM offset's length");
  t.Field("prior_weight", kPositive, AT(prior_weight), "",
          "weight of the prior (payload.mass, zero offset) relative to the data's; keeps unobserved axes at the prior");
  t.Field("still_angular_acceleration", kPositive, AT(still_angular_acceleration), "rad/s²",
          "the CoM offset's torque samples count half at this angular acceleration (it is learned while still)");
  t.after = [](const At& a, PayloadEstimatorSettings& s) {
    if (auto e = s.Validate(); !e.empty()) a.Fail(e);
  };
}

void FillDisturbanceObserver(Table<DisturbanceObserverSettings>& t) {
  t.note =
      "Estimation of the external force on each body's CoM (push recovery, not in the paper; README \"Disturbance "
      "observer\"): the force the model's (2a), (3a) leave unexplained by the commanded inputs and the measured "
      "contacts, from each body's measured velocity, low-passed; every MPC step hands the estimate to the controller "
      "(Mpc::SetExternalForces), which holds it constant over the horizon. Off by default.";
  t.Field("enabled", kBool, AT(enabled), "", "estimate the external forces and feed them to the controller");
  t.Field("time_constant", kPositive, AT(time_constant), "s", "low-pass on the unexplained force");
  t.Field("max_force", kNonNegative, AT(max_force), "", "bound on each estimate, fraction of the body's weight");
  t.Field("payload", kBool, AT(payload), "", "estimate the payload's too (it then also absorbs a payload mass error)");
  t.after = [](const At& a, DisturbanceObserverSettings& s) {
    if (auto e = s.Validate(); !e.empty()) a.Fail(e);
  };
}

void FillMpc(Table<SimulationConfig>& t) {
  t.Field("rate", kPositive, AT(mpc_rate), "Hz", "MPC updates per second, at most plant_rate");
  t.Field("horizon", Int<int>(1, kMaxHorizon), AT(mpc.ocp.horizon), "", "shooting intervals N");
  t.Field("dt", kPositive, AT(mpc.ocp.dt), "s", "shooting interval");
  t.Field("threads", Int<int>(1, 64), AT(mpc.ocp.threads), "",
          "threads that evaluate the stages' derivatives in parallel (the caller included; results do not depend on it)");
  t.Field("mu", kPositive, AT(mpc.ocp.mu), "", "friction coefficient of (10)");
  t.Field("friction_model", kFrictionModel, AT(mpc.ocp.friction_model), "",
          "(10) as the paper's 4-face pyramid (corners up to 41 % outside the plant's cone) or 8 faces inside the cone");
  t.Field("ditch_margin", kNonNegative, AT(mpc.ocp.ditch_margin), "m",
          "(11) keeps stance feet this much beyond each ditch's edge (a real foot's landing error and rolling)");
  t.Field("reference_leash", kNumber, AT(mpc.ocp.reference_leash), "m",
          "how far the payload reference may run ahead of the payload; <= 0: no cap");
  t.Field("delay_by_solve_time", kBool, AT(delay_by_solve_time), "",
          "apply each plan only once its solve time (see solve_time) has elapsed in simulated time");
  t.Map("solve_time", Of<FillSolveTime>(), AT(solve_time), "the solve time of delay mode");
  t.Field("reinit_position", kPositive, AT(mpc.reinit_position), "m",
          "a measured body farther than this from the plan's prediction re-initializes the warm start");
  t.Field("reinit_angle", kPositive, AT(mpc.reinit_angle), "rad", "the same for orientations");
  t.Field("warm_start_tail", kBool, AT(mpc.warm_start_tail), "",
          "stages a warm-start shift fills get their foot forces spread over the feet in stance there; false: held as is");
  t.Map("weights", Of<FillWeights>(), AT(mpc.ocp.weights), "cost weights");
  t.Map("penalty", Of<FillPenalty>(), AT(mpc.ocp.penalty), "penalty (15) per inequality family");
  t.Map("constraints", Of<FillConstraints>(), AT(mpc.ocp.constraints), "which inequalities are enforced");
  t.Map("capture_point", Of<FillCapturePoint>(), AT(mpc.ocp.capture_point), "capture-point foothold references");
  t.Map("sqp", Of<FillSqp>(), AT(mpc.sqp), "the SQP solver");
  t.Map("payload_estimation", Of<FillPayloadEstimation>(), AT(payload_estimation),
        "online payload mass and CoM estimation");
  t.Map("disturbance_observer", Of<FillDisturbanceObserver>(), AT(disturbance_observer),
        "online estimation of external forces (pushes)");
  t.after = [](const At& a, SimulationConfig& c) {
    if (auto e = c.mpc.Validate(); !e.empty()) a.Fail(e);
    if (c.mpc_rate > c.plant.rate) a["rate"].Fail("must not exceed plant_rate");
  };
}

void FillFullBody(Table<FullBodySettings>& t) {
  t.note = "The full-body plant (`plant.model: mujoco`): its MuJoCo model and each robot's whole-body controller.";
  t.Field("leg_armature", kNonNegative, AT(leg_armature), "kg m²", "reflected rotor inertia of each leg joint");
  t.Field("arm_armature", kNonNegative, AT(arm_armature), "kg m²", "the same for each arm joint");
  t.Field("joint_damping", kNonNegative, AT(joint_damping), "N m s/rad", "viscous damping of every joint");
  t.Field("hfield_spacing", kPositive, AT(hfield_spacing), "m", "height-field grid spacing (ramps, height fields, ditches)");
  t.Field("ditch_depth", kNonNegative, AT(ditch_depth), "m", "how deep ditches are cut into the ground");
  t.Field("weld_timeconst", kPositive, AT(weld_timeconst), "s", "time constant of the grasp weld");
  t.Field("noslip_iterations", Int<int>(0, 100), AT(noslip_iterations), "",
          "MuJoCo's no-slip solver iterations; 0: off (soft contacts then creep under steady sideways load)");
  t.Field("swing_kp", kNonNegative, AT(swing_kp), "N/m", "swing foot stiffness");
  t.Field("swing_kd", kNonNegative, AT(swing_kd), "N s/m", "swing foot damping");
  t.Field("stance_kd", kNonNegative, AT(stance_kd), "N s/m", "stance foot damping against slip");
  t.Field("arm_kp", kNonNegative, AT(arm_kp), "N m/rad", "arm joint stiffness towards the grasp posture");
  t.Field("arm_kd", kNonNegative, AT(arm_kd), "N m s/rad", "arm joint damping");
  t.Field("early_contact_progress", kFraction, AT(early_contact_progress), "",
          "a swing foot touching after this fraction of its swing lands early");
  t.Field("late_descent_speed", kNonNegative, AT(late_descent_speed), "m/s",
          "a foot still in the air at its touchdown keeps descending at this speed");
  t.after = [](const At& a, FullBodySettings& s) {
    if (auto e = s.Validate(); !e.empty()) a.Fail(e);
  };
}

void FillPlant(Table<SimulationConfig>& t) {
  t.note =
      "The simulated plant. `plant: srbd` or `plant: mujoco` is short for `plant: {model: ...}`.";
  t.before = [](const At&, SimulationConfig& c) {
    c.plant.mu = c.mpc.ocp.mu;
  };  // the same ground, unless given
  t.Field("model", OneOf({"srbd", "mujoco"}, "plant"), AT(plant_model), "",
          "srbd: the single-rigid-body model (fast, the controller's own equations); mujoco: the articulated "
          "robots from their presets' URDFs in MuJoCo, each with a whole-body controller");
  t.Field("mu", kNonNegative, AT(plant.mu), "", "friction: of the cone forces are projected on (srbd), of the feet (mujoco)")
      .Default("`mpc.mu`");
  t.Field("swing_clearance", kNonNegative, AT(plant.swing_clearance), "m", "apex of the swing foot's spline");
  t.Map("full_body", Of<FillFullBody>(), AT(full_body), "the full-body plant");
}

void FillFailures(Table<FailureThresholds>& t) {
  t.note = "When a run fails: the checks and their thresholds.";
  t.Field("grip_margin", kNonNegative, AT(grip_margin), "m",
          "allowed shoulder-to-handle excess over arm_reach");
  t.Field("leg_margin", kNonNegative, AT(leg_margin), "m", "allowed stance-leg excess over leg_reach");
  t.Field("fall_height_fraction", kFraction, AT(fall_height_fraction), "",
          "fallen below this fraction of nominal_height above the terrain");
  t.Field("grasp_tolerance", kPositive, AT(grasp_tolerance), "m",
          "plant mujoco: a grasp whose weld is violated by more than this is torn (check grasp_torn)");
  t.Field("budget_window", kPositive, AT(budget_window), "s",
          "window of the plant's cut budgets: friction_cutoff and swing_force_dropped bound the impulse cut over "
          "any window of this length");
  t.Field("friction_cutoff_budget", kNonNegative, AT(friction_cutoff_budget), "",
          "check friction_cutoff: the impulse the srbd plant's friction-cone projection removes from planned stance "
          "forces over any budget_window, at most this fraction of the team's weight (payload included) times "
          "budget_window");
  t.Field("swing_force_budget", kNonNegative, AT(swing_force_budget), "",
          "check swing_force_dropped: the planned force on feet the plant has in swing (not applied) over any "
          "budget_window, at most this fraction of the team's weight times budget_window");
  t.Field("max_tilt_deg",
          Codec<double>{kTilt.type, [](const At& a) { return kTilt.read(a) * kPi / 180.0; },
                        [](const double& rad) { return Json(rad * 180.0 / kPi); }},
          AT(max_tilt), "deg", "fallen beyond this trunk tilt");
  std::vector<std::string> names;
  for (int k = 0; k < kNumFailureChecks; ++k) names.emplace_back(ToString(static_cast<FailureCheck>(k)));
  using Flags = std::array<bool, kNumFailureChecks>;
  auto read = [check = OneOf(names, "check")](const At& a) {
    a.ExpectList();
    Flags v{};
    for (size_t i = 0; i < a.size(); ++i) {
      v[Z(static_cast<int>(*FailureCheckFromString(check.read(a[i]))))] = true;
    }
    return v;
  };
  auto write = [names](const Flags& v) {
    Json j = Json::array();
    for (size_t k = 0; k < v.size(); ++k) {
      if (v[k]) j.push_back(names[k]);
    }
    return j;
  };
  const Codec<Flags> fatal{"list of " + JoinNames(names, " | "), read, write};
  t.Field("fatal", fatal, AT(fatal), "", "the checks that end the run (the others are only counted)");
}

void FillPayload(Table<SimulationConfig>& t) {
  t.Field("mass", kPositive, AT(team.payload.mass), "kg", "m^0, as the controller knows it");
  t.Field("inertia", kInertia, AT(team.payload.inertia), "kg m²", "I^0, body frame");
  t.Field("size", kPositiveVec3, AT(team.payload.size), "m", "box extent, for drawing and reference only");
  const Codec<Vec3> xy_or_xyz{"[x, y] | [x, y, z]",
                              [](const At& a) {
                                if (!a.node.IsSequence() || a.size() != 2) return kVec3.read(a);
                                const Vec2 xy = kVec2.read(a);
                                return Vec3(xy.x(), xy.y(), std::numeric_limits<double>::quiet_NaN());
                              },
                              kVec3.write};
  t.Field("initial_position", xy_or_xyz, AT(payload_initial_position), "m",
          "world; without z, the height at which the controller's reference rests it on the hands")
      .Default("`" + Pretty(ToJson<2>(SimulationConfig{}.payload_initial_position.head<2>())) + "`");
  t.Field("initial_yaw", kNumber, AT(payload_initial_yaw), "rad", "initial heading");
}

struct GaitEntry {
  double at = 0.0;
  Gait gait;
};

Gait ParseGaitName(const At& a) {
  const auto g = Gait::FromName(kString.read(a));
  if (!g) {
    a.Fail("unknown gait " + Quote(a.node.Scalar()) + " (known: " + JoinNames(Gait::BuiltinNames()) + ")");
  }
  return *g;
}
const Codec<Gait>& GaitByName() {
  static const Codec<Gait> codec{JoinNames(Gait::BuiltinNames(), " | "), ParseGaitName,
                                 [](const Gait& g) { return Json(g.name); }};
  return codec;
}

void FillGait(Table<GaitEntry>& t) {
  t.note =
      "A robot's gait: a name, one map, or a list of maps switching gait at their start times. The map forms "
      "can override the named gait's period, duty and phase offsets.";
  const auto offsets =
      Each<kNumFeet>(Limit(kNumber, "", "must be in [0, 1)", [](double v) { return v >= 0.0 && v < 1.0; }),
                     "[LF, RF, LH, RH], each in [0, 1)", "expected a list of 4 numbers, got ");
  t.Field("at", kNonNegative, AT(at), "s", "start time: 0 for the first gait, increasing after it");
  t.Field("gait", GaitByName(), AT(gait), "", "the gait's name").Required("needs the gait's name");
  t.Field("period", kPositive, AT(gait.period), "s", "gait cycle").Default("the named gait's");
  t.Field("duty", kDuty, AT(gait.duty_factor), "", "stance fraction of each leg").Default("the named gait's");
  t.Field("phase_offset", offsets, AT(gait.phase_offset), "cycles", "per leg").Default("the named gait's");
  t.after = [](const At& a, GaitEntry& e) {
    if (auto err = e.gait.Validate(); !err.empty()) a.Fail(err);
  };
}

// A name, one map, or a list of maps.
std::vector<GaitEntry> ReadGaits(const At& a) {
  auto one = [](const At& g) {
    return g.node.IsScalar() ? GaitEntry{0.0, GaitByName().read(g)} : ReadSpec<FillGait>(g);
  };
  if (!a.node.IsSequence()) {
    if (a.node.IsMap() && a["at"] && kNonNegative.read(a["at"]) != 0.0) {
      a["at"].Fail("a single gait starts at 0; give a list of gaits to change gait later");
    }
    return {one(a)};
  }
  if (a.size() == 0) a.Fail("needs at least one gait");
  std::vector<GaitEntry> v;
  for (size_t i = 0; i < a.size(); ++i) {
    if (i > 0 && !(a[i].node.IsMap() && a[i]["at"])) {
      a[i]["at"].Fail("every gait after the first needs its start time `at`");
    }
    v.push_back(one(a[i]));
    if (i == 0 && v[0].at != 0.0) a[i]["at"].Fail("the first gait must start at 0");
    if (i > 0 && !(v[i].at > v[i - 1].at)) a[i]["at"].Fail("gait changes must be in increasing time order");
  }
  return v;
}

struct RobotEntry {
  std::string preset;
  UrdfRobotSpec urdf;  ///< urdf.urdf empty: not from a URDF; else resolved (absolute path, legs found)
  RobotDescription robot;
  HandAttachment handle;
  std::vector<GaitEntry> gaits;
  double phase_shift = 0.0;
  GaitSchedule schedule;  ///< from gaits and phase_shift
};

void FillRobot(Table<RobotEntry>& t) {
  t.note =
      "A robot starts from its preset (data/presets), or from its own quadruped URDF (`urdf`), else from the "
      "defaults below; every other key given overrides the value. Body-frame vectors are relative to the "
      "robot's CoM.\n\n"
      "`urdf` (a path relative to the scenario file) derives the robot as the presets are derived from theirs: "
      "every link's mass lumped at the nominal `stance` with the arm, CoM, composite inertia about it "
      "(parallel-axis theorem), hips, hip offset, thigh and calf lengths, leg_reach = leg_reach_margin "
      "(thigh + calf), nominal height over the feet, the leg joints' efforts as torque limits, body_size from the "
      "trunk's collision box. The legs are found by name unless `legs` names them: a movable joint whose name, "
      "split at every character that is not a letter or digit, has one leg token (LF: FL or LF; RF: FR or RF; "
      "LH: RL, HL or LH; RH: RR, HR or RH) and one part token (hip or haa; thigh or hfe; calf, knee or kfe), "
      "case-insensitive; the foot is the link below the calf joint, through fixed joints only, whose name has "
      "a `foot` or `toe` token (else the only leaf link there), and its origin is the contact point. Each leg "
      "must be the Unitree-like 3-joint leg of the closed-form model (model/leg_kinematics.hpp): at zero angles, "
      "in the trunk frame, abduction about +x, hip flexion and knee about +y, the thigh joint beside the hip "
      "joint along y (outwards), knee and foot straight below it, the same lengths on all legs (1 mm); "
      "otherwise the loader says which leg and joint differ. `arm`: `z1` (the shipped Z1 at the presets' "
      "nominal pose, on `arm_mount`) or `none` (no arm mass; shoulder, hand_offset and arm_reach keep the "
      "defaults below unless given). Plant mujoco refuses a robot given by `urdf` (an error at its key): "
      "run it on plant srbd. config.json holds the derived numbers and the names used.";
  t.Custom(
       "preset", JoinNames(RobotPresetNames(), " | "), "", "the robot to start from",
       [](const At& a, RobotEntry& e) {
         e.preset = OneOf(RobotPresetNames(), "preset").read(a);
         std::string error;
         const auto preset = LoadRobotPreset(e.preset, &error);
         if (!preset) a.Fail("cannot load preset " + Quote(e.preset) + ": " + error);
         e.robot = *preset;
       },
       [](const RobotEntry& e) { return e.preset.empty() ? Json(Json::value_t::discarded) : Json(e.preset); })
      .Default("none");
  // A robot from its own URDF (read in `before`, so that the keys after it override what it derives).
  const auto if_urdf = [](auto write) {
    return [write](const RobotEntry& e) { return e.urdf.urdf.empty() ? Json(Json::value_t::discarded) : write(e.urdf); };
  };
  const auto nothing = [](const At&, RobotEntry&) {};
  t.Custom("urdf", "path", "", "a quadruped URDF to derive the robot from instead of a preset (see above)", nothing,
           if_urdf([](const UrdfRobotSpec& u) { return Json(u.urdf); }))
      .Default("none");
  t.Custom("legs", "map LF/RF/LH/RH -> {hip_joint, thigh_joint, calf_joint, foot_link}", "",
           "with urdf: the URDF's leg joints and foot links; names not given are found by the convention above",
           nothing, if_urdf([](const UrdfRobotSpec& u) {
             Json j = Json::object();
             for (size_t f = 0; f < u.legs.size(); ++f) {
               const UrdfLegNames& l = u.legs[f];
               j[kFootNames[f]] = Json{{"hip_joint", l.hip_joint}, {"thigh_joint", l.thigh_joint},
                                       {"calf_joint", l.calf_joint}, {"foot_link", l.foot_link}};
             }
             return j;
           }))
      .Default("by convention");
  t.Custom("stance", "{hip, thigh, calf}", "rad",
           "with urdf: nominal leg angles (hip mirrored on the right legs), at which the robot is lumped", nothing,
           if_urdf([](const UrdfRobotSpec& u) {
             if (!u.stance) return Json(Json::value_t::discarded);
             return Json{{"hip", u.stance->x()}, {"thigh", u.stance->y()}, {"calf", u.stance->z()}};
           }))
      .Default("feet under the thigh joints at 0.8 of the stretched leg");
  t.Custom("leg_reach_margin", "number in (0, 1]", "", "with urdf: leg_reach = margin (thigh + calf length)",
           nothing, if_urdf([](const UrdfRobotSpec& u) { return Json(u.leg_reach_margin); }))
      .Default("`0.9`");
  t.Custom("arm", "z1 | none", "", "with urdf: the shipped Z1 at the presets' nominal pose, or no arm", nothing,
           if_urdf([](const UrdfRobotSpec& u) { return Json(u.arm); }))
      .Default("`z1`");
  t.Custom("arm_mount", "[x, y, z]", "m", "with urdf and arm z1: the Z1's base (link00) in the URDF's trunk frame",
           nothing, if_urdf([](const UrdfRobotSpec& u) {
             return u.arm_mount ? Json::array({u.arm_mount->x(), u.arm_mount->y(), u.arm_mount->z()})
                                : Json(Json::value_t::discarded);
           }))
      .Default("on top of the trunk's collision box, at its centre");
  t.before = [](const At& a, RobotEntry& e) {
    if (!a) return;
    if (!a["urdf"]) {
      for (const char* k : {"legs", "stance", "leg_reach_margin", "arm", "arm_mount"}) {
        if (a[k]) a[k].Fail("belongs to a robot given by `urdf`");
      }
      return;
    }
    if (a["preset"]) a["urdf"].Fail("give either preset or urdf, not both");
    UrdfRobotSpec& spec = e.urdf;
    const std::string path = kString.read(a["urdf"]);
    if (path.empty()) a["urdf"].Fail("must name a URDF file");
    // Relative to the scenario file's directory (the working directory for text without a file).
    std::error_code ec;
    const fs::path dir = fs::is_regular_file(a.in->file, ec) ? fs::path(a.in->file).parent_path() : fs::path();
    spec.urdf = fs::path(path).is_absolute() ? path : (dir / path).lexically_normal().string();
    if (const At legs = a["legs"]) {
      legs.CheckKeys({"LF", "RF", "LH", "RH"});
      for (size_t f = 0; f < spec.legs.size(); ++f) {
        const At leg = legs[kFootNames[f]];
        if (!leg) continue;
        leg.CheckKeys({"hip_joint", "thigh_joint", "calf_joint", "foot_link"});
        UrdfLegNames& n = spec.legs[f];
        for (auto [key, name] : {std::pair{"hip_joint", &n.hip_joint}, std::pair{"thigh_joint", &n.thigh_joint},
                                 std::pair{"calf_joint", &n.calf_joint}, std::pair{"foot_link", &n.foot_link}}) {
          if (leg[key]) *name = kString.read(leg[key]);
          if (leg[key] && name->empty()) leg[key].Fail("must not be empty");
        }
      }
    }
    if (const At st = a["stance"]) {
      st.CheckKeys({"hip", "thigh", "calf"});
      Vec3 q;
      for (int i = 0; i < 3; ++i) {
        const At v = st[i == 0 ? "hip" : i == 1 ? "thigh" : "calf"];
        if (!v) v.Fail("is missing");
        q(i) = kNumber.read(v);
      }
      spec.stance = q;
    }
    if (a["leg_reach_margin"]) {
      spec.leg_reach_margin = kDuty.read(a["leg_reach_margin"]);
    }
    if (a["arm"]) spec.arm = OneOf({"z1", "none"}, "arm").read(a["arm"]);
    if (a["arm_mount"]) spec.arm_mount = kVec3.read(a["arm_mount"]);
    std::string error, key;
    const auto details = LoadRobotFromUrdf(spec, &error, &key);
    if (!details) {
      At at = a;
      for (size_t from = 0; from <= key.size();) {  // "legs.LF.foot_link" -> a["legs"]["LF"]["foot_link"]
        const size_t dot = std::min(key.find('.', from), key.size());
        at = at[key.substr(from, dot - from)];
        from = dot + 1;
      }
      at.Fail(error);
    }
    e.robot = details->robot;
    spec.urdf = details->urdf;
    spec.legs = details->legs;
    spec.stance = Vec3(details->stance_hip, details->stance_thigh, details->stance_calf);
  };
  t.Field("name", kString, AT(robot.name), "", "in messages and the run's files").Default("`robot<i>`");
  t.Field("handle", kVec3, AT(handle.p_B0), "m", "where the hand holds the payload, payload frame")
      .Required("every robot needs its handle: [x, y, z] in the payload frame");
  auto read_quaternion = [](const At& a) {
    const auto v = ParseNumbers(a, 4);
    const Quat q(v[0], v[1], v[2], v[3]);
    if (std::abs(q.norm() - 1.0) > 1e-6) a.Fail("must be a unit quaternion [w, x, y, z]");
    return q;
  };
  auto write_quaternion = [](const Quat& q) { return Json::array({q.w(), q.x(), q.y(), q.z()}); };
  t.Field("handle_orientation", Codec<Quat>{"[w, x, y, z], unit norm", read_quaternion, write_quaternion},
          AT(handle.q_B0), "", "the hand's orientation in the payload frame");
  t.Field("mass", kPositive, AT(robot.mass), "kg", "m^i");
  t.Field("inertia", kInertia, AT(robot.inertia), "kg m²", "I^i, body frame, about the CoM");
  const auto hips = Each<kNumFeet>(kVec3, "[[x, y, z] x 4] (LF, RF, LH, RH)",
                                   "expected 4 hips (LF, RF, LH, RH) of [x, y, z], got ");
  t.Field("hips", hips, AT(robot.hip_B), "m", "body frame");
  t.Field("leg_reach", kPositive, AT(robot.leg_reach), "m", "hip-to-foot limit l_f of (8a)");
  t.Field("shoulder", kVec3, AT(robot.shoulder_B), "m", "arm base, body frame");
  t.Field("arm_reach", kPositive, AT(robot.arm_reach), "m", "shoulder-to-hand limit l_h of (8b)");
  t.Field("hand_offset", kVec3, AT(robot.hand_offset_B), "m", "default hand position, body frame");
  t.Field("nominal_height", kPositive, AT(robot.nominal_height), "m", "CoM height at nominal stance");
  // A limit or none (null, written for infinity: JSON has no infinity).
  const Codec<double> kLimitOrNone{"number > 0 | null",
                                   [](const At& a) {
                                     if (a.node.IsNull()) return std::numeric_limits<double>::infinity();
                                     return kPositive.read(a);
                                   },
                                   [](const double& v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }};
  t.Field("hip_torque_limit", kLimitOrNone, AT(robot.leg_torque_limit(0)), "N m",
          "hip-abduction joint torque limit (mpc.constraints.actuator); null: none")
      .Default("the preset URDF's effort, else none");
  t.Field("thigh_torque_limit", kLimitOrNone, AT(robot.leg_torque_limit(1)), "N m",
          "hip-flexion (thigh) joint torque limit (mpc.constraints.actuator); null: none")
      .Default("the preset URDF's effort, else none");
  t.Field("calf_torque_limit", kLimitOrNone, AT(robot.leg_torque_limit(2)), "N m",
          "knee (calf) joint torque limit (mpc.constraints.actuator); null: none")
      .Default("the preset URDF's effort, else none");
  t.Field("hand_torque_limit", kLimitOrNone, AT(robot.hand_torque_limit), "N m",
          "limit on each axis of the hand torque (mpc.constraints.actuator); null: none")
      .Default("the arm URDF's smallest joint effort, else none");
  t.Field("hip_offset", kNonNegative, AT(robot.hip_offset), "m",
          "lateral hip-to-thigh (drawing, joint torques)");
  t.Field("thigh_length", kPositive, AT(robot.thigh_length), "m", "drawing, joint torques");
  t.Field("calf_length", kPositive, AT(robot.calf_length), "m", "drawing, joint torques");
  t.Field("body_size", kPositiveVec3, AT(robot.body_size), "m", "trunk box (drawing only)");
  t.Custom(
       "gait", "name | map | list of maps", "", "see below",
       [](const At& a, RobotEntry& e) { e.gaits = ReadGaits(a); },
       [](const RobotEntry& e) { return Of<FillGait>().WriteList(e.gaits); })
      .Default("`" + Gait::Stand().name + "`")
      .Sub([](const std::string& p, int level, Doc& d) {
        Of<FillGait>().Document(p + "[]", "", level, d);
        d.Allow(p, Of<FillGait>().KeyNames());  // one map instead of the list
      });
  t.Field("phase_shift", kNumber, AT(phase_shift), "cycles", "added to every gait's phase");
  t.after = [](const At& a, RobotEntry& e) {
    const RobotDescription& r = e.robot;
    if (const double reach = (r.hand_offset_B - r.shoulder_B).norm(); reach > r.arm_reach) {
      std::ostringstream os;
      os << "puts the hand " << reach << " m from the shoulder, beyond arm_reach " << r.arm_reach << " m";
      a["hand_offset"].Fail(os.str());
    }
    OrFail(a["gait"], [&] {
      e.schedule = GaitSchedule(e.gaits.empty() ? Gait::Stand() : e.gaits[0].gait, e.phase_shift);
      for (size_t i = 1; i < e.gaits.size(); ++i) e.schedule.ChangeGait(e.gaits[i].at, e.gaits[i].gait);
    });
  };
}

void ReadRobots(const At& a, Scenario& s) {
  a.ExpectList();
  if (a.size() == 0) a.Fail("a scenario needs at least one robot");
  if (a.size() > Z(kMaxRobots)) {
    a.Fail("at most " + std::to_string(kMaxRobots) + " robots, got " + std::to_string(a.size()));
  }
  SimulationConfig& c = s.config;
  for (size_t i = 0; i < a.size(); ++i) {
    RobotEntry e = ReadSpec<FillRobot>(a[i]);
    if (e.preset.empty() && e.urdf.urdf.empty() && !a[i]["name"]) e.robot.name = "robot" + std::to_string(i + 1);
    c.team.robots.push_back(std::move(e.robot));
    c.team.payload.handles.push_back(e.handle);
    c.gaits.push_back(std::move(e.schedule));
    s.presets.push_back(e.preset);
    c.presets.push_back(e.preset);
    s.urdf_robots.push_back(std::move(e.urdf));
  }
  if (auto e = ValidateTeam(c.team); !e.empty()) a.Fail(e);
}

Json WriteRobots(const Scenario& s) {
  std::vector<RobotEntry> robots(s.config.team.robots.size());
  for (size_t i = 0; i < robots.size(); ++i) {
    RobotEntry& e = robots[i];
    e.preset = i < s.presets.size() ? s.presets[i] : "";
    if (i < s.urdf_robots.size()) e.urdf = s.urdf_robots[i];
    e.robot = s.config.team.robots[i];
    e.handle = s.config.team.payload.handles[i];
    for (const GaitSegment& g : s.config.gaits[i].segments()) e.gaits.push_back({g.start_time, g.gait});
    e.phase_shift = s.config.gaits[i].phase_shift();
  }
  return Of<FillRobot>().WriteList(robots);
}

struct FlatSpec {
  double height = 0.0;
};
struct RampSpec {
  double H = 1.6, kappa = 0.8, x_g = 0.0, base = 0.0;  // Table I
};
struct HeightFieldSpec {
  Vec2 origin = Vec2::Zero();
  double spacing = 0.0;
  long nx = 0, ny = 0;
  std::vector<double> heights;
};

// A terrain kind's table starts with its `kind` (read by ReadTerrain).
template <class T>
void TerrainKind(Table<T>& t, const char* kind, const char* note) {
  t.note = note;
  t.Custom(
       "kind", kind, "", "", [](const At&, T&) {}, [kind](const T&) { return Json(kind); })
      .Default(Terrain{}.height->Kind() == kind ? "`" + std::string(kind) + "`" : "");
}

void FillFlat(Table<FlatSpec>& t) {
  TerrainKind(t, "flat", "Level ground.");
  t.Field("height", kNumber, AT(height), "m", "ground height");
}

void FillRamp(Table<RampSpec>& t) {
  TerrainKind(t, "ramp", "The logistic ramp (17): base + H / (1 + exp(-kappa (x - x_g))).");
  t.Field("H", kPositive, AT(H), "m", "height of the top plateau above the base");
  t.Field("kappa", kNumber, AT(kappa), "1/m", "steepness");
  t.Field("x_g", kNumber, AT(x_g), "m", "centre").Required("a ramp needs its centre x_g");
  t.Field("base", kNumber, AT(base), "m", "height before the ramp");
}

void FillHeightField(Table<HeightFieldSpec>& t) {
  TerrainKind(t, "heightfield", "Heights sampled on a regular grid, interpolated between the samples.");
  const std::string needs = "a height field needs origin, spacing, nx, ny and heights";
  t.Field("origin", kVec2, AT(origin), "m", "position of the first sample").Required(needs);
  t.Field("spacing", kPositive, AT(spacing), "m", "between samples").Required(needs);
  t.Field("nx", Int<long>(2, kMaxGridSide), AT(nx), "", "samples along x").Required(needs);
  t.Field("ny", Int<long>(2, kMaxGridSide), AT(ny), "", "samples along y").Required(needs);
  t.Custom(
       "heights", "[nx * ny] | [[nx] x ny]", "m", "row by row, x fastest",
       [](const At& a, HeightFieldSpec& f) {
         a.ExpectList();
         if (f.nx * f.ny > kMaxGridCells) {
           a.Fail("nx x ny must be at most " + std::to_string(kMaxGridCells) + " samples, got " +
                  std::to_string(f.nx * f.ny));
         }
         if (a.size() == 0 || !a.node[0].IsSequence()) {
           f.heights = ParseNumbers(a, Z(f.nx * f.ny));
           return;
         }
         if (static_cast<long>(a.size()) != f.ny) a.Fail("needs ny = " + std::to_string(f.ny) + " rows");
         for (size_t r = 0; r < a.size(); ++r) {
           const auto row = ParseNumbers(a[r], Z(f.nx));
           f.heights.insert(f.heights.end(), row.begin(), row.end());
         }
       },
       [](const HeightFieldSpec& f) { return Json(f.heights); })
      .Required(needs);
}

std::shared_ptr<const HeightMap> ReadTerrain(const At& a) {
  a.ExpectMap();
  const std::string kind = a["kind"] ? kString.read(a["kind"]) : Terrain{}.height->Kind();
  try {
    if (kind == "flat") return std::make_shared<FlatTerrain>(ReadSpec<FillFlat>(a).height);
    if (kind == "ramp") {
      const RampSpec s = ReadSpec<FillRamp>(a);
      return std::make_shared<RampTerrain>(s.H, s.kappa, s.x_g, s.base);
    }
    if (kind == "heightfield") {
      HeightFieldSpec s = ReadSpec<FillHeightField>(a);
      return std::make_shared<HeightFieldTerrain>(s.origin, s.spacing, static_cast<int>(s.nx),
                                                  static_cast<int>(s.ny), std::move(s.heights));
    }
  } catch (const std::invalid_argument& e) {
    a.Fail(e.what());
  }
  a["kind"].Fail("unknown terrain " + Quote(kind) + " (known: flat, ramp, heightfield)");
}

Json WriteTerrain(const HeightMap& h) {
  if (const auto* f = dynamic_cast<const FlatTerrain*>(&h)) return Of<FillFlat>().Write({f->height()});
  if (const auto* r = dynamic_cast<const RampTerrain*>(&h)) {
    return Of<FillRamp>().Write({r->H(), r->kappa(), r->x_g(), r->base()});
  }
  const auto& f = dynamic_cast<const HeightFieldTerrain&>(h);
  return Of<FillHeightField>().Write({f.origin(), f.spacing(), f.nx(), f.ny(), f.heights()});
}

void FillDitch(Table<Ditch>& t) {
  t.note = "A ditch (11): the strip of the given width around the line a x + b y + c = 0.";
  t.Custom("x", kNumber.type, "m", "a ditch along the y axis at this x, instead of a, b, c",
           [](const At& a, Ditch& d) {
             d = Ditch{1.0, 0.0, -kNumber.read(a), d.width};
           });
  t.Field("a", kNumber, AT(a), "", "line coefficient").Default("");
  t.Field("b", kNumber, AT(b), "", "line coefficient").Default("");
  t.Field("c", kNumber, AT(c), "m", "line coefficient").Default("");
  t.Field("width", kPositive, AT(width), "m", "d_j").Required("every ditch needs a width");
  t.before = [](const At& a, Ditch&) {
    if (a["x"] && (a["a"] || a["b"] || a["c"])) {
      a["x"].Fail("give either x (a ditch along y) or a, b, c, not both");
    }
    if (!a["x"] && (!a["a"] || !a["b"] || !a["c"])) a.Fail("needs x, or all of a, b, c");
  };
  t.after = [](const At& a, Ditch& d) { OrFail(a, [&] { d.Validate(); }); };
}

struct RandomDitches {
  long count = 0;
  double max_width = 0.0;
  std::optional<double> min_width;
  Vec2 x_range = Vec2::Zero();
  double min_gap = 0.3;
  std::uint64_t seed = 0;
  std::vector<Ditch> ditches;  ///< the result
};

// Uniform in [0, 1) from the standard-specified mt19937_64 sequence (std::uniform_real_distribution
// differs between standard libraries).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

void FillRandomDitches(Table<RandomDitches>& t) {
  t.note =
      "Ditches along the y axis with random widths, spread uniformly at random over x_range, reproducible "
      "from the seed; config.json holds the resulting list.";
  const std::string needs = "random ditches need count, max_width and x_range";
  t.Field("count", Int<long>(1, kMaxRandomDitches), AT(count), "", "how many").Required(needs);
  t.Field("max_width", kPositive, AT(max_width), "m", "the widest").Required(needs);
  t.Custom("min_width", kPositive.type, "m", "the narrowest, at most max_width",
           [](const At& a, RandomDitches& r) { r.min_width = kPositive.read(a); })
      .Default("max_width / 2");
  t.Field("x_range", kInterval, AT(x_range), "m", "where the ditches lie").Required(needs);
  t.Field("min_gap", kNonNegative, AT(min_gap), "m", "between neighbours");
  t.Field("seed", Int<std::uint64_t>(0, std::numeric_limits<long>::max()), AT(seed), "", "of the mt19937_64 generator");
  t.after = [](const At& a, RandomDitches& r) {
    const double min_width = r.min_width.value_or(0.5 * r.max_width);
    if (min_width > r.max_width) a["min_width"].Fail("must not exceed max_width");
    const Vec2& range = r.x_range;
    std::mt19937_64 rng(r.seed);
    std::vector<double> widths(Z(r.count));
    double total = 0.0;
    for (double& w : widths) total += (w = min_width + (r.max_width - min_width) * Uniform(rng));
    const double free = (range[1] - range[0]) - total - static_cast<double>(r.count - 1) * r.min_gap;
    if (free < 0.0) {
      std::ostringstream os;
      os << "is too short for " << r.count << " ditches with min_gap " << r.min_gap << " (needs at least "
         << (range[1] - range[0]) - free << " m)";
      a["x_range"].Fail(os.str());
    }
    // Slack before, between and after the ditches: uniform on the simplex (normalized exponentials).
    std::vector<double> slack(widths.size() + 1);
    double slack_sum = 0.0;
    for (double& s : slack) slack_sum += (s = -std::log(1.0 - Uniform(rng)));
    double x = range[0];
    for (size_t j = 0; j < widths.size(); ++j) {
      x += slack[j] / slack_sum * free + (j > 0 ? r.min_gap : 0.0);
      r.ditches.push_back(Ditch{1.0, 0.0, -(x + 0.5 * widths[j]), widths[j]});  // along y, centred at x + w/2
      x += widths[j];
    }
  };
}

void FillFace(Table<HalfSpace>& t) {
  const std::string needs = "a face needs a and b (a . p + b <= 0)";
  t.Field("a", kVec3, AT(a), "", "outward normal").Required(needs);
  t.Field("b", kNumber, AT(b), "m", "offset").Required(needs);
}

void FillRegion(Table<ConvexRegion>& t) {
  t.note = "A convex region {p : a . p + b <= 0 for every face}, or a box given by x and y bounds.";
  t.List("faces", Of<FillFace>(), AT(faces), "the half-spaces");
  for (const char* axis : {"x", "y"}) {
    t.Custom(axis, kInterval.type, "m", "bounds, instead of faces", [axis](const At& a, ConvexRegion& r) {
      const Vec2 v = kInterval.read(a);
      const Vec3 e = axis == std::string("x") ? Vec3::UnitX() : Vec3::UnitY();
      r.faces.push_back(HalfSpace{-e, v[0]});
      r.faces.push_back(HalfSpace{e, -v[1]});
    });
  }
  t.before = [](const At& a, ConvexRegion&) {
    if (a["faces"] && (a["x"] || a["y"])) a["faces"].Fail("give either faces or x and y bounds, not both");
    if (!a["faces"] && (!a["x"] || !a["y"])) a.Fail("needs faces, or x: [lo, hi] and y: [lo, hi]");
  };
  t.after = [](const At& a, ConvexRegion& r) { OrFail(a, [&] { r.Validate(); }); };
}

void FillCommand(Table<CommandSegment>& t) {
  t.note = "Payload velocity commands in its heading (yaw) frame, each until the next one starts.";
  t.Field("at", kNonNegative, AT(start_time), "s", "start time, in time order");
  t.Field("vx", kNumber, AT(command.vx), "m/s", "forward");
  t.Field("vy", kNumber, AT(command.vy), "m/s", "left");
  t.Field("yaw_rate", kNumber, AT(command.yaw_rate), "rad/s", "turn rate");
}

// "payload" (0) or "robot<i>" (i) of the robots read so far.
int ParseBody(const At& a) {
  const std::string name = kString.read(a);
  const int robots = a.in->scenario->config.team.num_robots();
  if (name == "payload") return 0;
  int i = 0;
  const char* last = name.data() + name.size();
  if (name.size() > 5 && name.rfind("robot", 0) == 0) {
    const auto [ptr, ec] = std::from_chars(name.data() + 5, last, i);
    if (ec == std::errc() && ptr == last && i >= 1 && i <= robots) return i;
  }
  a.Fail("unknown body " + Quote(name) + " (known: payload, robot1 .. robot" + std::to_string(robots) + ")");
}

void FillDisturbance(Table<Disturbance>& t) {
  t.note = "External pushes on one body, constant over their duration.";
  const std::string needs = "a disturbance needs body, at and duration";
  const Codec<int> body{"payload | robot<i>", ParseBody, [](const int& b) { return Json(BodyName(b)); }};
  t.Field("body", body, AT(body), "", "the body pushed").Required(needs);
  t.Field("at", kNonNegative, AT(start_time), "s", "start time").Required(needs);
  t.Field("duration", kNonNegative, AT(duration), "s", "how long").Required(needs);
  t.Field("force", kVec3, AT(force_W), "N", "through the body's CoM, world frame");
  t.Field("torque", kVec3, AT(torque_W), "N m", "about the CoM, world frame");
}

void FillMismatch(Table<SimulationConfig>& t) {
  t.note = "The plant's payload where it differs from the controller's model.";
  t.Custom(
       "payload_mass", kPositive.type, "kg", "m^0 of the plant",
       [](const At& a, SimulationConfig& c) { c.mismatch.payload_mass = kPositive.read(a); },
       [](const SimulationConfig& c) { return Json(PlantTeam(c).payload.mass); })
      .Default("`payload.mass`");
  t.Custom(
       "payload_inertia", kInertia.type, "kg m²", "I^0 of the plant, body frame",
       [](const At& a, SimulationConfig& c) { c.mismatch.payload_inertia = kInertia.read(a); },
       [](const SimulationConfig& c) { return ToJson(PlantTeam(c).payload.inertia); })
      .Default("`payload.inertia`");
  t.Custom(
       "payload_com", kVec3.type, "m",
       "the plant's payload CoM in the payload frame, from its origin (the point the controller measures and "
       "takes for the CoM, the handles' reference); plant srbd only",
       [](const At& a, SimulationConfig& c) { c.mismatch.payload_com = kVec3.read(a); },
       [](const SimulationConfig& c) { return ToJson<3>(PlantPayloadCom(c)); })
      .Default("`[0, 0, 0]`");
}

std::string ParseName(const At& a) {
  std::string s = kString.read(a);
  if (s.empty() || s.find_first_of("/\\") != std::string::npos) {
    a.Fail("must be a non-empty name without slashes");
  }
  return s;
}

void FillScenario(Table<Scenario>& t) {
  t.note = "Bounds on the file itself: at most " + std::to_string(kMaxFileBytes >> 20) +
           " MiB, refused before it is parsed; one YAML document (no second `---`); no explicit YAML tags "
           "(`!!str 5`, `!!float`, `!custom`); no control characters (NUL included) in strings, except tabs "
           "and line breaks in `description`; at most " + std::to_string(kMaxRobots) + " robots.";
  t.Field("name", Codec<std::string>{"string without slashes", ParseName}, AT(name), "",
          "names the run folder")
      .Default("the file's stem");
  t.Field("description", kText, AT(description), "", "for people");
  t.Field("duration", Limit(kPositive, "number in (0, 86400]", "must be at most 86400 s (a day)",
                            [](double v) { return v <= kMaxDuration; }),
          AT(config.duration), "s", "simulated time; duration x plant_rate at most 1e9 steps");
  t.Field("plant_rate", Limit(kPositive, "number in (0, 100000]", "must be at most 100000 Hz",
                              [](double v) { return v <= kMaxPlantRate; }),
          AT(config.plant.rate), "Hz", "integration rate of the plant");
  t.Field("velocity_error_from", kNonNegative, AT(config.velocity_error_from), "s",
          "time from which the payload velocity error is averaged");
  t.Field("gravity", kVec3, AT(config.team.gravity), "m/s²", "world frame");
  t.Map("mpc", Of<FillMpc>(), AT(config), "the controller");
  t.Custom(
       "plant", "srbd | mujoco | map", "", "the simulated plant",
       [](const At& a, Scenario& s) {
         if (a && a.node.IsScalar()) {
           s.config.plant_model = OneOf({"srbd", "mujoco"}, "plant").read(a);
           s.config.plant.mu = s.config.mpc.ocp.mu;
         } else {
           Of<FillPlant>().Read(a, s.config);
         }
       },
       [](const Scenario& s) { return Of<FillPlant>().Write(s.config); })
      .Sub([](const std::string& p, int level, Doc& d) { Of<FillPlant>().Document(p, "", level, d); })
      .always = true;
  t.Map("failures", Of<FillFailures>(), AT(config.failures), "failure checks");
  t.Map("payload", Of<FillPayload>(), AT(config), "the payload, as the controller knows it");
  t.Custom("robots", "list of 1 to " + std::to_string(kMaxRobots) + " maps", "", "the team, robot 1 first",
           ReadRobots, WriteRobots)
      .Required("a scenario needs at least one robot")
      .Sub([](const std::string& p, int level, Doc& d) { Of<FillRobot>().Document(p + "[]", "", level, d); });
  t.Custom(
       "terrain", "map, by kind", "", "the ground: flat, ramp or heightfield",
       [](const At& a, Scenario& s) { s.config.terrain.height = ReadTerrain(a); },
       [](const Scenario& s) { return WriteTerrain(*s.config.terrain.height); })
      .Sub([](const std::string& p, int level, Doc& d) {
        Of<FillFlat>().Document(p, "`terrain` with kind: flat", level, d);
        Of<FillRamp>().Document(p, "`terrain` with kind: ramp", level, d);
        Of<FillHeightField>().Document(p, "`terrain` with kind: heightfield", level, d);
        d.by_kind[p] = {{"flat", Of<FillFlat>().KeyNames()},
                        {"ramp", Of<FillRamp>().KeyNames()},
                        {"heightfield", Of<FillHeightField>().KeyNames()}};
      });
  t.Custom(
       "ditches", "list of maps | {random: map}", "", "no stance foot may be in a ditch (11)",
       [](const At& a, Scenario& s) {
         if (!a.node.IsMap()) {
           s.config.terrain.ditches = Of<FillDitch>().ReadList(a);
         } else {
           a.CheckKeys({"random"});
           if (!a["random"]) a.Fail("expected a list of ditches or {random: {...}}");
           s.config.terrain.ditches = ReadSpec<FillRandomDitches>(a["random"]).ditches;
         }
       },
       [](const Scenario& s) { return Of<FillDitch>().WriteList(s.config.terrain.ditches); })
      .Sub([](const std::string& p, int level, Doc& d) {
        Of<FillDitch>().Document(p + "[]", "", level, d);
        Of<FillRandomDitches>().Document(p + ".random", "", level, d);
        d.Allow(p, {"random"});
      });
  t.List("regions", Of<FillRegion>(), AT(config.terrain.allowed_regions),
         "when given, every stance foot must be inside one of them");
  t.List("commands", Of<FillCommand>(), AT(config.commands), "the payload's velocity over time", true)
      .Default("`[{at: 0, vx: 0, vy: 0, yaw_rate: 0}]`");
  t.List("disturbances", Of<FillDisturbance>(), AT(config.disturbances), "pushes");
  t.Map("mismatch", Of<FillMismatch>(), AT(config), "the plant's payload");
  t.after = [](const At& a, Scenario& s) {
    SimulationConfig& c = s.config;
    if (c.duration * c.plant.rate > kMaxPlantSteps) {
      a["duration"].Fail("duration x plant_rate must be at most 1e9 plant steps, got " +
                         std::to_string(c.duration * c.plant.rate));
    }
    for (size_t i = 1; i < c.commands.size(); ++i) {
      if (c.commands[i].start_time < c.commands[i - 1].start_time) {
        a["commands"][i]["at"].Fail("commands must be in time order");
      }
    }
    if (c.commands.empty()) c.commands.push_back(CommandSegment{});
    if (c.plant_model == "mujoco") {
      if (auto note = UsePhysicalPayloadInertia(c); !note.empty()) {
        const At p = a["payload"]["inertia"];
        (p ? p : a).Warn(note);
      }
      for (size_t i = 0; i < c.presets.size(); ++i) {
        if (i < s.urdf_robots.size() && !s.urdf_robots[i].urdf.empty()) {
          a["robots"][i]["urdf"].Fail(
              "plant mujoco builds robots from presets only (data/presets); a robot given by its own URDF runs on "
              "plant srbd (the full-body model generator does not yet take a URDF's leg names and arm mount)");
        }
        if (c.presets[i].empty()) {
          a["robots"][i].Fail("needs a preset: plant mujoco builds each robot from its preset's URDFs");
        }
      }
    }
    if (!std::isfinite(c.payload_initial_position.z())) {  // resting at the height the controller would pick
      PlanarPose pose;
      pose.xy = c.payload_initial_position.head<2>();
      pose.yaw = c.payload_initial_yaw;
      c.payload_initial_position.z() = PayloadPoseOnTerrain(c.team, c.terrain, pose).p.z();
    }
    if (auto e = c.Validate(); !e.empty()) a.Fail(e);
  };
}

/// The schema's maps and their keys, for Screen.
const Doc& Schema() {
  static const Doc d = [] {
    Doc doc;
    Of<FillScenario>().Document("", "", 2, doc);
    return doc;
  }();
  return d;
}

// Checks the event stream before any tree is built: one document; no explicit tags (`!!str 5` must not
// turn a number into a string, nor `!!float` a string into a number); the keys of every map the schema
// documents known, so that a huge value under a misspelt key fails at the key, before it is parsed. A map
// reachable by several tables allows the keys of them all (Doc::keys), a terrain's those of its kind once
// `kind` was read; the tree's check then refuses what is wrong for the table that reads the map.
class Screen : public YAML::EventHandler {
 public:
  explicit Screen(std::string file) : file_(std::move(file)) {}

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      Fail(mark, "", "a second YAML document (after '---'); a scenario file holds exactly one");
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { Node(mark, "?", nullptr); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { Node(mark, "?", nullptr); }
  void OnScalar(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                const std::string& value) override {
    Node(mark, tag, &value);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    const auto [path, schema] = Node(mark, tag, nullptr);
    stack_.push_back({path, schema, false, false, "", 0, ""});
  }
  void OnSequenceEnd() override { stack_.pop_back(); }
  void OnMapStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    const auto [path, schema] = Node(mark, tag, nullptr);
    stack_.push_back({path, schema, true, false, "", 0, ""});
  }
  void OnMapEnd() override { stack_.pop_back(); }

 private:
  struct Frame {
    std::string path;
    std::string schema;  ///< the path with "[]" for each index
    bool map;
    bool value = false;  ///< a map's next node is a value (else a key)
    std::string key;     ///< the last key read
    size_t index = 0;    ///< a list's next index
    std::string kind;    ///< a map's `kind`, once read (it picks the terrain's table)
  };

  [[noreturn]] void Fail(const YAML::Mark& mark, const std::string& key, const std::string& problem) const {
    throw ScenarioError(file_, mark.line >= 0 ? mark.line + 1 : 0, mark.line >= 0 ? mark.column + 1 : 0, key,
                        problem);
  }
  /// A node at `mark`: checks it and returns its key path and schema path.
  std::pair<std::string, std::string> Node(const YAML::Mark& mark, const std::string& tag,
                                           const std::string* scalar) {
    std::string path, schema;
    bool key = false;
    if (!stack_.empty()) {
      Frame& f = stack_.back();
      if (!f.map) {
        path = Index(f.path, f.index++);
        schema = f.schema + "[]";
      } else if (!f.value) {
        key = true;
        f.key = scalar ? *scalar : "";
        path = Join(f.path, f.key);
        schema = "\x01";  // a key that is a map or a list (the reader refuses it): in no documented map
        f.value = true;
      } else {
        path = Join(f.path, f.key);
        schema = Join(f.schema, f.key);
        f.value = false;
        if (scalar && f.key == "kind") f.kind = *scalar;
      }
    }
    // "?": none (a plain scalar, a map or a list); "!": a quoted scalar. Anything else was written out.
    if (tag != "?" && tag != "!") {
      Fail(mark, path, "explicit YAML tags are not allowed (got '" + tag + "'); write the value plainly");
    }
    if (key && scalar) {
      const Frame& f = stack_.back();
      if (const std::vector<std::string>* allowed = Schema().Allowed(f.schema, f.kind);
          allowed && std::find(allowed->begin(), allowed->end(), *scalar) == allowed->end()) {
        Fail(mark, path, UnknownKey(*scalar, *allowed));
      }
    }
    return {path, schema};
  }

  std::string file_;
  std::vector<Frame> stack_;
  int documents_ = 0;
};

}  // namespace

ScenarioError::ScenarioError(std::string file, int line, int column, std::string key,
                             const std::string& problem)
    : std::runtime_error(Where(file, line, column, key, problem)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)) {}

Scenario LoadScenarioText(const std::string& text, const std::string& source) {
  auto yaml_error = [&](const YAML::Exception& e, const std::string& prefix) {
    return ScenarioError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                         e.mark.column >= 0 ? e.mark.column + 1 : 0, "", prefix + e.msg);
  };
  if (text.size() > kMaxFileBytes) {
    throw ScenarioError(source, 0, 0, "",
                        "the scenario is " + std::to_string(text.size()) + " bytes; at most " +
                            std::to_string(kMaxFileBytes) + " (16 MiB) are read");
  }
  YAML::Node root;
  try {
    std::istringstream stream(text);
    YAML::Parser parser(stream);
    Screen screen(source);
    while (parser.HandleNextDocument(screen)) {
    }
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw yaml_error(e, "not valid YAML: ");
  }
  if (!root.IsDefined() || root.IsNull()) throw ScenarioError(source, 0, 0, "", "the scenario is empty");
  Scenario s;
  const Reader in{source, &s};
  const std::string stem = std::filesystem::path(source).stem().string();
  s.name = stem.empty() || stem.front() == '<' ? "scenario" : stem;
  s.source = source;
  s.config.payload_initial_position.z() = std::numeric_limits<double>::quiet_NaN();  // unless given: resting
  try {
    Of<FillScenario>().Read(At{&in, root, "", root.Mark()}, s);
  } catch (const YAML::Exception& e) {
    throw yaml_error(e, "");  // a malformed tree that the checks did not anticipate
  }
  return s;
}

Scenario LoadScenarioFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ScenarioError(path, 0, 0, "", "cannot open the file");
  std::string text(kMaxFileBytes + 1, '\0');  // one byte more than allowed: a longer file is refused unread
  file.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(file.gcount()));
  if (text.size() > kMaxFileBytes) {
    throw ScenarioError(path, 0, 0, "", "the file is larger than " + std::to_string(kMaxFileBytes) +
                                            " bytes (16 MiB), the most a scenario may be");
  }
  return LoadScenarioText(text, path);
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
  # A stiff penalty with a 2 cm blend keeps the optimum off the reach limits (the plant allows 1 cm
  # beyond them); the same numbers for every family (eps in newtons for the force families).
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
    actuator: {K: 1000.0, eps: 0.02}
  # Weaker foothold regularization lets the feet step out under the push.
  weights: {W_r: [3.0, 3.0, 3.0]}
  sqp: {max_iterations: 3}
  # The controller learns the push (the force its model leaves unexplained, per body) and the
  # payload's mass, and plans against both: README "Push recovery: a disturbance observer".
  disturbance_observer: {enabled: true}
  payload_estimation: {enabled: true}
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
# swing_force_dropped is counted, not fatal, here: during the push the plan keeps up to 0.19 x the
# team's weight per 0.1 s on feet the plant has in swing (budget 0.15), a grid effect (contacts sampled
# at the stage starts) that the controller does not yet avoid. Every other check ends the run.
failures:
  fatal: [grip_lost, leg_overextension, foot_in_ditch, foot_outside_regions, fallen, non_finite, grasp_torn,
          friction_cutoff]
)";
}

Scenario DefaultScenario() { return LoadScenarioText(DefaultScenarioYaml(), "<built-in default>"); }

std::string ScenarioToJson(const Scenario& s) { return Of<FillScenario>().Write(s).dump(2) + "\n"; }

std::string ScenarioSchemaMarkdown() {
  Doc d{
      "# Scenario files\n\n"
      "<!-- Generated from the schema in src/io/scenario.cpp; do not edit. Regenerate with\n"
      "     build/apps/caravan schema > docs/scenario.md   (a test fails while this file is stale) -->\n\n"
      "A scenario is a YAML file; a run's `config.json` holds the same schema fully resolved (every default "
      "filled in, presets and random ditches expanded) and loads as a scenario. Every key is optional unless "
      "its default says *required*. Unknown keys, keys given twice, values of the wrong type and values out "
      "of "
      "range are errors, reported before anything runs as `file:line:column: key: problem`. Deprecated keys "
      "still load, with a warning `file:line:column: warning: ...` naming the replacement. Units are SI; "
      "vectors are in the world frame unless the key says otherwise.\n\n",
      "", {}, {}};
  Of<FillScenario>().Document("", "Top level", 2, d);
  return d.md + "## Deprecated keys\n\n| key | replaced by |\n|---|---|\n" + d.deprecated;
}

}  // namespace caravan
