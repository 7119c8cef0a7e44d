#include "caravan/mpc/mpc.hpp"

#include <algorithm>
#include <chrono>
#include <optional>
#include <cmath>
#include <stdexcept>

#include "caravan/ocp/references.hpp"
#include "caravan/qp/sparse_kkt.hpp"

namespace caravan {
namespace {
inline size_t Z(int i) { return static_cast<size_t>(i); }
using Clock = std::chrono::steady_clock;

// Finite, with every quaternion within Mpc::kQuaternionNormTolerance of unit norm.
bool StateValid(const TeamState& x) {
  for (const auto& b : x) {
    if (!b.p.allFinite() || !b.q.coeffs().allFinite() || !b.v.allFinite() || !b.w.allFinite()) return false;
    if (!(std::abs(b.q.norm() - 1.0) <= Mpc::kQuaternionNormTolerance)) return false;
  }
  return true;
}
}  // namespace

/// Everything the controller keeps between steps.
class MpcProblem {
 public:
  OcpProblem ocp;
  SqpSolver sqp;
  OcpIterate it;       ///< current iterate (the plan)
  OcpIterate backup;   ///< the shifted warm start, returned when a step fails
  std::vector<GaitSchedule> gaits;
  CommandSchedule commands;
  MpcSettings settings;
  PlanarPose anchor;   ///< payload reference at the last step time
  bool initialized = false;  ///< there is a warm start (false before the first Step and after Reset)
  bool stepped = false;      ///< a step was accepted: t_prev is its time (Reset keeps it)
  double t_prev = 0.0;
  TeamState measured;        ///< the accepted measurement, quaternions normalized
  std::vector<ContactFlags> samples;  ///< scratch for gait sampling
  std::optional<VelocityCommand> pending_command;  ///< SetCommand, applied at the next Step
  std::optional<Terrain> pending_terrain;          ///< SetTerrain, moved in at the next Step
  PayloadDescription nominal_payload;  ///< the constructor's payload
  PayloadDescription payload;          ///< scratch of SetPayload's model (same shapes: no allocation)
  Vec3 com_B = Vec3::Zero();           ///< c of the model in use [m]
  struct PayloadChange {
    double mass;
    Vec3 com_B;
  };
  std::optional<PayloadChange> pending_payload;  ///< SetPayload, applied at the next Step
  std::vector<Vec3> pending_forces;  ///< SetExternalForces' forces (R+1, allocated once)
  bool forces_pending = false;
};

std::string MpcSettings::Validate() const {
  if (auto e = ocp.Validate(); !e.empty()) return e;
  if (auto e = sqp.Validate(); !e.empty()) return e;
  if (!(reinit_position > 0.0)) return "mpc.reinit_position must be positive (+inf disables re-initialization)";
  if (!(reinit_angle > 0.0)) return "mpc.reinit_angle must be positive (+inf disables re-initialization)";
  return {};
}

const TeamInput& MpcPlan::InputAt(double time) const {
  const int N = static_cast<int>(u.size());
  int k = dt > 0.0 ? static_cast<int>(std::floor((time - t0) / dt + 1e-9)) : 0;
  k = std::clamp(k, 0, N - 1);
  return u[Z(k)];
}

Mpc::Mpc(TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, CommandSchedule commands,
         MpcSettings settings)
    : problem_(std::make_unique<MpcProblem>()) {
  if (auto e = ValidateTeam(team); !e.empty()) throw std::invalid_argument(e);
  if (auto e = settings.Validate(); !e.empty()) throw std::invalid_argument(e);
  if (static_cast<int>(gaits.size()) != team.num_robots()) {
    throw std::invalid_argument("one gait schedule per robot is needed (got " + std::to_string(gaits.size()) +
                                " for " + std::to_string(team.num_robots()) + " robots)");
  }
  MpcProblem& p = *problem_;
  p.gaits = std::move(gaits);
  for (GaitSchedule& g : p.gaits) g.Reserve(g.segments().size() + 4);  // run-time changes reuse this
  p.commands = std::move(commands);
  p.settings = settings;
  p.nominal_payload = team.payload;
  p.payload = team.payload;
  // Sized once, so that SetExternalForces never allocates; zeros add nothing to the model.
  if (team.external_force_W.empty()) team.external_force_W.assign(Z(team.num_robots() + 1), Vec3::Zero());
  p.pending_forces = team.external_force_W;
  p.ocp.Setup(team, terrain, settings.ocp);
  p.sqp.Setup(p.ocp, settings.sqp);
  p.ocp.AllocateIterate(p.it);
  p.ocp.AllocateIterate(p.backup);
  p.samples.resize(Z(settings.ocp.horizon + 2));
  p.measured.assign(Z(team.num_robots() + 1), BodyState{});
  p.commands.reserve(std::max<size_t>(p.commands.size(), 1));
  const int N = settings.ocp.horizon, R = team.num_robots();
  plan_.x.assign(Z(N + 1), TeamState(Z(R + 1)));
  plan_.u.assign(Z(N), TeamInput(Z(R)));
  plan_.contacts.assign(Z(N + 1), TeamContacts(Z(R)));
  plan_.feet_W.assign(Z(N + 1), std::vector<std::array<Vec3, kNumFeet>>(Z(R)));
  plan_.next_touchdown.assign(Z(R), {});
  plan_.payload_reference.assign(Z(N + 1), BodyState{});
}

Mpc::~Mpc() = default;

void Mpc::SetCommand(const VelocityCommand& command) { problem_->pending_command = command; }

void Mpc::ChangeGait(int robot, const Gait& gait, double time) {
  MpcProblem& p = *problem_;
  if (robot < 1 || robot > static_cast<int>(p.gaits.size())) {
    throw std::invalid_argument("ChangeGait: robot " + std::to_string(robot) + " does not exist (the team has " +
                                std::to_string(p.gaits.size()) + " robots, numbered from 1)");
  }
  GaitSchedule& schedule = p.gaits[Z(robot - 1)];
  // Keep the schedule bounded: segments that ended before the previous step's first sample are
  // never queried again (later queries, Last* included, are unchanged by the drop).
  if (p.stepped) schedule.DropSegmentsBefore(p.t_prev - 2.0 * p.settings.ocp.dt);
  schedule.ChangeGait(time, gait);
}

void Mpc::SetTerrain(Terrain terrain) {
  terrain.Validate();
  problem_->pending_terrain = std::move(terrain);
}

void Mpc::SetPayload(double mass, const Vec3& com_B) {
  MpcProblem& p = *problem_;
  if (!(mass > 0.0) || !std::isfinite(mass)) {
    throw std::invalid_argument("SetPayload: the payload mass must be positive and finite (got " + std::to_string(mass) +
                                " kg)");
  }
  const double limit = kMaxPayloadComOffset * p.nominal_payload.size.maxCoeff();
  if (!com_B.allFinite() || !(com_B.norm() <= limit)) {
    throw std::invalid_argument("SetPayload: the CoM offset must be finite and at most " + std::to_string(limit) +
                                " m (half the payload's largest extent) from the payload frame's origin (got " +
                                std::to_string(com_B.norm()) + " m)");
  }
  p.pending_payload = MpcProblem::PayloadChange{mass, com_B};
}

void Mpc::SetExternalForces(const std::vector<Vec3>& force_W) {
  MpcProblem& p = *problem_;
  if (force_W.size() != p.pending_forces.size()) {
    throw std::invalid_argument("SetExternalForces: " + std::to_string(p.pending_forces.size()) +
                                " forces are needed (the payload, then each robot), got " +
                                std::to_string(force_W.size()));
  }
  for (size_t b = 0; b < force_W.size(); ++b) {
    if (!force_W[b].allFinite()) {
      throw std::invalid_argument("SetExternalForces: the force on body " + std::to_string(b) +
                                  " (0: the payload) is not finite");
    }
  }
  std::copy(force_W.begin(), force_W.end(), p.pending_forces.begin());
  p.forces_pending = true;
}

const std::vector<Vec3>& Mpc::external_forces() const { return problem_->ocp.team().external_force_W; }

double Mpc::payload_mass() const { return problem_->ocp.team().payload.mass; }
const Vec3& Mpc::payload_com() const { return problem_->com_B; }

void Mpc::Reset() {
  MpcProblem& p = *problem_;
  p.initialized = false;
  // The merit weight nu and the QP back-end's state carry over between steps: start them afresh,
  // as the constructor does, so that the next Step is the same as a new controller's first.
  p.sqp = SqpSolver{};
  p.sqp.Setup(p.ocp, p.settings.sqp);
}

const GaitSchedule& Mpc::gait(int robot) const { return problem_->gaits.at(Z(robot - 1)); }

const TeamDescription& Mpc::team() const { return problem_->ocp.team(); }
const Terrain& Mpc::terrain() const { return problem_->ocp.terrain(); }
const MpcSettings& Mpc::settings() const { return problem_->settings; }
const OcpIterate& Mpc::warm_start() const { return problem_->backup; }
const OcpQp& Mpc::last_qp() const { return problem_->sqp.qp(); }

std::string Mpc::ExportCurrentQp(const std::string& prefix) const {
  MpcProblem& p = *problem_;
  OcpQp qp;
  qp.Resize(p.ocp.dims());
  p.ocp.Linearize(p.it, qp);
  return ExportQpMatrixMarket(qp, prefix);
}

namespace {

// The weight robot i (1-based) stands on: its own and its share of the payload's [N].
double StanceLoad(const TeamDescription& team, int i) {
  const double g = -team.gravity.z();
  return team.robots[Z(i - 1)].mass * g + team.payload.mass * g / team.num_robots();
}

// Cold start: every stage at the measured state, forces carrying the weights, landings at the
// reference footholds.
void ColdStart(MpcProblem& p, const TeamState& measured) {
  const TeamDescription& team = p.ocp.team();
  const int N = p.ocp.horizon(), R = team.num_robots();
  const double g = -team.gravity.z();
  for (int k = 0; k <= N; ++k) p.it.x[Z(k)] = measured;
  for (int k = 0; k < N; ++k) {
    for (int i = 1; i <= R; ++i) {
      RobotOcpInput& u = p.it.u[Z(k)][Z(i - 1)];
      const double share = team.payload.mass * g / R;
      u.f_h = Vec3(0.0, 0.0, -share);
      u.tau_h.setZero();
      const ContactFlags& s = p.ocp.contacts()[Z(k)][Z(i - 1)];
      int n_stance = 0;
      for (bool b : s) n_stance += b ? 1 : 0;
      for (int f = 0; f < kNumFeet; ++f) {
        u.f_W[Z(f)] = (s[Z(f)] && n_stance > 0) ? Vec3(0, 0, StanceLoad(team, i) / n_stance) : Vec3::Zero();
        u.land_W[Z(f)] = p.ocp.references()[Z(k + 1)].foothold[Z(i - 1)][Z(f)].head<2>();
      }
    }
  }
}

// The stages a shift filled by holding the old last one (k >= N - shift): their contact flags are new
// (the old plan never saw them), so each robot's held foot forces are redistributed over the feet in
// stance at k, equally (their sum, which carries the weights, kept), and the landings start at the
// reference footholds, as in a cold start (a held stage with no upward force, e.g. a pronk's flight,
// gives the feet the cold start's weight share instead). Hand wrenches stay held. Without this a foot that enters
// stance in the new tail starts at zero force and the next QP step there is the whole weight share
// (measured on the trot: 150-375 N per step at stages 11-14, which stiff penalties such as the
// actuator limits turn into runaway iterates).
void WarmStartTail(MpcProblem& p, int shift) {
  const TeamDescription& team = p.ocp.team();
  const int N = p.ocp.horizon(), R = team.num_robots();
  for (int k = std::max(0, N - shift); k < N; ++k) {
    for (int i = 0; i < R; ++i) {
      RobotOcpInput& u = p.it.u[Z(k)][Z(i)];
      const ContactFlags& s = p.ocp.contacts()[Z(k)][Z(i)];
      int n_stance = 0;
      Vec3 total = Vec3::Zero();
      for (int f = 0; f < kNumFeet; ++f) {
        n_stance += s[Z(f)] ? 1 : 0;
        total += u.f_W[Z(f)];
      }
      if (!(total.z() > 0.0)) total = Vec3(0.0, 0.0, StanceLoad(team, i + 1));
      for (int f = 0; f < kNumFeet; ++f) {
        u.f_W[Z(f)] = (s[Z(f)] && n_stance > 0) ? Vec3(total / n_stance) : Vec3::Zero();
        u.land_W[Z(f)] = p.ocp.references()[Z(k + 1)].foothold[Z(i)][Z(f)].head<2>();
      }
    }
  }
}

// Shift the plan by `shift` stages (the warm start of real-time iteration); beyond the horizon
// every stage holds the last one.
void Shift(MpcProblem& p, int shift) {
  const int N = p.ocp.horizon();
  if (shift <= 0) return;
  shift = std::min(shift, N);
  for (int k = 0; k <= N; ++k) {
    const int src = std::min(k + shift, N);
    if (src != k) p.it.x[Z(k)] = p.it.x[Z(src)];
  }
  for (int k = 0; k < N; ++k) {
    const int src = std::min(k + shift, N - 1);
    if (src != k) p.it.u[Z(k)] = p.it.u[Z(src)];
  }
}

// The number of shooting intervals in `elapsed` >= 0 seconds, saturated (no overflow on long gaps).
int Intervals(double elapsed, double dt, int horizon) {
  const double n = elapsed / dt;
  return n >= horizon ? horizon : static_cast<int>(std::lround(n));
}

}  // namespace

const MpcPlan& Mpc::Step(double time, const TeamState& measured,
                         const std::vector<std::array<Vec3, kNumFeet>>& measured_feet_W) {
  const auto t_start = Clock::now();
  MpcProblem& p = *problem_;
  OcpProblem& ocp = p.ocp;
  const TeamDescription& team = ocp.team();
  const OcpSettings& os = p.settings.ocp;
  const int N = os.horizon, R = team.num_robots();
  stats_ = MpcStats{};

  // Arguments. A rejected call returns before anything is changed.
  if (!std::isfinite(time) || (p.stepped && time < p.t_prev)) {
    stats_.status = SqpStatus::kInvalidTime;
    stats_.used_previous_plan = true;
    return plan_;
  }
  bool feet_ok = static_cast<int>(measured_feet_W.size()) == R;
  for (const auto& feet : measured_feet_W) {
    for (const auto& f : feet) feet_ok = feet_ok && f.allFinite();
  }
  if (static_cast<int>(measured.size()) != R + 1 || !StateValid(measured) || !feet_ok) {
    stats_.status = SqpStatus::kInvalidInput;
    stats_.used_previous_plan = true;
    return plan_;
  }
  p.measured = measured;  // same size: no allocation
  // Near-unit quaternions are normalized; unit ones (to rounding) are used as they are, so that
  // normalizing is idempotent and a unit measurement is x_0 bit for bit.
  for (BodyState& b : p.measured) {
    if (std::abs(b.q.squaredNorm() - 1.0) > 1e-14) b.q.normalize();
  }
  // SetPayload: a new mass (inertia scaled with it) and CoM offset. The warm start's payload states
  // move to the new CoM with it, so that its prediction of the measurement stays as good as it was.
  if (p.pending_payload) {
    const MpcProblem::PayloadChange change = *p.pending_payload;
    p.pending_payload.reset();
    const PayloadDescription& nominal = p.nominal_payload;
    p.payload.mass = change.mass;
    p.payload.inertia = nominal.inertia * (change.mass / nominal.mass);  // I^0 scaled with m^0
    for (size_t i = 0; i < nominal.handles.size(); ++i) {
      p.payload.handles[i].p_B0 = nominal.handles[i].p_B0 - change.com_B;  // handles from the CoM
    }
    ocp.SetPayload(p.payload);
    const Vec3 d = change.com_B - p.com_B;
    if (p.initialized && d != Vec3::Zero()) {
      for (TeamState& xk : p.it.x) xk[0] = BodyPointState(xk[0], d);
    }
    p.com_B = change.com_B;
  }
  if (p.forces_pending) {
    ocp.SetExternalForces(p.pending_forces);
    p.forces_pending = false;
  }
  // The measured payload frame origin O to the model's CoM.
  if (p.com_B != Vec3::Zero()) p.measured[0] = BodyPointState(p.measured[0], p.com_B);
  const TeamState& m = p.measured;

  // Run-time changes since the last step.
  if (p.pending_terrain) {
    ocp.SetTerrain(std::move(*p.pending_terrain));
    p.pending_terrain.reset();
  }
  // Contact schedule s_{k,f} on the MPC grid, and the flags just before stage 0.
  for (int i = 0; i < R; ++i) {
    p.gaits[Z(i)].Sample(time - os.dt, os.dt, N + 2, p.samples);
    ocp.contacts_before()[Z(i)] = p.samples[0];
    for (int k = 0; k <= N; ++k) ocp.contacts()[Z(k)][Z(i)] = p.samples[Z(k + 1)];
  }

  // Warm start: the previous plan shifted by the elapsed number of shooting intervals. Its stage 0
  // is then the previous plan's prediction of the measurement; far from it, the warm start is
  // dropped for a cold start (its QPs would linearize too far from the solution and fail).
  const bool first = !p.initialized;
  int shift = 0;
  if (!first) {
    shift = Intervals(time - p.t_prev, os.dt, N);
    Shift(p, shift);
    for (int b = 0; b <= R; ++b) {
      const BodyState& predicted = p.it.x[0][Z(b)];
      stats_.prediction_error_position =
          std::max(stats_.prediction_error_position, (m[Z(b)].p - predicted.p).norm());
      stats_.prediction_error_angle =
          std::max(stats_.prediction_error_angle, m[Z(b)].q.angularDistance(predicted.q));  // sign-invariant
    }
    // Written so that a NaN prediction (a diverged plan) also re-initializes.
    stats_.reinitialized = !(stats_.prediction_error_position <= p.settings.reinit_position &&
                             stats_.prediction_error_angle <= p.settings.reinit_angle);
  }
  const bool cold = first || stats_.reinitialized;

  // Payload reference: advance the anchor by the command, keep it on a leash to the measurement.
  if (cold) {
    p.anchor.xy = m[0].p.head<2>();
    p.anchor.yaw = Yaw(m[0].q);
  } else if (time > p.t_prev) {
    p.anchor = IntegrateCommand(p.anchor, CommandAt(p.commands, p.t_prev), time - p.t_prev);
  }
  // SetCommand: the anchor ran with the old command up to this step; the new one holds from here on.
  if (p.pending_command) {
    p.commands.clear();  // keeps its capacity: no allocation
    p.commands.push_back(CommandSegment{-std::numeric_limits<double>::infinity(), *p.pending_command});
    p.pending_command.reset();
  }
  if (os.reference_leash > 0.0) {
    const Vec2 d = p.anchor.xy - m[0].p.head<2>();
    if (d.norm() > os.reference_leash) p.anchor.xy = m[0].p.head<2>() + d.normalized() * os.reference_leash;
  }
  ComputeReferences(team, ocp.terrain(), os, p.commands, time, p.anchor, ocp.references());
  // Capture-point footholds: each stage's velocity error from the measurement (k = 0, a cold start,
  // or use_plan off) or from the shifted warm start's prediction.
  if (os.capture_point.gain > 0.0) {
    for (int k = 0; k <= N; ++k) {
      const TeamState& xk = (cold || k == 0 || !os.capture_point.use_plan) ? m : p.it.x[Z(k)];
      ShiftFootholdsToCapturePoint(team, ocp.terrain(), os.capture_point, xk, ocp.references()[Z(k)]);
    }
  }

  if (cold) {
    ColdStart(p, m);
  } else if (p.settings.warm_start_tail) {
    WarmStartTail(p, shift);
  }
  // (1b) with the measured quaternions' signs aligned to the warm start (paper §IV-A).
  for (int b = 0; b <= R; ++b) {
    BodyState mb = m[Z(b)];
    if ((QuatToWxyz(p.it.x[0][Z(b)].q) - QuatToWxyz(mb.q)).squaredNorm() >
        (QuatToWxyz(p.it.x[0][Z(b)].q) + QuatToWxyz(mb.q)).squaredNorm()) {
      mb.q.coeffs() = -mb.q.coeffs();
    }
    p.it.x[0][Z(b)] = mb;
  }
  // p_{-1,f}: the measured feet.
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) p.it.feet[0][Z(i)][Z(f)] = measured_feet_W[Z(i)][Z(f)].head<2>();
  }
  ocp.RollOutFeet(p.it);
  p.backup = p.it;  // no allocation: same shapes

  const int iters = cold ? p.settings.sqp.max_iterations_first : p.settings.sqp.max_iterations;
  const SqpStats s = p.sqp.Solve(ocp, p.it, iters, cold ? p.settings.sqp.first_line_search : p.settings.sqp.rti_line_search);
  stats_.status = s.status;
  stats_.iterations = s.iterations;
  stats_.cost = s.cost;
  stats_.merit = s.merit;
  stats_.step_norm = s.step_norm;
  stats_.line_search_alpha = s.alpha;
  stats_.time_derivatives_ms = s.time_derivatives_ms;
  stats_.time_qp_ms = s.time_qp_ms;
  stats_.time_line_search_ms = s.time_line_search_ms;
  stats_.qp_dense_fallbacks = s.qp_dense_fallbacks;
  stats_.extra_iterations = s.extra_iterations;
  stats_.refinements = s.refinements;
  stats_.proximal_solves = s.proximal_solves;
  stats_.max_violation = s.max_violation;
  stats_.over_tolerance = s.over_tolerance;
  if (s.status == SqpStatus::kQpFailed || s.status == SqpStatus::kNonFinite) {
    p.it = p.backup;
    stats_.used_previous_plan = true;
    ocp.Violations(p.it, stats_.max_violation.data());
    stats_.over_tolerance = p.settings.sqp.tolerance.FirstExceeded(stats_.max_violation);
    stats_.cost = ocp.Cost(p.it);  // of the returned (previous) plan
  }
  p.initialized = true;
  p.stepped = true;
  p.t_prev = time;

  // The plan.
  plan_.t0 = time;
  plan_.dt = os.dt;
  for (int k = 0; k <= N; ++k) {
    plan_.x[Z(k)] = p.it.x[Z(k)];
    plan_.contacts[Z(k)] = ocp.contacts()[Z(k)];
    plan_.payload_reference[Z(k)] = ocp.references()[Z(k)].x[0];
    for (int i = 0; i < R; ++i) {
      for (int f = 0; f < kNumFeet; ++f) plan_.feet_W[Z(k)][Z(i)][Z(f)] = ocp.FootWorld(p.it.feet[Z(k)][Z(i)][Z(f)]);
    }
    if (k < N) ocp.PaperInput(p.it, k, plan_.u[Z(k)]);
  }
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) {
      PlannedFoothold& td = plan_.next_touchdown[Z(i)][Z(f)];
      td = PlannedFoothold{};
      for (int k = 0; k < N; ++k) {
        if (!ocp.contacts()[Z(k)][Z(i)][Z(f)] && ocp.contacts()[Z(k + 1)][Z(i)][Z(f)]) {
          td.valid = true;
          td.time = time + (k + 1) * os.dt;
          td.p_W = plan_.feet_W[Z(k + 1)][Z(i)][Z(f)];
          break;
        }
      }
      // A swing foot whose touchdown lies beyond the horizon: its planned landing input.
      if (!td.valid && !ocp.contacts()[Z(N)][Z(i)][Z(f)]) {
        td.p_W = ocp.FootWorld(p.it.u[Z(N - 1)][Z(i)].land_W[Z(f)]);
      }
    }
  }
  stats_.time_total_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_start).count();
  return plan_;
}

}  // namespace caravan
