#pragma once
/// Scenario files (issue 4): YAML (or the JSON that config.json holds, which is the same schema fully
/// resolved) into a SimulationConfig. This is the only code that throws on user input: every value is
/// validated before anything runs, and a bad file gets one message naming the file, the line, the
/// column and the key. Unknown keys are errors.
///
/// Schema (every key but `robots[].handle` optional; defaults are Table I and DESIGN §5):
///
///   name, description, duration, plant_rate, velocity_error_from, gravity: [x, y, z]
///   mpc: {rate, horizon, dt, mu, reference_leash, delay_by_solve_time,
///         weights: {W_p, w_q, W_pdot, W_omega, W_r, W_f, W_tau, w0, wN},
///         penalty: {K, eps}, constraints: {leg_reach, arm_reach, unilateral, friction, ditches, regions},
///         sqp: {max_iterations, max_iterations_first, step_tolerance, constraint_tolerance,
///               merit_equality_weight, armijo, backtrack, max_backtracks, qp_backend,
///               rti_line_search}}
///   plant: {mu, swing_clearance}
///   failures: {grip_margin, leg_margin, fall_height_fraction, max_tilt_deg, fatal: [check names]}
///   payload: {mass, inertia: [3] | [[3], [3], [3]], size: [3], initial_position: [x, y] | [x, y, z],
///             initial_yaw}   (z omitted: the controller's resting height over the terrain)
///   robots: [{preset: laikago | a1 | aliengo, name, handle: [x, y, z] (payload frame),
///             handle_orientation: [w, x, y, z], mass, inertia, hips: [[3] x4], leg_reach, shoulder,
///             arm_reach, hand_offset, nominal_height, hip_offset, thigh_length, calf_length, body_size,
///             gait: NAME | {gait: NAME, period, duty, phase_offset: [4]} | [{at, gait, ...}, ...],
///             phase_shift}]
///   terrain: {kind: flat, height} | {kind: ramp, H, kappa, x_g, base}
///          | {kind: heightfield, origin: [x, y], spacing, nx, ny, heights: [nx*ny] | [[nx] x ny]}
///   ditches: [{x, width} | {a, b, c, width}]
///          | {random: {count, max_width, min_width, x_range: [lo, hi], min_gap, seed}}
///   regions: [{faces: [{a: [3], b}]} | {x: [lo, hi], y: [lo, hi]}]
///   commands: [{at, vx, vy, yaw_rate}]
///   disturbances: [{body: payload | robot<i>, at, duration, force: [3], torque: [3]}]
///   mismatch: {payload_mass, payload_inertia}
#include <stdexcept>
#include <string>
#include <vector>

#include "caravan/sim/simulation.hpp"

namespace caravan {

/// A scenario file that cannot be used; what() is "<file>:<line>:<column>: <key>: <problem>".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, int line, int column, std::string key, const std::string& problem);
  const std::string& file() const { return file_; }
  int line() const { return line_; }      ///< 1-based; 0 when unknown
  int column() const { return column_; }  ///< 1-based; 0 when unknown
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
};

struct Scenario {
  std::string name;                  ///< from `name`, else the file's stem
  std::string description;
  std::string source;                ///< the file it came from ("<built-in default>" for the default)
  SimulationConfig config;           ///< fully resolved
  std::vector<std::string> presets;  ///< [robot-1]: the preset each robot started from ("" for none)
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

}  // namespace caravan
