// The full-body plant: MuJoCo plus one whole-body controller per robot (see mujoco_plant.hpp).
#include "caravan/sim/mujoco_plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "mujoco_internal.hpp"

namespace caravan {
namespace {

inline size_t Z(int i) { return static_cast<size_t>(i); }
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class LegMode { kStance, kSwing };

struct FootIds {
  int site = -1;
  double radius = 0.0;
  std::array<int, 3> dof{};   // hip, thigh, calf
  std::array<int, 3> qadr{};
  std::array<int, 3> act{};
};

struct RobotIds {
  int trunk_body = -1;
  int root_qadr = 0, root_dof = 0;
  Vec3 com_T = Vec3::Zero();
  std::array<FootIds, kNumFeet> feet{};
  std::vector<int> arm_dof, arm_qadr, arm_act;
  std::vector<double> arm_q_nominal;
  int hand_site = -1;
  int weld = -1;
  std::vector<int> all_act;  // joint order of FullBodyRobotStatus (legs, then arm)
  std::vector<int> all_dof;
  std::vector<int> all_qadr;
};

}  // namespace

struct MujocoPlant::Impl {
  CompiledModel cm;
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int ground_geom = -1;
  int payload_body = -1, payload_qadr = 0, payload_dof = 0;
  std::vector<RobotIds> robots;
  std::vector<int> geom_robot, geom_foot;  // [geom] -> robot index (0-based) / foot, -1 if not a foot
  std::vector<ContactFlags> measured;      // [robot-1]
  std::vector<std::array<bool, kNumFeet>> prev_planned;
  std::vector<mjtNum> jacp, jacr, efc_scratch, qfrc_scratch;
  int warnings_at_reset = 0;

  int Warnings() const {
    int n = 0;
    for (int w = 0; w < mjNWARNING; ++w) n += d->warning[w].number;
    return n;
  }
};

namespace {

int Id(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::runtime_error("the team model has no " + name);
  return id;
}

int ActuatorOfJoint(const mjModel* m, int joint) {
  for (int a = 0; a < m->nu; ++a) {
    if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == joint) return a;
  }
  return -1;
}

JointGroup GroupOf(const std::string& name) {
  if (name.find("_hip_joint") != std::string::npos) return JointGroup::kHip;
  if (name.find("_thigh_joint") != std::string::npos) return JointGroup::kThigh;
  if (name.find("_calf_joint") != std::string::npos) return JointGroup::kCalf;
  return JointGroup::kArm;
}

}  // namespace

MujocoPlant::MujocoPlant(const SimulationConfig& config, std::vector<GaitSchedule> gaits, PlantSettings settings)
    : Plant(PlantTeam(config), config.terrain, std::move(gaits), settings, config.disturbances),
      model_(BuildFullBodyModel(config)),
      fb_(config.full_body),
      impl_(std::make_unique<Impl>()) {
  if (auto e = fb_.Validate(); !e.empty()) throw std::invalid_argument(e);
  Impl& s = *impl_;
  s.cm = CompileMjcf(model_.xml, model_.height_field);
  s.m = s.cm.model.get();
  s.d = s.cm.data.get();
  const mjModel* m = s.m;
  s.ground_geom = Id(m, mjOBJ_GEOM, "ground");
  s.payload_body = Id(m, mjOBJ_BODY, "payload");
  const int pj = Id(m, mjOBJ_JOINT, "payload/root");
  s.payload_qadr = m->jnt_qposadr[pj];
  s.payload_dof = m->jnt_dofadr[pj];
  s.geom_robot.assign(Z(m->ngeom), -1);
  s.geom_foot.assign(Z(m->ngeom), -1);
  const int R = team_.num_robots();
  status_.robots.resize(Z(R));
  for (int i = 1; i <= R; ++i) {
    const FullBodyRobotInfo& info = model_.robots[Z(i - 1)];
    const std::string prefix = RobotPrefix(i);
    RobotIds ids;
    const int root = Id(m, mjOBJ_JOINT, prefix + "root");
    ids.root_qadr = m->jnt_qposadr[root];
    ids.root_dof = m->jnt_dofadr[root];
    ids.trunk_body = m->jnt_bodyid[root];
    ids.com_T = info.details.com_T;
    FullBodyRobotStatus& st = status_.robots[Z(i - 1)];
    const auto add_joint = [&](const std::string& name) {
      const int j = Id(m, mjOBJ_JOINT, name);
      const int a = ActuatorOfJoint(m, j);
      if (a < 0) throw std::runtime_error("the team model's joint " + name + " has no actuator");
      ids.all_act.push_back(a);
      ids.all_dof.push_back(m->jnt_dofadr[j]);
      ids.all_qadr.push_back(m->jnt_qposadr[j]);
      st.joint_names.emplace_back(name.begin() + static_cast<std::ptrdiff_t>(prefix.size()), name.end());
      st.joint_group.push_back(GroupOf(name));
      st.tau_limit.push_back(m->actuator_ctrlrange[2 * a + 1]);
    };
    for (int f = 0; f < kNumFeet; ++f) {
      FootIds& ft = ids.feet[Z(f)];
      ft.site = Id(m, mjOBJ_SITE, prefix + "foot_" + kFootNames[Z(f)]);
      ft.radius = info.foot_radius[Z(f)];
      for (int k = 0; k < 3; ++k) {
        add_joint(info.leg_joints[Z(3 * f + k)]);
        ft.dof[Z(k)] = ids.all_dof.back();
        ft.qadr[Z(k)] = ids.all_qadr.back();
        ft.act[Z(k)] = ids.all_act.back();
      }
      // Every geom of the foot's body touches the ground as the foot.
      const int body = m->site_bodyid[ft.site];
      for (int g = 0; g < m->ngeom; ++g) {
        if (m->geom_bodyid[g] == body) {
          s.geom_robot[Z(g)] = i - 1;
          s.geom_foot[Z(g)] = f;
        }
      }
    }
    for (const std::string& name : info.arm_joints) {
      add_joint(name);
      ids.arm_dof.push_back(ids.all_dof.back());
      ids.arm_qadr.push_back(ids.all_qadr.back());
      ids.arm_act.push_back(ids.all_act.back());
      ids.arm_q_nominal.push_back(model_.initial_qpos[Z(ids.all_qadr.back())]);
    }
    ids.hand_site = Id(m, mjOBJ_SITE, prefix + "hand");
    ids.weld = Id(m, mjOBJ_EQUALITY, prefix + "grasp");
    const size_t nj = st.joint_names.size();
    st.q.assign(nj, 0.0);
    st.qd.assign(nj, 0.0);
    st.tau.assign(nj, 0.0);
    s.robots.push_back(std::move(ids));
  }
  s.measured.assign(Z(R), ContactFlags{});
  s.prev_planned.assign(Z(R), {});
  s.jacp.assign(Z(3 * m->nv), 0.0);
  s.jacr.assign(Z(3 * m->nv), 0.0);
  s.efc_scratch.assign(Z(std::max(m->njmax, 1)), 0.0);
  s.qfrc_scratch.assign(Z(m->nv), 0.0);
}

MujocoPlant::~MujocoPlant() = default;

void MujocoPlant::Reset(const TeamState& x, const std::vector<std::array<Vec3, kNumFeet>>& feet_W) {
  ResetCommon(x, feet_W);
  Impl& s = *impl_;
  mj_resetDataKeyframe(s.m, s.d, 0);
  mj_forward(s.m, s.d);
  s.warnings_at_reset = s.Warnings();
  status_.simulator_warnings = 0;
  for (FullBodyRobotStatus& st : status_.robots) {
    st.saturated_steps = {};
    st.slip_distance = 0.0;
    st.max_grasp_force = st.max_grasp_torque = 0.0;
    st.early_touchdowns = st.late_touchdowns = 0;
    std::fill(st.tau.begin(), st.tau.end(), 0.0);
  }
  Measure(false);
  const double t = time();
  const int R = team_.num_robots();
  for (int i = 0; i < R; ++i) {
    const ContactFlags planned = gaits_[Z(i)].ContactsAt(t);
    for (int f = 0; f < kNumFeet; ++f) {
      PlantFoot& ft = feet_[Z(i)][Z(f)];
      ft = PlantFoot{};
      ft.p_W = feet_W_[Z(i)][Z(f)];
      ft.contact = planned[Z(f)];  // stance mode
      ft.liftoff_p_W = ft.p_W;
      const double lo = gaits_[Z(i)].LastLiftoff(f, t);
      ft.liftoff_time = std::isfinite(lo) ? lo : t;
      ft.touchdown_time = gaits_[Z(i)].NextTouchdown(f, t);
      s.prev_planned[Z(i)][Z(f)] = planned[Z(f)];
    }
  }
}

void MujocoPlant::Measure(bool count_slip) {
  Impl& s = *impl_;
  const mjData* d = s.d;
  const int R = team_.num_robots();
  for (auto& c : s.measured) c = ContactFlags{};
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const int other = con.geom1 == s.ground_geom ? con.geom2 : (con.geom2 == s.ground_geom ? con.geom1 : -1);
    if (other < 0 || s.geom_foot[Z(other)] < 0) continue;
    bool& flag = s.measured[Z(s.geom_robot[Z(other)])][Z(s.geom_foot[Z(other)])];
    if (!flag && count_slip) {
      // Slip: the tangential speed of the foot's material point at the contact (rolling is not slip).
      mj_jac(s.m, d, s.jacp.data(), nullptr, con.pos, s.m->geom_bodyid[other]);
      const int nv = s.m->nv;
      Vec3 v = Vec3::Zero();
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < nv; ++k) v[r] += s.jacp[Z(r * nv + k)] * d->qvel[k];
      }
      const Vec3 n(con.frame[0], con.frame[1], con.frame[2]);
      const double slip = (v - v.dot(n) * n).norm();
      if (std::isfinite(slip)) status_.robots[Z(s.geom_robot[Z(other)])].slip_distance += slip * h_;
    }
    flag = true;
  }
  const bool diverged = s.Warnings() > s.warnings_at_reset && d->warning[mjWARN_BADQACC].number > 0;
  // The payload's free body (its inertial frame is its body frame).
  {
    BodyState& b = x_[0];
    b.p = MjVec3(d->qpos + s.payload_qadr);
    b.q = MjQuat(d->qpos + s.payload_qadr + 3).normalized();
    b.v = MjVec3(d->qvel + s.payload_dof);
    b.w = MjVec3(d->qvel + s.payload_dof + 3);  // free joints: angular velocity in the body frame
  }
  TerrainPoint tp;
  for (int i = 1; i <= R; ++i) {
    const RobotIds& ids = s.robots[Z(i - 1)];
    BodyState& b = x_[Z(i)];
    const Vec3 p_T = MjVec3(d->qpos + ids.root_qadr);
    b.q = MjQuat(d->qpos + ids.root_qadr + 3).normalized();
    const Vec3 v_T = MjVec3(d->qvel + ids.root_dof);
    b.w = MjVec3(d->qvel + ids.root_dof + 3);
    const Vec3 c_W = b.q * ids.com_T;
    b.p = p_T + c_W;
    b.v = v_T + b.q * b.w.cross(ids.com_T);
    FullBodyRobotStatus& st = status_.robots[Z(i - 1)];
    for (size_t j = 0; j < ids.all_qadr.size(); ++j) {
      st.q[j] = d->qpos[ids.all_qadr[j]];
      st.qd[j] = d->qvel[ids.all_dof[j]];
    }
    for (int f = 0; f < kNumFeet; ++f) {
      const FootIds& ft = ids.feet[Z(f)];
      const Vec3 centre = MjVec3(d->site_xpos + 3 * ft.site);
      Vec3 n = Vec3::UnitZ();
      if (centre.head<2>().allFinite()) {
        terrain_.height->Evaluate(centre.x(), centre.y(), tp);
        n = tp.normal;
      }
      feet_W_[Z(i - 1)][Z(f)] = centre - ft.radius * n;
      contacts_[Z(i - 1)][Z(f)] = s.measured[Z(i - 1)][Z(f)];
    }
  }
  if (diverged) {
    // MuJoCo reset its data after a diverged step: report a non-finite state rather than the reset one.
    for (BodyState& b : x_) b.p = Vec3::Constant(kNaN);
  }
}

void MujocoPlant::UpdateLegModes() {
  Impl& s = *impl_;
  const double t = time();
  const int R = team_.num_robots();
  for (int i = 0; i < R; ++i) {
    const GaitSchedule& gait = gaits_[Z(i)];
    const ContactFlags planned = gait.ContactsAt(t);
    FullBodyRobotStatus& st = status_.robots[Z(i)];
    st.planned_contact = planned;

    for (int f = 0; f < kNumFeet; ++f) {
      PlantFoot& ft = feet_[Z(i)][Z(f)];
      const bool p = planned[Z(f)];
      const bool was = s.prev_planned[Z(i)][Z(f)];
      const Vec3& foot = feet_W_[Z(i)][Z(f)];
      if (ft.contact && was && !p) {
        // Planned lift-off.
        ft.contact = false;
        ft.liftoff_p_W = foot;
        ft.liftoff_time = t;
      }
      if (!ft.contact) {
        if (!p) ft.touchdown_time = gait.NextTouchdown(f, t);
        const double span = ft.touchdown_time - ft.liftoff_time;
        const double progress = (std::isfinite(span) && span > 0.0) ? (t - ft.liftoff_time) / span : 1.0;
        if (s.measured[Z(i)][Z(f)] && (p || progress >= fb_.early_contact_progress)) {
          ft.contact = true;
          ft.p_W = foot;
          ++landings_;
          if (!ft.has_target) ++fallback_landings_;
          ft.last_landing_fallback = !ft.has_target;
          if (!p) ++st.early_touchdowns;
          if (p && t > ft.touchdown_time + 2.0 * h_) ++st.late_touchdowns;
          ft.has_target = false;
        }
      }
      s.prev_planned[Z(i)][Z(f)] = p;

    }
  }
}

void MujocoPlant::ApplyInputs(const TeamInput& u) {
  Impl& s = *impl_;
  const mjModel* m = s.m;
  mjData* d = s.d;
  const int R = team_.num_robots();
  const int nv = m->nv;
  UpdateLegModes();
  UpdateDisturbances();
  mju_zero(d->qfrc_applied, nv);
  for (int b = 0; b <= R; ++b) {
    const Vec3& F = extra_force_W_[Z(b)];
    const Vec3& T = extra_torque_W_[Z(b)];
    if (F.isZero(0.0) && T.isZero(0.0)) continue;
    const int body = b == 0 ? s.payload_body : s.robots[Z(b - 1)].trunk_body;
    mjtNum force[3] = {F.x(), F.y(), F.z()}, torque[3] = {T.x(), T.y(), T.z()};
    mjtNum point[3] = {x_[Z(b)].p.x(), x_[Z(b)].p.y(), x_[Z(b)].p.z()};  // the lumped CoM
    mj_applyFT(m, d, force, torque, point, body, d->qfrc_applied);
  }
  const double t = time();
  for (int i = 1; i <= R; ++i) {
    const RobotIds& ids = s.robots[Z(i - 1)];
    const RobotInput& ui = u[Z(i - 1)];
    FullBodyRobotStatus& st = status_.robots[Z(i - 1)];
    std::fill(st.tau.begin(), st.tau.end(), 0.0);
    for (int f = 0; f < kNumFeet; ++f) {
      const FootIds& fi = ids.feet[Z(f)];
      PlantFoot& ft = feet_[Z(i - 1)][Z(f)];
      mj_jacSite(m, d, s.jacp.data(), nullptr, fi.site);
      Vec3 v_foot = Vec3::Zero();
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < nv; ++k) v_foot[r] += s.jacp[Z(r * nv + k)] * d->qvel[k];
      }
      Vec3 F;  // force the leg's torques exert on the foot (stance: on the ground)
      bool gravity_comp = false;
      if (ft.contact && s.measured[Z(i - 1)][Z(f)]) {
        F = -ui.f_W[Z(f)] - fb_.stance_kd * v_foot;  // tau = -J' f_plan
      } else if (ft.contact) {
        // A stance foot that lost the ground: a force has nothing to push on, so hold the foot where it
        // landed (pressed slightly down) until it touches again, instead of letting the leg fling.
        if (const double lost = ui.f_W[Z(f)].norm(); std::isfinite(lost)) swing_impulse_ += lost * h_;
        const Vec3 p_des = ft.p_W - 0.01 * Vec3::UnitZ();
        F = fb_.swing_kp * (p_des - feet_W_[Z(i - 1)][Z(f)]) - fb_.swing_kd * v_foot;
        gravity_comp = true;
      } else {
        // A planned force on a foot in swing is not applied: counted, as the srbd plant does.
        if (const double lost = ui.f_W[Z(f)].norm(); std::isfinite(lost)) swing_impulse_ += lost * h_;
        const Vec3 target = ft.has_target && ft.target_p_W.allFinite() ? ft.target_p_W : HipOnTerrain(i, f);
        const double span = ft.touchdown_time - ft.liftoff_time;
        const auto at = [&](double time_s) {
          const double progress = (std::isfinite(span) && span > 0.0) ? (time_s - ft.liftoff_time) / span : 1.0;
          Vec3 p = SwingFootPosition(ft.liftoff_p_W, target, progress, settings_.swing_clearance);
          if (progress > 1.0) p.z() -= fb_.late_descent_speed * (time_s - ft.touchdown_time);  // late: keep descending
          return p;
        };
        const Vec3 p_des = at(t);
        const Vec3 v_des = (at(t + h_) - p_des) / h_;
        ft.p_W = p_des;
        F = fb_.swing_kp * (p_des - feet_W_[Z(i - 1)][Z(f)]) + fb_.swing_kd * (v_des - v_foot);
        gravity_comp = true;
      }
      for (int k = 0; k < 3; ++k) {
        const int dof = fi.dof[Z(k)];
        double tau = s.jacp[Z(dof)] * F.x() + s.jacp[Z(nv + dof)] * F.y() + s.jacp[Z(2 * nv + dof)] * F.z();
        if (gravity_comp) tau += d->qfrc_bias[dof];
        st.tau[Z(3 * f + k)] = tau;
      }
    }
    // The arm: the plan's hand wrench on the robot is what the payload pushes the hand with.
    mj_jacSite(m, d, s.jacp.data(), s.jacr.data(), ids.hand_site);
    for (size_t k = 0; k < ids.arm_dof.size(); ++k) {
      const int dof = ids.arm_dof[k];
      double tau = 0.0;
      for (int r = 0; r < 3; ++r) {
        tau -= s.jacp[Z(r * nv + dof)] * ui.f_h[r] + s.jacr[Z(r * nv + dof)] * ui.tau_h[r];
      }
      tau += d->qfrc_bias[dof];
      tau += fb_.arm_kp * (ids.arm_q_nominal[k] - d->qpos[ids.arm_qadr[k]]) - fb_.arm_kd * d->qvel[dof];
      st.tau[12 + k] = tau;
    }
    // Saturation at the actuators' limits, counted per joint group.
    std::array<bool, kNumJointGroups> hit{};
    for (size_t j = 0; j < st.tau.size(); ++j) {
      double& tau = st.tau[j];
      if (!std::isfinite(tau)) tau = 0.0;
      const double lim = st.tau_limit[j];
      if (std::abs(tau) > lim) {
        tau = std::clamp(tau, -lim, lim);
        hit[Z(static_cast<int>(st.joint_group[j]))] = true;
      }
      d->ctrl[ids.all_act[j]] = tau;
    }
    for (int g = 0; g < kNumJointGroups; ++g) {
      if (hit[Z(g)]) ++st.saturated_steps[Z(g)];
    }
  }
  RecordStepCuts();
  inputs_applied_ = true;
}

void MujocoPlant::Advance() {
  if (!inputs_applied_) throw std::logic_error("MujocoPlant::Advance needs ApplyInputs first");
  Impl& s = *impl_;
  const mjModel* m = s.m;
  mjData* d = s.d;
  mj_step2(s.cm.model.get(), d);
  // What acted over the step, before mj_step1 rebuilds the constraints: contact forces per foot and
  // the welds' wrenches on the hands.
  const int R = team_.num_robots();
  for (auto& a : applied_) {
    for (auto& f : a.f_W) f.setZero();
  }
  mjtNum frc[6];
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const int other = con.geom1 == s.ground_geom ? con.geom2 : (con.geom2 == s.ground_geom ? con.geom1 : -1);
    if (other < 0 || s.geom_foot[Z(other)] < 0 || con.efc_address < 0) continue;
    mj_contactForce(m, d, c, frc);
    Vec3 f_world = Vec3::Zero();
    for (int k = 0; k < 3; ++k) f_world += frc[k] * Vec3(con.frame[3 * k], con.frame[3 * k + 1], con.frame[3 * k + 2]);
    // The frame's normal points from geom1 to geom2; the force is the one on geom2.
    if (other == con.geom1) f_world = -f_world;
    applied_[Z(s.geom_robot[Z(other)])].f_W[Z(s.geom_foot[Z(other)])] += f_world;
  }
  const Mat3 R0 = x_[0].q.toRotationMatrix();
  const Vec3 p0 = MjVec3(d->xpos + 3 * s.payload_body);
  for (int i = 1; i <= R; ++i) {
    const RobotIds& ids = s.robots[Z(i - 1)];
    FullBodyRobotStatus& st = status_.robots[Z(i - 1)];
    std::fill(s.efc_scratch.begin(), s.efc_scratch.begin() + d->nefc, 0.0);
    double err2 = 0.0;
    int row = 0;
    for (int r = 0; r < d->nefc; ++r) {
      if (d->efc_type[r] == mjCNSTR_EQUALITY && d->efc_id[r] == ids.weld) {
        s.efc_scratch[Z(r)] = d->efc_force[r];
        if (row++ < 3) err2 += d->efc_pos[r] * d->efc_pos[r];
      }
    }
    mj_mulJacTVec(m, d, s.qfrc_scratch.data(), s.efc_scratch.data());
    // The weld's wrench on the payload's free body: force (world) and torque (payload frame, about its
    // origin); the hand receives the opposite, moved to the grasp point.
    const Vec3 F_p = MjVec3(s.qfrc_scratch.data() + s.payload_dof);
    const Vec3 T_p = R0 * MjVec3(s.qfrc_scratch.data() + s.payload_dof + 3);
    const Vec3 a = MjVec3(d->site_xpos + 3 * ids.hand_site);
    st.grasp_force_W = -F_p;
    st.grasp_torque_W = -T_p + (a - p0).cross(F_p);
    st.grasp_point_W = a;
    st.grasp_error = std::sqrt(err2);
    st.max_grasp_force = std::max(st.max_grasp_force, st.grasp_force_W.norm());
    st.max_grasp_torque = std::max(st.max_grasp_torque, st.grasp_torque_W.norm());
    RobotInput& ai = applied_[Z(i - 1)];
    ai.f_h = st.grasp_force_W;
    ai.tau_h = st.grasp_torque_W;
  }
  mj_step1(s.cm.model.get(), d);
  ++step_;
  inputs_applied_ = false;
  status_.simulator_warnings = s.Warnings() - s.warnings_at_reset;
  Measure(true);
  for (int i = 0; i < R; ++i) {
    for (int f = 0; f < kNumFeet; ++f) applied_[Z(i)].r_W[Z(f)] = feet_W_[Z(i)][Z(f)] - x_[Z(i + 1)].p;
  }
}

}  // namespace caravan
