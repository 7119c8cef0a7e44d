#include "caravan/io/run_writer.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>

#include "caravan/model/leg_kinematics.hpp"
#include "caravan/sim/mujoco_model.hpp"
#include "caravan/sim/plant.hpp"

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr const char* kXyz[3] = {"x", "y", "z"};
constexpr const char* kWxyz[4] = {"w", "x", "y", "z"};

void AddVec(std::vector<std::string>& cols, const std::string& prefix) {
  for (const char* c : kXyz) cols.push_back(prefix + "." + c);
}

void AddBody(std::vector<std::string>& cols, const std::string& body) {
  AddVec(cols, body + ".p");
  for (const char* c : kWxyz) cols.push_back(body + ".q." + c);
  AddVec(cols, body + ".v");
  AddVec(cols, body + ".w");
}

std::vector<int> DisturbedBodies(const SimulationConfig& config) {
  std::vector<int> bodies;
  for (const Disturbance& d : config.disturbances) bodies.push_back(d.body);
  std::sort(bodies.begin(), bodies.end());
  bodies.erase(std::unique(bodies.begin(), bodies.end()), bodies.end());
  return bodies;
}

std::string WriteErrorMessage(const std::string& path, int err) {
  return "cannot write " + path + ": " + std::strerror(err);
}

[[noreturn]] void ThrowWriteError(const std::string& path, int err) {
  throw RunWriteError(WriteErrorMessage(path, err));
}

std::FILE* Open(const fs::path& path) {
  std::FILE* f = std::fopen(path.string().c_str(), "wb");
  if (!f) ThrowWriteError(path.string(), errno);
  return f;
}

// fsync, where the file supports it: some filesystems report a full disk only at write-back.
// EINVAL/EROFS/ENOTSUP mean "cannot be synced" (a pipe, a device), not a lost write.
bool Sync(std::FILE* f) {
  if (::fsync(fileno(f)) == 0) return true;
  return errno == EINVAL || errno == EROFS || errno == ENOTSUP;
}

void WriteTextFile(const fs::path& path, const std::string& text) {
  // Write beside, then rename: a reader never sees half a file.
  const std::string tmp = path.string() + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) ThrowWriteError(tmp, errno);
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 && Sync(f);
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) {
    const int e = written ? errno : err;
    std::error_code ignored;
    fs::remove(tmp, ignored);
    ThrowWriteError(tmp, e);
  }
  if (std::rename(tmp.c_str(), path.string().c_str()) != 0) {
    const int e = errno;
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw RunWriteError("cannot rename " + tmp + " to " + path.string() + ": " + std::strerror(e));
  }
}

Json ToJsonVec(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

void WriteHeader(std::FILE* f, const std::vector<std::string>& cols) {
  for (size_t i = 0; i < cols.size(); ++i) {
    if (i) std::fputc(',', f);
    std::fputs(cols[i].c_str(), f);
  }
  std::fputc('\n', f);
}

}  // namespace

std::vector<std::string> TrajectoryColumns(const SimulationConfig& config) {
  std::vector<std::string> cols = {"t"};
  AddBody(cols, "payload");
  AddVec(cols, "payload.ref.p");
  cols.emplace_back("payload.ref.yaw");
  for (int i = 1; i <= config.team.num_robots(); ++i) {
    const std::string r = "robot" + std::to_string(i);
    AddBody(cols, r);
    for (int f = 0; f < kNumFeet; ++f) {
      const std::string foot = r + "." + kFootNames[Z(f)];
      cols.push_back(foot + ".contact");
      AddVec(cols, foot + ".p");
      AddVec(cols, foot + ".f");
    }
    AddVec(cols, r + ".hand.f");
    AddVec(cols, r + ".hand.tau");
  }
  for (int b : DisturbedBodies(config)) {
    AddVec(cols, BodyName(b) + ".disturbance.f");
    AddVec(cols, BodyName(b) + ".disturbance.tau");
  }
  if (config.plant_model == "mujoco") {
    // The full-body plant's joints and grasp, after every column of the single-rigid-body plant.
    const auto joints = FullBodyJointNames(config);
    for (size_t i = 0; i < joints.size(); ++i) {
      const std::string r = "robot" + std::to_string(i + 1);
      for (const std::string& j : joints[i]) {
        cols.push_back(r + "." + j + ".q");
        cols.push_back(r + "." + j + ".tau");
      }
      cols.push_back(r + ".grasp.error");
      for (int f = 0; f < kNumFeet; ++f) cols.push_back(r + "." + kFootNames[Z(f)] + ".planned_contact");
    }
  }
  // The budgeted cut measures over the last failures.budget_window, including the row's step [N s]:
  // after every other column, as they came later.
  cols.emplace_back("friction_removed.window");
  cols.emplace_back("swing_force.window");
  // The payload estimate (mpc.payload_estimation.enabled), appended after them.
  if (config.payload_estimation.enabled) {
    cols.emplace_back("payload.estimate.mass");
    AddVec(cols, "payload.estimate.com");
    cols.emplace_back("payload.estimate.mass_std");
  }
  // The external-force estimates (mpc.disturbance_observer.enabled), appended after those.
  if (config.disturbance_observer.enabled) {
    AddVec(cols, "payload.external_force");
    for (int i = 1; i <= config.team.num_robots(); ++i) AddVec(cols, "robot" + std::to_string(i) + ".external_force");
  }
  return cols;
}

// mpc.csv's columns are only ever appended to: constraint kinds after these come last in a row.
constexpr int kFirstReleaseConstraintKinds = static_cast<int>(ConstraintKind::kRegion) + 1;

std::vector<std::string> MpcColumns(const SimulationConfig& config) {
  std::vector<std::string> cols = {"t", "status", "iterations", "cost", "merit", "step_norm", "alpha"};
  // The kinds of the first release in place; kinds added since go at the end of the row.
  for (int k = 0; k < kFirstReleaseConstraintKinds; ++k) {
    cols.push_back(std::string("viol.") + ToString(static_cast<ConstraintKind>(k)));
  }
  for (const char* c : {"time.derivatives_ms", "time.qp_ms", "time.line_search_ms", "time.total_ms", "time.wall_ms",
                        "used_previous_plan"}) {
    cols.emplace_back(c);
  }
  for (int i = 1; i <= config.team.num_robots(); ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      const std::string p = "robot" + std::to_string(i) + "." + kFootNames[Z(f)] + ".foothold";
      cols.push_back(p + ".t");
      AddVec(cols, p);
    }
  }
  for (int k = kFirstReleaseConstraintKinds; k < kNumConstraintKinds; ++k) {
    cols.push_back(std::string("viol.") + ToString(static_cast<ConstraintKind>(k)));
  }
  cols.emplace_back("extra_iterations");
  cols.emplace_back("over_tolerance");  // the first constraint kind over its tolerance, empty when none
  cols.emplace_back("refinements");     // QP re-solves with a predicted active set
  cols.emplace_back("proximal_solves");  // QP re-solves with a proximal term after a failed line search
  return cols;
}

const std::vector<std::string>& RunFileNames() {
  static const std::vector<std::string> names = {"config.json", "trajectory.csv", "mpc.csv",
                                                 "summary.json", "replay.html",    "fig5.svg"};
  return names;
}

std::string RunningSummaryToJson(const Scenario& scenario) {
  Json j;
  j["scenario"] = scenario.name;
  j["outcome"] = "running";
  j["duration"] = scenario.config.duration;
  j["rows"] = Json{{"trajectory", 0}, {"mpc", 0}};
  return j.dump(2) + "\n";
}

std::string SummaryToJson(const Scenario& scenario, const RunSummary& s, const RunFiles& files) {
  Json j;
  j["scenario"] = scenario.name;
  j["outcome"] = files.io_error.empty() ? ToString(s.outcome) : "io_error";
  if (!files.io_error.empty()) j["io_error"] = files.io_error;
  if (files.trajectory_rows >= 0) j["rows"] = Json{{"trajectory", files.trajectory_rows}, {"mpc", files.mpc_rows}};
  if (s.failure) {
    const FailureEvent& e = *s.failure;
    Json f;
    f["check"] = ToString(e.check);
    f["body"] = BodyName(e.body);
    if (e.foot >= 0) f["foot"] = kFootNames[Z(e.foot)];
    f["time"] = e.time;
    f["value"] = e.value;
    f["limit"] = e.limit;
    f["message"] = Describe(e);
    j["failure"] = f;
  }
  Json& counts = j["failure_counts"] = Json::object();
  for (int c = 0; c < kNumFailureChecks; ++c) counts[ToString(static_cast<FailureCheck>(c))] = s.failure_counts[Z(c)];
  j["duration"] = scenario.config.duration;
  j["simulated_time"] = s.simulated_time;
  j["plant_steps"] = s.plant_steps;
  j["mpc_steps"] = s.mpc_steps;
  j["payload_tracking"] = Json{{"position_error_max_m", s.position_error_max},
                               {"position_error_rms_m", s.position_error_rms},
                               {"yaw_error_max_rad", s.yaw_error_max},
                               {"yaw_error_rms_rad", s.yaw_error_rms},
                               {"max_displacement_m", s.payload_max_displacement},
                               {"velocity_error_from_s", scenario.config.velocity_error_from},
                               {"velocity_error_mean_mps", s.velocity_error_mean},
                               {"velocity_error_max_mps", s.velocity_error_max},
                               {"final_position", Json::array({s.payload_final_position.x(),
                                                               s.payload_final_position.y(),
                                                               s.payload_final_position.z()})}};
  j["friction_projection"] = Json{{"removed_impulse_Ns", s.friction_removed_impulse},
                                  {"clipped_steps", s.friction_clipped_steps},
                                  {"window_s", s.budget_window},
                                  {"window_peak_Ns", s.friction_removed_window_peak},
                                  {"window_peak_end_s", s.friction_removed_window_peak_time},
                                  {"window_budget_Ns", s.friction_cutoff_limit}};
  j["swing_force_impulse_Ns"] = s.swing_force_impulse;
  j["swing_force_dropped"] = Json{{"impulse_Ns", s.swing_force_impulse},
                                  {"window_s", s.budget_window},
                                  {"window_peak_Ns", s.swing_force_window_peak},
                                  {"window_peak_end_s", s.swing_force_window_peak_time},
                                  {"window_budget_Ns", s.swing_force_limit}};
  j["landings"] = Json{{"total", s.landings}, {"fallback", s.fallback_landings}};
  j["solve_time_ms"] =
      Json{{"median", s.solve_ms_median}, {"p99", s.solve_ms_p99}, {"max", s.solve_ms_max}, {"mean", s.solve_ms_mean}};
  j["real_time_factor"] = s.real_time_factor;
  j["wall_time_s"] = s.wall_time;
  Json& status = j["status_counts"] = Json::object();
  for (int k = 0; k < kNumSqpStatuses; ++k) status[ToString(static_cast<SqpStatus>(k))] = s.status_counts[Z(k)];
  j["used_previous_plan"] = s.used_previous_plan;
  {
    Json viol = Json::object();
    for (int k = 0; k < kNumConstraintKinds; ++k) viol[ToString(static_cast<ConstraintKind>(k))] = s.plan_violation_max[Z(k)];
    Json tol = Json::object();
    for (int k = 0; k < kNumConstraintKinds; ++k) {
      tol[ToString(static_cast<ConstraintKind>(k))] = scenario.config.mpc.sqp.tolerance.value[Z(k)];
    }
    const double steps = static_cast<double>(std::max<long>(s.mpc_steps, 1));
    j["plan"] = Json{{"max_violation", viol},
                     {"tolerance", tol},
                     {"over_tolerance_steps", s.plan_over_tolerance_steps},
                     {"over_tolerance_fraction", static_cast<double>(s.plan_over_tolerance_steps) / steps},
                     {"over_tolerance_reported_success", s.plan_over_tolerance_successes},
                     {"cost_median", s.plan_cost_median},
                     {"cost_max", s.plan_cost_max},
                     {"cost_outlier_factor", RunSummary::kCostOutlierFactor},
                     {"cost_outlier_steps", s.plan_cost_outlier_steps}};
    Json hands = Json::array();
    for (const RunSummary::HandWrenchPeak& h : s.hand_wrench_peak) {
      hands.push_back(Json{{"max_force_N", h.force}, {"max_torque_Nm", h.torque}});
    }
    j["hand_wrench"] = hands;  // [robot-1]
    Json legs = Json::array();
    for (const RunSummary::JointTorquePeak& p : s.joint_torque_peak) {
      Json torque = Json::object(), ratio = Json::object(), limit = Json::object();
      for (int k = 0; k < 3; ++k) {
        const char* name = kLegJointKindNames[static_cast<size_t>(k)];
        torque[name] = p.torque(k);
        limit[name] = std::isfinite(p.limit(k)) ? Json(p.limit(k)) : Json(nullptr);
        ratio[name] = std::isfinite(p.limit(k)) ? p.torque(k) / p.limit(k) : 0.0;
      }
      legs.push_back(Json{{"max_Nm", torque},
                          {"limit_Nm", limit},
                          {"max_ratio", ratio},
                          {"unreachable_foot_steps", p.unreachable_steps}});
    }
    j["joint_torque"] = legs;  // [robot-1]
  }
  // Steady-state sag and the payload estimate (issue 10 item 5).
  j["payload_sag"] = Json{{"from_s", s.payload_sag_from}, {"mean_m", s.payload_sag}};
  if (s.payload_estimate) {
    const PayloadEstimate& e = *s.payload_estimate;
    const TeamDescription plant_team = PlantTeam(scenario.config);
    j["payload_estimate"] = Json{{"mass_kg", e.mass},
                                 {"com_m", ToJsonVec(e.com_B)},
                                 {"mass_std_kg", e.mass_std},
                                 {"com_std_m", ToJsonVec(e.com_std)},
                                 {"mass_observed", e.mass_observed},
                                 {"com_observed", ToJsonVec(e.com_observed)},
                                 {"model_mass_kg", scenario.config.team.payload.mass},
                                 {"plant_mass_kg", plant_team.payload.mass},
                                 {"plant_com_m", ToJsonVec(PlantPayloadCom(scenario.config))}};
  }
  j["plant"] = s.plant;
  if (s.full_body) {
    // The full-body plant: torque saturation per joint group, slip, grasp wrench, touchdowns.
    Json robots = Json::array();
    for (const FullBodyRobotStatus& r : s.full_body->robots) {
      Json sat = Json::object();
      for (int g = 0; g < kNumJointGroups; ++g) sat[kJointGroupNames[Z(g)]] = r.saturated_steps[Z(g)];
      robots.push_back(Json{{"saturated_steps", sat},
                            {"foot_slip_m", r.slip_distance},
                            {"max_grasp_force_N", r.max_grasp_force},
                            {"max_grasp_torque_Nm", r.max_grasp_torque},
                            {"early_touchdowns", r.early_touchdowns},
                            {"late_touchdowns", r.late_touchdowns}});
    }
    j["full_body"] = Json{{"robots", robots}, {"simulator_warnings", s.full_body->simulator_warnings}};
  }
  return j.dump(2) + "\n";
}

std::string DefaultRunDirectory(const std::string& scenario_name, const std::string& root) {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &local);
  const std::string base = (fs::path(root) / (scenario_name + "-" + stamp)).string();
  std::string dir = base;
  std::error_code ec;
  for (int n = 2; fs::exists(dir, ec); ++n) dir = base + "-" + std::to_string(n);
  return dir;
}

RunWriter::RunWriter(std::string run_dir, const Scenario& scenario, long flush_every, bool write_rows)
    : run_dir_(std::move(run_dir)),
      scenario_(scenario),
      flush_every_(std::max<long>(flush_every, 1)),
      write_rows_(write_rows) {
  const fs::path dir(run_dir_);
  WriteTextFile(dir / "config.json", ScenarioToJson(scenario_));
  // First, so that a folder whose run is killed says it was not finished.
  WriteTextFile(dir / "summary.json", RunningSummaryToJson(scenario_));
  if (!write_rows_) return;  // OnPlantStep and OnMpcStep see no files and write nothing
  const auto traj_cols = TrajectoryColumns(scenario_.config);
  const auto mpc_cols = MpcColumns(scenario_.config);
  trajectory_path_ = (dir / "trajectory.csv").string();
  mpc_path_ = (dir / "mpc.csv").string();
  trajectory_ = Open(trajectory_path_);
  try {
    mpc_ = Open(mpc_path_);
  } catch (...) {
    std::fclose(trajectory_);  // a throwing constructor runs no destructor
    throw;
  }
  WriteHeader(trajectory_, traj_cols);
  WriteHeader(mpc_, mpc_cols);
  for (auto [f, path] : {std::pair{trajectory_, &trajectory_path_}, std::pair{mpc_, &mpc_path_}}) {
    if (std::ferror(f) || std::fflush(f) != 0) {
      const int err = errno;
      std::fclose(trajectory_);
      std::fclose(mpc_);
      ThrowWriteError(*path, err);
    }
  }
  disturbed_bodies_ = DisturbedBodies(scenario_.config);
  // 32 characters per number is more than %.9g ever needs ("-1.23456789e-308" is 16).
  row_.assign((std::max(traj_cols.size(), mpc_cols.size()) + 4) * 32, '\0');
}

RunWriter::~RunWriter() {
  if (trajectory_) std::fclose(trajectory_);
  if (mpc_) std::fclose(mpc_);
}

void RunWriter::Put(double v) {
  if (!first_in_row_) row_[row_size_++] = ',';
  first_in_row_ = false;
  char* begin = row_.data() + row_size_;
  char* end = row_.data() + row_.size();
  if (std::isnan(v)) {
    // One spelling for every NaN (to_chars would print "-nan" for some).
    std::copy_n("nan", 3, begin);
    row_size_ += 3;
    return;
  }
  const auto res = std::to_chars(begin, end, v, std::chars_format::general, 9);
  row_size_ = static_cast<size_t>(res.ptr - row_.data());
}

void RunWriter::PutText(const char* s) {
  if (!first_in_row_) row_[row_size_++] = ',';
  first_in_row_ = false;
  while (*s && row_size_ + 1 < row_.size()) row_[row_size_++] = *s++;
}

void RunWriter::Fail(const std::string& path, int err, bool& file_failed) {
  file_failed = true;
  if (error_.empty()) error_ = WriteErrorMessage(path, err);
}

void RunWriter::ReportWriteError(const std::string& message) {
  if (error_.empty()) error_ = message;
}

void RunWriter::EndRow(std::FILE* file, const std::string& path, long& rows, bool& file_failed) {
  row_[row_size_++] = '\n';
  if (!file_failed) {
    // A whole row or an error: after a failure nothing more is written, so a row is never cut by
    // a later success.
    if (std::fwrite(row_.data(), 1, row_size_, file) == row_size_) {
      ++rows;
    } else {
      Fail(path, errno, file_failed);
    }
  }
  row_size_ = 0;
  first_in_row_ = true;
}

bool RunWriter::FlushFile(std::FILE* file, const std::string& path, bool& file_failed) {
  if (file_failed) return false;
  if (std::fflush(file) != 0 || std::ferror(file)) {
    Fail(path, errno, file_failed);
    return false;
  }
  return true;
}

void RunWriter::OnPlantStep(const PlantStepView& view) {
  if (!trajectory_) return;
  const Plant& plant = view.plant;
  const TeamState& x = plant.state();
  auto put3 = [this](const Vec3& v) {
    Put(v.x());
    Put(v.y());
    Put(v.z());
  };
  auto put_body = [&](const BodyState& b) {
    put3(b.p);
    Put(b.q.w());
    Put(b.q.x());
    Put(b.q.y());
    Put(b.q.z());
    put3(b.v);
    put3(b.w);
  };
  Put(plant.time());
  put_body(x[0]);
  put3(view.payload_reference.p);
  Put(view.payload_reference_yaw);
  const int R = plant.team().num_robots();
  for (int i = 1; i <= R; ++i) {
    put_body(x[Z(i)]);
    const RobotInput& a = plant.applied()[Z(i - 1)];
    for (int f = 0; f < kNumFeet; ++f) {
      Put(plant.contacts()[Z(i - 1)][Z(f)] ? 1.0 : 0.0);
      put3(plant.feet_W()[Z(i - 1)][Z(f)]);
      put3(a.f_W[Z(f)]);
    }
    put3(a.f_h);
    put3(a.tau_h);
  }
  for (int b : disturbed_bodies_) {
    put3(plant.disturbance_force_W()[Z(b)]);
    put3(plant.disturbance_torque_W()[Z(b)]);
  }
  if (const FullBodyStatus* fb = plant.full_body()) {
    for (const FullBodyRobotStatus& r : fb->robots) {
      for (size_t j = 0; j < r.q.size(); ++j) {
        Put(r.q[j]);
        Put(r.tau[j]);
      }
      Put(r.grasp_error);
      for (int f = 0; f < kNumFeet; ++f) Put(r.planned_contact[Z(f)] ? 1.0 : 0.0);
    }
  }
  Put(plant.friction_removed_window());
  Put(plant.swing_force_window());
  if (scenario_.config.payload_estimation.enabled) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const PayloadEstimate* e = view.payload_estimate;
    Put(e ? e->mass : nan);
    put3(e ? e->com_B : Vec3::Constant(nan));
    Put(e ? e->mass_std : nan);
  }
  if (scenario_.config.disturbance_observer.enabled) {
    const std::vector<Vec3>* d = view.external_force_estimate;
    const size_t bodies = Z(scenario_.config.team.num_robots() + 1);
    for (size_t b = 0; b < bodies; ++b) {
      put3(d && b < d->size() ? (*d)[b] : Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
    }
  }
  EndRow(trajectory_, trajectory_path_, trajectory_written_, trajectory_failed_);
  if (++rows_ % flush_every_ == 0) Flush();
}

void RunWriter::OnMpcStep(const MpcStepView& view) {
  if (!mpc_) return;
  const MpcStats& s = view.stats;
  Put(view.time);
  PutText(ToString(s.status));
  Put(static_cast<double>(s.iterations));
  Put(s.cost);
  Put(s.merit);
  Put(s.step_norm);
  Put(s.line_search_alpha);
  for (int k = 0; k < kFirstReleaseConstraintKinds; ++k) Put(s.max_violation[Z(k)]);
  Put(s.time_derivatives_ms);
  Put(s.time_qp_ms);
  Put(s.time_line_search_ms);
  Put(s.time_total_ms);
  Put(view.wall_ms);
  Put(s.used_previous_plan ? 1.0 : 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& feet : view.plan.next_touchdown) {
    for (const PlannedFoothold& td : feet) {
      Put(td.valid ? td.time : nan);
      Put(td.valid ? td.p_W.x() : nan);
      Put(td.valid ? td.p_W.y() : nan);
      Put(td.valid ? td.p_W.z() : nan);
    }
  }
  for (int k = kFirstReleaseConstraintKinds; k < kNumConstraintKinds; ++k) Put(s.max_violation[Z(k)]);
  Put(static_cast<double>(s.extra_iterations));
  PutText(s.over_tolerance == ConstraintKind::kCount ? "" : ToString(s.over_tolerance));
  Put(static_cast<double>(s.refinements));
  Put(static_cast<double>(s.proximal_solves));
  EndRow(mpc_, mpc_path_, mpc_written_, mpc_failed_);
}

void RunWriter::Flush() {
  if (trajectory_ && FlushFile(trajectory_, trajectory_path_, trajectory_failed_)) {
    trajectory_flushed_ = trajectory_written_;
  }
  if (mpc_ && FlushFile(mpc_, mpc_path_, mpc_failed_)) mpc_flushed_ = mpc_written_;
}

void RunWriter::Finish(const RunSummary& summary) {
  Flush();
  // Each file on its own: a full trajectory.csv does not make mpc.csv's rows uncertain.
  struct Output {
    std::FILE** file;
    const std::string* path;
    bool* failed;
  };
  for (const Output& o : {Output{&trajectory_, &trajectory_path_, &trajectory_failed_},
                          Output{&mpc_, &mpc_path_, &mpc_failed_}}) {
    if (!*o.file) continue;
    if (!*o.failed && !Sync(*o.file)) Fail(*o.path, errno, *o.failed);
    if (std::fclose(*o.file) != 0 && !*o.failed) Fail(*o.path, errno, *o.failed);
    *o.file = nullptr;
  }
  RunFiles files;
  files.trajectory_rows = write_rows_ ? trajectory_flushed_ : -1;
  files.mpc_rows = write_rows_ ? mpc_flushed_ : -1;
  files.io_error = error_;
  WriteTextFile(fs::path(run_dir_) / "summary.json", SummaryToJson(scenario_, summary, files));
}

namespace {

// Complete lines (ending in '\n') in a file, -1 when it cannot be read.
long CountLines(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return -1;
  long lines = 0;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    lines += std::count(buf, buf + in.gcount(), '\n');
  }
  return lines;
}

}  // namespace

// Why a run folder is not a finished run ("" when it is): summary.json missing, still "running"
// (the run was killed or is going on), "io_error", or rows in the CSVs other than it states.
std::string UnfinishedRunReason(const std::string& run_dir) {
  const fs::path dir(run_dir);
  const fs::path summary_path = dir / "summary.json";
  std::ifstream in(summary_path, std::ios::binary);
  if (!in) return "it has no summary.json (the run was killed, or is not a Caravan run folder)";
  Json summary;
  try {
    summary = Json::parse(in);
  } catch (const std::exception&) {
    return summary_path.string() + " is not valid JSON";
  }
  if (!summary.is_object()) return summary_path.string() + " is not a JSON object";
  auto text = [&summary](const char* key) {
    return summary.contains(key) && summary[key].is_string() ? summary[key].get<std::string>() : std::string();
  };
  const std::string outcome = text("outcome");
  if (outcome == "running") return "summary.json says the run is still running (it was killed, or is going on)";
  if (outcome == "io_error") return "the run stopped on a write error (" + text("io_error") + ")";
  // Folders written before summary.json stated its rows are taken as they are.
  if (!summary.contains("rows") || !summary["rows"].is_object()) return "";
  for (const auto& [key, file] : {std::pair{"trajectory", "trajectory.csv"}, std::pair{"mpc", "mpc.csv"}}) {
    if (!summary["rows"].contains(key) || !summary["rows"][key].is_number_integer()) continue;
    const long expected = summary["rows"][key].get<long>();
    const long lines = CountLines(dir / file);
    const long rows = lines > 0 ? lines - 1 : 0;  // less the header
    if (rows != expected) {
      return std::string(file) + " has " + std::to_string(rows) + " complete rows, summary.json says " +
             std::to_string(expected) + " (the file was cut or changed)";
    }
  }
  return "";
}

}  // namespace caravan
