#pragma once
/// Scenario files (issue 4): YAML (or the JSON that config.json holds, which is the same schema fully
/// resolved) into a SimulationConfig. This is the only code that throws on user input: every value is
/// validated before anything runs, and a bad file gets one message naming the file, the line, the
/// column and the key. Unknown keys are errors.
///
/// The schema, every key with its type, range, default and unit, is docs/scenario.md, generated from the
/// one table in src/io/scenario.cpp that also drives the reader and the config.json writer
/// (`caravan schema` prints it).
#include <stdexcept>
#include <string>
#include <vector>

#include "caravan/model/presets.hpp"
#include "caravan/sim/simulation.hpp"

namespace caravan {

/// A scenario file that cannot be used; what() is "<file>:<line>:<column>: <key>: <problem>".
class ScenarioError : public std::runtime_error {
 public:
  /// `line`, `column`: 1-based, 0 when unknown; `key`: the dotted key ("mpc.ocp.horizon"), "" for the file as
  /// a whole.
  ScenarioError(std::string file, int line, int column, std::string key, const std::string& problem);
  /// The file (or `source` of LoadScenarioText).
  const std::string& file() const { return file_; }
  int line() const { return line_; }      ///< 1-based; 0 when unknown
  int column() const { return column_; }  ///< 1-based; 0 when unknown
  /// The dotted key the problem is with ("" for the file as a whole).
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
};

/// A loaded scenario: its name and text fields and the fully resolved configuration.
struct Scenario {
  std::string name;                  ///< from `name`, else the file's stem
  /// From `description` ("" when none).
  std::string description;
  std::string source;                ///< the file it came from ("<built-in default>" for the default)
  SimulationConfig config;           ///< fully resolved
  std::vector<std::string> presets;  ///< [robot-1]: the preset each robot started from ("" for none)
  /// [robot-1]: the URDF a robot was derived from (robots[].urdf), resolved: absolute path, leg names
  /// and stance filled in; `urdf` empty for the others.
  std::vector<UrdfRobotSpec> urdf_robots;
  std::vector<std::string> warnings; ///< "<file>:<line>:<column>: warning: ..." (deprecated keys), to show
};

/// Reads and validates a scenario file. Throws ScenarioError.
Scenario LoadScenarioFile(const std::string& path);
/// The same from text; `source` names it in messages.
Scenario LoadScenarioText(const std::string& text, const std::string& source);

/// The built-in default: two Laikagos holding a beam still, one pushed with 164 N along y for 0.8 s at
/// t = 3.2 s (the paper's Fig. 5; the same as scenarios/push.yaml).
Scenario DefaultScenario();
/// The YAML text of the default scenario.
const char* DefaultScenarioYaml();

/// config.json: the fully resolved scenario in the loader's schema (every default filled in, random
/// ditches and presets expanded), so that LoadScenarioText(ScenarioToJson(s)) reproduces the run.
std::string ScenarioToJson(const Scenario& scenario);

/// docs/scenario.md: every key of the schema with its type, range, unit, default and meaning, and the
/// deprecated keys with their replacements.
std::string ScenarioSchemaMarkdown();

}  // namespace caravan
