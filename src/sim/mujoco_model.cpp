// The team's MJCF, written with tinyxml2 from the presets' URDFs (issue 9). See mujoco_model.hpp for
// the naming; mujoco_internal.hpp compiles it and fills the height field.
#include "caravan/sim/mujoco_model.hpp"

#include <mujoco/mujoco.h>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <tinyxml2.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "caravan/model/urdf.hpp"
#include "mujoco_internal.hpp"

namespace caravan {
namespace {

using Iso3 = Eigen::Isometry3d;
using tinyxml2::XMLElement;
inline size_t Z(int i) { return static_cast<size_t>(i); }

// Unitree leg prefixes in the paper's foot order LF RF LH RH.
constexpr std::array<const char*, kNumFeet> kUnitreeLeg = {"FL", "FR", "RL", "RR"};

std::string Num(double v) {
  std::ostringstream os;
  os.precision(17);  // round-trips every double
  os << (std::abs(v) < 1e-15 ? 0.0 : v);
  return os.str();
}
std::string Nums(std::initializer_list<double> v) {
  std::string s;
  for (double x : v) {
    if (!s.empty()) s += ' ';
    s += Num(x);
  }
  return s;
}
std::string PosAttr(const Vec3& p) { return Nums({p.x(), p.y(), p.z()}); }
std::string QuatAttr(const Quat& q_in) {
  const Quat q = q_in.normalized();
  return Nums({q.w(), q.x(), q.y(), q.z()});
}

void SetPose(XMLElement* e, const Iso3& X) {
  e->SetAttribute("pos", PosAttr(X.translation()).c_str());
  const Quat q(X.linear());
  if (std::abs(std::abs(q.w()) - 1.0) > 1e-12) e->SetAttribute("quat", QuatAttr(q).c_str());
}

// True when the principal moments satisfy the triangle inequality (a physical rigid body).
bool PhysicalInertia(const Mat3& I) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (I + I.transpose()));
  const Vec3 d = es.eigenvalues();
  if (!(d.minCoeff() > 0.0)) return false;
  return d[0] + d[1] >= d[2] * (1.0 - 1e-9) && d[0] + d[2] >= d[1] * (1.0 - 1e-9) &&
         d[1] + d[2] >= d[0] * (1.0 - 1e-9);
}

void AddInertial(XMLElement* body, const UrdfInertial& in) {
  auto* e = body->InsertNewChildElement("inertial");
  e->SetAttribute("pos", PosAttr(in.X_LI.translation()).c_str());
  e->SetAttribute("mass", Num(std::max(in.mass, 1e-6)).c_str());
  const Mat3 R = in.X_LI.linear();
  Mat3 I = R * in.inertia_I * R.transpose();
  // Tiny or inconsistent link inertias (URDF exports round them) are raised to a physical minimum.
  if (!PhysicalInertia(I)) I += Mat3::Identity() * std::max(1e-7, 1e-3 * I.trace());
  e->SetAttribute("fullinertia",
                  Nums({I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)}).c_str());
}

void AddCollisions(XMLElement* body, const UrdfLink& link, const std::string& prefix, double foot_friction,
                   bool is_foot, double* foot_radius) {
  int n = 0;
  for (const UrdfCollision& c : link.collisions) {
    auto* g = body->InsertNewChildElement("geom");
    g->SetAttribute("name", (prefix + link.name + "_geom" + std::to_string(n++)).c_str());
    SetPose(g, c.X_LG);
    switch (c.shape) {
      case UrdfShape::kBox:
        g->SetAttribute("type", "box");
        g->SetAttribute("size", PosAttr(0.5 * c.size).c_str());
        break;
      case UrdfShape::kCylinder:
        g->SetAttribute("type", "cylinder");
        g->SetAttribute("size", Nums({c.size.x(), 0.5 * c.size.y()}).c_str());
        break;
      case UrdfShape::kSphere:
        g->SetAttribute("type", "sphere");
        g->SetAttribute("size", Num(c.size.x()).c_str());
        break;
    }
    if (is_foot && c.shape == UrdfShape::kSphere) {
      // The foot: the largest sphere of the foot link, at the link origin, touches the ground.
      if (c.size.x() > *foot_radius) *foot_radius = c.size.x();
      g->SetAttribute("friction", Nums({foot_friction, 0.005, 0.0001}).c_str());
      g->SetAttribute("class", "foot");
    }
  }
}

struct UrdfIndex {
  const UrdfTree* tree = nullptr;
  std::map<std::string, const UrdfLink*> links;
  std::map<std::string, std::vector<const UrdfJoint*>> children;  // parent link -> joints
  std::map<std::string, const UrdfJoint*> parent_joint;            // child link -> joint

  explicit UrdfIndex(const UrdfTree& t) : tree(&t) {
    for (const auto& l : t.links) links[l.name] = &l;
    for (const auto& j : t.joints) {
      children[j.parent].push_back(&j);
      parent_joint[j.child] = &j;
    }
  }
};

// Movable joints below `link`, depth first in the file's joint order: the order AddLinkTree adds them.
void MovableJointsBelow(const UrdfIndex& urdf, const std::string& link, std::vector<std::string>& out) {
  const auto it = urdf.children.find(link);
  if (it == urdf.children.end()) return;
  for (const UrdfJoint* j : it->second) {
    if (j->type != JointType::kFixed) out.push_back(j->name);
    MovableJointsBelow(urdf, j->child, out);
  }
}

std::string RootLink(const UrdfIndex& urdf) {
  for (const auto& l : urdf.tree->links) {
    if (!urdf.parent_joint.count(l.name)) return l.name;
  }
  return {};
}

struct BuildContext {
  std::string prefix;  // "r1/"
  double mu = 0.8;
  double armature = 0.01;
  double damping = 0.1;
  std::set<std::string> foot_links;
  std::array<double, kNumFeet>* foot_radius = nullptr;
  std::map<std::string, int> foot_of_link;
  std::vector<std::string>* joints_out = nullptr;   // movable joints in tree order
  std::vector<std::pair<std::string, double>>* actuators = nullptr;  // joint, effort
  std::vector<std::string> notes;
};

// Adds `link` (a child of `parent` with frame X_PL) and its subtree; `joint` (may be null) moves it.
void AddLinkTree(XMLElement* parent, const UrdfIndex& urdf, const std::string& link_name, const Iso3& X_PL,
                 const UrdfJoint* joint, BuildContext& ctx) {
  const UrdfLink& link = *urdf.links.at(link_name);
  auto* body = parent->InsertNewChildElement("body");
  body->SetAttribute("name", (ctx.prefix + link.name).c_str());
  SetPose(body, X_PL);
  if (joint != nullptr && joint->type != JointType::kFixed) {
    auto* j = body->InsertNewChildElement("joint");
    const std::string jname = ctx.prefix + joint->name;
    j->SetAttribute("name", jname.c_str());
    j->SetAttribute("type", joint->type == JointType::kRevolute ? "hinge" : "slide");
    j->SetAttribute("axis", PosAttr(joint->axis).c_str());
    if (joint->limited) j->SetAttribute("range", Nums({joint->lower, joint->upper}).c_str());
    j->SetAttribute("armature", Num(ctx.armature).c_str());
    j->SetAttribute("damping", Num(ctx.damping + joint->damping).c_str());
    if (joint->friction > 0.0) j->SetAttribute("frictionloss", Num(joint->friction).c_str());
    ctx.joints_out->push_back(jname);
    if (joint->effort > 0.0) {
      ctx.actuators->emplace_back(jname, joint->effort);
    } else {
      ctx.notes.push_back(jname + " has no effort limit in its URDF: it gets no actuator");
    }
  }
  if (link.inertial) AddInertial(body, *link.inertial);
  double* radius = nullptr;
  const auto foot_it = ctx.foot_of_link.find(link.name);
  if (foot_it != ctx.foot_of_link.end()) radius = &(*ctx.foot_radius)[Z(foot_it->second)];
  double unused = 0.0;
  AddCollisions(body, link, ctx.prefix, ctx.mu, radius != nullptr, radius ? radius : &unused);
  if (radius != nullptr) {
    auto* s = body->InsertNewChildElement("site");
    s->SetAttribute("name", (ctx.prefix + "foot_" + kFootNames[Z(foot_it->second)]).c_str());
    s->SetAttribute("size", "0.01");
  }
  const auto it = urdf.children.find(link.name);
  if (it == urdf.children.end()) return;
  for (const UrdfJoint* child : it->second) AddLinkTree(body, urdf, child->child, child->X_PJ, child, ctx);
}

// The region the height field has to cover: every body's start plus what the commands can travel.
struct Extent {
  double x0, x1, y0, y1;
};
Extent TerrainExtent(const SimulationConfig& config, const TeamState& x0) {
  double vmax = 0.0;
  for (const auto& c : config.commands) {
    vmax = std::max(vmax, std::hypot(c.command.vx, c.command.vy) +
                              std::abs(c.command.yaw_rate) * 0.5 * config.team.payload.size.x());
  }
  const double travel = vmax * config.duration + 2.5;
  Extent e{1e300, -1e300, 1e300, -1e300};
  for (const BodyState& b : x0) {
    e.x0 = std::min(e.x0, b.p.x() - travel);
    e.x1 = std::max(e.x1, b.p.x() + travel);
    e.y0 = std::min(e.y0, b.p.y() - travel);
    e.y1 = std::max(e.y1, b.p.y() + travel);
  }
  return e;
}

}  // namespace

CompiledModel CompileMjcf(const std::string& xml, const FullBodyHeightField& hf) {
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* name = "caravan_team.xml";
  if (mj_makeEmptyFileVFS(&vfs, name, static_cast<int>(xml.size())) != 0) {
    mj_deleteVFS(&vfs);
    throw std::runtime_error("MuJoCo: cannot allocate the model's virtual file");
  }
  const int f = mj_findFileVFS(&vfs, name);
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs.filedata[f]));
  char error[1024] = "";
  mjModel* m = mj_loadXML(name, &vfs, error, sizeof(error));
  mj_deleteVFS(&vfs);
  if (m == nullptr) throw std::runtime_error(std::string("MuJoCo cannot compile the team model: ") + error);
  CompiledModel out;
  out.model.reset(m);
  if (!hf.empty()) {
    const int id = mj_name2id(m, mjOBJ_HFIELD, "terrain");
    if (id < 0 || m->hfield_nrow[id] != hf.nrow || m->hfield_ncol[id] != hf.ncol) {
      throw std::runtime_error("MuJoCo: the team model's height field does not match its data");
    }
    float* data = m->hfield_data + m->hfield_adr[id];
    for (size_t k = 0; k < hf.data.size(); ++k) data[k] = static_cast<float>((hf.data[k] - hf.zmin) / hf.zrange);
  }
  out.data.reset(mj_makeData(m));
  if (!out.data) throw std::runtime_error("MuJoCo: cannot allocate the team model's data");
  return out;
}

void InitialPose(const mjModel* m, mjData* d, const FullBodyModel& model, const TeamState& x0,
                 const std::vector<HandAttachment>& handles,
                 const std::vector<std::array<Vec3, kNumFeet>>& feet_W, const Terrain& terrain) {
  // The free joints' qpos0 hold the XML poses.
  mju_copy(d->qpos, m->qpos0, m->nq);
  const auto qadr = [&](const std::string& joint) {
    const int j = mj_name2id(m, mjOBJ_JOINT, joint.c_str());
    if (j < 0) throw std::invalid_argument("the team model has no joint " + joint);
    return m->jnt_qposadr[j];
  };
  const int R = static_cast<int>(model.robots.size());
  for (int i = 1; i <= R; ++i) {
    const FullBodyRobotInfo& info = model.robots[Z(i - 1)];
    const std::string prefix = RobotPrefix(i);
    for (int f = 0; f < kNumFeet; ++f) {
      const bool left = f == 0 || f == 2;
      d->qpos[qadr(info.leg_joints[Z(3 * f)])] = left ? info.details.stance_hip : -info.details.stance_hip;
      d->qpos[qadr(info.leg_joints[Z(3 * f + 1)])] = info.details.stance_thigh;
      d->qpos[qadr(info.leg_joints[Z(3 * f + 2)])] = info.details.stance_calf;
    }
    for (const auto& [joint, q] : info.details.arm_joints) d->qpos[qadr(prefix + joint)] = q;
  }
  // Damped Gauss-Newton per leg on its three joints, within their ranges.
  std::vector<mjtNum> jac(Z(3 * m->nv));
  TerrainPoint tp;
  for (int i = 1; i <= R; ++i) {
    const FullBodyRobotInfo& info = model.robots[Z(i - 1)];
    const std::string prefix = RobotPrefix(i);
    for (int f = 0; f < kNumFeet; ++f) {
      const int site = mj_name2id(m, mjOBJ_SITE, (prefix + "foot_" + kFootNames[Z(f)]).c_str());
      const Vec3& c = feet_W[Z(i - 1)][Z(f)];
      terrain.height->Evaluate(c.x(), c.y(), tp);
      const Vec3 target = c + info.foot_radius[Z(f)] * tp.normal;
      std::array<int, 3> jid{}, dof{}, adr{};
      for (int k = 0; k < 3; ++k) {
        jid[Z(k)] = mj_name2id(m, mjOBJ_JOINT, info.leg_joints[Z(3 * f + k)].c_str());
        dof[Z(k)] = m->jnt_dofadr[jid[Z(k)]];
        adr[Z(k)] = m->jnt_qposadr[jid[Z(k)]];
      }
      double err = 1e300;
      for (int it = 0; it < 100; ++it) {
        mj_kinematics(m, d);
        mj_comPos(m, d);
        const Vec3 e = target - MjVec3(d->site_xpos + 3 * site);
        err = e.norm();
        if (err < 1e-7) break;
        mj_jacSite(m, d, jac.data(), nullptr, site);
        Mat3 J;
        for (int r = 0; r < 3; ++r) {
          for (int k = 0; k < 3; ++k) J(r, k) = jac[Z(r * m->nv + dof[Z(k)])];
        }
        const Vec3 dq = (J.transpose() * J + 1e-6 * Mat3::Identity()).ldlt().solve(J.transpose() * e);
        for (int k = 0; k < 3; ++k) {
          double q = d->qpos[adr[Z(k)]] + std::clamp(dq[k], -0.2, 0.2);
          if (m->jnt_limited[jid[Z(k)]]) q = std::clamp(q, m->jnt_range[2 * jid[Z(k)]], m->jnt_range[2 * jid[Z(k)] + 1]);
          d->qpos[adr[Z(k)]] = q;
        }
      }
      if (err > 1e-3) {
        std::ostringstream os;
        os << "robot " << i << " (" << info.preset << "): foot " << kFootNames[Z(f)]
           << " cannot reach its initial point (" << err * 1000.0 << " mm short within the joint limits)";
        throw std::invalid_argument(os.str());
      }
    }
  }
  // Arms: the grasp point onto its handle (a robot's hand_offset may differ from the preset's nominal
  // arm pose), keeping the nominal hand orientation where the arm allows; damped least squares over
  // the arm's joints.
  mj_kinematics(m, d);
  mj_comPos(m, d);
  std::vector<mjtNum> jacr(Z(3 * m->nv));
  for (int i = 1; i <= R; ++i) {
    const FullBodyRobotInfo& info = model.robots[Z(i - 1)];
    const std::string prefix = RobotPrefix(i);
    const int site = mj_name2id(m, mjOBJ_SITE, (prefix + "hand").c_str());
    const Vec3 target = x0[0].p + x0[0].q * handles[Z(i - 1)].p_B0;
    const Mat3 R_target = MjMat3(d->site_xmat + 9 * site);
    const int n = static_cast<int>(info.arm_joints.size());
    std::vector<int> jid(Z(n)), dof(Z(n)), adr(Z(n));
    for (int k = 0; k < n; ++k) {
      jid[Z(k)] = mj_name2id(m, mjOBJ_JOINT, info.arm_joints[Z(k)].c_str());
      dof[Z(k)] = m->jnt_dofadr[jid[Z(k)]];
      adr[Z(k)] = m->jnt_qposadr[jid[Z(k)]];
    }
    double err = 1e300;
    for (int it = 0; it < 200; ++it) {
      mj_kinematics(m, d);
      mj_comPos(m, d);
      const Vec3 e_p = target - MjVec3(d->site_xpos + 3 * site);
      const Mat3 R_now = MjMat3(d->site_xmat + 9 * site);
      const Vec3 e_r = R_now * QuatLog(Quat(R_now.transpose() * R_target));
      err = e_p.norm();
      if (err < 1e-9 && (it > 60 || e_r.norm() < 1e-5)) break;
      mj_jacSite(m, d, jac.data(), jacr.data(), site);
      // Position first; the orientation only in the position task's null space, so that joint limits
      // cannot trade the grasp point for the hand's attitude.
      Eigen::MatrixXd Jp(3, n), Jr(3, n);
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < n; ++k) {
          Jp(r, k) = jac[Z(r * m->nv + dof[Z(k)])];
          Jr(r, k) = jacr[Z(r * m->nv + dof[Z(k)])];
        }
      }
      const Eigen::MatrixXd Jp_pinv =
          Jp.transpose() * (Jp * Jp.transpose() + 1e-6 * Eigen::Matrix3d::Identity()).inverse();
      const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(n, n) - Jp_pinv * Jp;
      Eigen::Vector3d ep, er;
      for (int r = 0; r < 3; ++r) {  // element-wise: GCC 12 warns falsely on Vec3 -> dynamic copies here
        ep[r] = e_p[r];
        er[r] = e_r[r];
      }
      // Joints at a limit that the step would push further are frozen for this iteration.
      Eigen::VectorXd dq = Jp_pinv * ep + N * (0.2 * Jr.transpose() * er);
      for (int pass = 0; pass < 2; ++pass) {
        Eigen::MatrixXd Jf = Jp;
        bool frozen = false;
        for (int k = 0; k < n; ++k) {
          const int j = jid[Z(k)];
          if (!m->jnt_limited[j]) continue;
          const double q = d->qpos[adr[Z(k)]];
          if ((q <= m->jnt_range[2 * j] + 1e-9 && dq[k] < 0.0) || (q >= m->jnt_range[2 * j + 1] - 1e-9 && dq[k] > 0.0)) {
            Jf.col(k).setZero();
            frozen = true;
          }
        }
        if (!frozen) break;
        const Eigen::MatrixXd Jf_pinv =
            Jf.transpose() * (Jf * Jf.transpose() + 1e-6 * Eigen::Matrix3d::Identity()).inverse();
        dq = Jf_pinv * ep;
      }
      for (int k = 0; k < n; ++k) {
        double q = d->qpos[adr[Z(k)]] + std::clamp(dq[k], -0.2, 0.2);
        if (m->jnt_limited[jid[Z(k)]]) q = std::clamp(q, m->jnt_range[2 * jid[Z(k)]], m->jnt_range[2 * jid[Z(k)] + 1]);
        d->qpos[adr[Z(k)]] = q;
      }
    }
    if (err > 1e-3) {
      std::ostringstream os;
      os << "robot " << i << " (" << info.preset << "): the arm cannot put the hand on its handle ("
         << err * 1000.0 << " mm short within the joint limits); check hand_offset";
      throw std::invalid_argument(os.str());
    }
  }
  mj_kinematics(m, d);
  mj_comPos(m, d);
}

bool WriteFullBodyModel(const FullBodyModel& model, const std::string& path, std::string* error) {
  const auto fail = [&](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  std::string xml = model.xml;
  if (!model.height_field.empty()) {
    const std::filesystem::path p(path);
    const std::filesystem::path hpath = p.parent_path() / (p.stem().string() + ".hfield");
    std::ofstream h(hpath, std::ios::binary | std::ios::trunc);
    const FullBodyHeightField& hf = model.height_field;
    const int32_t header[2] = {hf.nrow, hf.ncol};
    h.write(reinterpret_cast<const char*>(header), sizeof(header));
    std::vector<float> data(hf.data.size());
    for (size_t k = 0; k < data.size(); ++k) data[k] = static_cast<float>((hf.data[k] - hf.zmin) / hf.zrange);
    h.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size() * sizeof(float)));
    h.close();
    if (!h) return fail("cannot write " + hpath.string());
    // The file replaces nrow/ncol (MuJoCo reads both from it).
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.c_str()) != tinyxml2::XML_SUCCESS) return fail("internal: the model XML does not parse");
    auto* asset = doc.RootElement()->FirstChildElement("asset");
    for (auto* e = asset ? asset->FirstChildElement("hfield") : nullptr; e; e = e->NextSiblingElement("hfield")) {
      e->DeleteAttribute("nrow");
      e->DeleteAttribute("ncol");
      e->SetAttribute("file", hpath.filename().string().c_str());
    }
    tinyxml2::XMLPrinter out;
    doc.Print(&out);
    xml = out.CStr();
  }
  std::ofstream f(path, std::ios::trunc);
  f << "<!-- Written by caravan model: the team of a Caravan scenario for MuJoCo " << mj_versionString()
    << ". Names: r<i>/<URDF name>, payload, r<i>/grasp; keyframe 'initial' is the run's start. -->\n";
  for (const auto& n : model.notes) f << "<!-- note: " << n << " -->\n";
  f << xml;
  f.close();
  if (!f) return fail("cannot write " + path);
  return true;
}

std::vector<std::vector<std::string>> FullBodyJointNames(const SimulationConfig& config) {
  std::vector<std::vector<std::string>> out;
  for (size_t i = 0; i < config.presets.size(); ++i) {
    std::string error;
    const auto details = LoadRobotPresetDetails(config.presets[i], &error);
    if (!details) throw std::invalid_argument("robot " + std::to_string(i + 1) + ": " + error);
    const auto arm = ReadUrdf(details->arm_urdf, &error);
    if (!arm) throw std::invalid_argument("robot " + std::to_string(i + 1) + ": " + error);
    std::vector<std::string> names;
    for (int f = 0; f < kNumFeet; ++f) {
      for (const char* part : {"hip", "thigh", "calf"}) names.push_back(std::string(kUnitreeLeg[Z(f)]) + "_" + part + "_joint");
    }
    const UrdfIndex aidx(*arm);
    MovableJointsBelow(aidx, RootLink(aidx), names);
    out.push_back(std::move(names));
  }
  return out;
}

FullBodyModel BuildFullBodyModel(const SimulationConfig& config) {
  const std::vector<std::string>& presets = config.presets;
  const FullBodySettings& options = config.full_body;
  const double timestep = 1.0 / config.plant.rate;
  const double mu = config.plant.mu;
  const int R = config.team.num_robots();
  if (static_cast<int>(presets.size()) != R) {
    throw std::invalid_argument("the full-body plant needs a preset for every robot (" + std::to_string(R) +
                                " robots, " + std::to_string(presets.size()) + " presets)");
  }
  FullBodyModel model;
  const TeamDescription plant_team = PlantTeam(config);
  TeamState x0;
  std::vector<std::array<Vec3, kNumFeet>> feet0;
  TeamInput u0;
  InitialTeamState(config, x0, feet0, u0);

  tinyxml2::XMLDocument doc;
  auto* root = doc.NewElement("mujoco");
  doc.InsertFirstChild(root);
  root->SetAttribute("model", "caravan_team");
  auto* compiler = root->InsertNewChildElement("compiler");
  compiler->SetAttribute("angle", "radian");
  compiler->SetAttribute("autolimits", "true");
  compiler->SetAttribute("inertiafromgeom", "false");
  auto* option = root->InsertNewChildElement("option");
  option->SetAttribute("timestep", Num(timestep).c_str());
  option->SetAttribute("gravity", PosAttr(plant_team.gravity).c_str());
  option->SetAttribute("cone", "elliptic");
  option->SetAttribute("integrator", "Euler");
  // Soft contacts creep under a steady tangential load (standing feet slid 2 mm/s): a high impedance
  // ratio for the elliptic cone and a few iterations of MuJoCo's no-slip solver stop it.
  option->SetAttribute("impratio", "10");
  if (options.noslip_iterations > 0) option->SetAttribute("noslip_iterations", options.noslip_iterations);
  auto* size = root->InsertNewChildElement("size");
  size->SetAttribute("njmax", std::to_string(400 + 300 * R).c_str());
  size->SetAttribute("nconmax", std::to_string(80 + 60 * R).c_str());
  auto* visual = root->InsertNewChildElement("visual");
  visual->InsertNewChildElement("global")->SetAttribute("offwidth", "1280");
  // Robots collide with the ground only (contype 1, conaffinity 0 against the ground's 0 / 1).
  auto* defaults = root->InsertNewChildElement("default");
  auto* dgeom = defaults->InsertNewChildElement("geom");
  dgeom->SetAttribute("contype", "1");
  dgeom->SetAttribute("conaffinity", "0");
  dgeom->SetAttribute("condim", "3");
  dgeom->SetAttribute("friction", Nums({mu, 0.005, 0.0001}).c_str());
  dgeom->SetAttribute("rgba", "0.85 0.45 0.1 1");
  dgeom->SetAttribute("group", "1");  // robots; the ground is group 0, the payload 2
  auto* foot_class = defaults->InsertNewChildElement("default");
  foot_class->SetAttribute("class", "foot");
  foot_class->InsertNewChildElement("geom")->SetAttribute("rgba", "0.1 0.1 0.1 1");

  auto* asset = root->InsertNewChildElement("asset");
  auto* tex = asset->InsertNewChildElement("texture");
  tex->SetAttribute("name", "grid");
  tex->SetAttribute("type", "2d");
  tex->SetAttribute("builtin", "checker");
  tex->SetAttribute("rgb1", "0.55 0.6 0.55");
  tex->SetAttribute("rgb2", "0.45 0.5 0.45");
  tex->SetAttribute("width", "256");
  tex->SetAttribute("height", "256");
  auto* mat = asset->InsertNewChildElement("material");
  mat->SetAttribute("name", "ground");
  mat->SetAttribute("texture", "grid");
  mat->SetAttribute("texrepeat", "1 1");
  mat->SetAttribute("texuniform", "true");

  auto* world = root->InsertNewChildElement("worldbody");
  auto* light = world->InsertNewChildElement("light");
  light->SetAttribute("pos", "0 0 5");
  light->SetAttribute("dir", "0 0 -1");
  light->SetAttribute("directional", "true");

  // Terrain: a plane when flat without ditches, else a height field over the region the run can reach.
  const auto* flat = dynamic_cast<const FlatTerrain*>(config.terrain.height.get());
  const bool plane = flat != nullptr && config.terrain.ditches.empty();
  FullBodyHeightField hf;
  if (plane) {
    auto* g = world->InsertNewChildElement("geom");
    g->SetAttribute("name", "ground");
    g->SetAttribute("type", "plane");
    g->SetAttribute("size", "0 0 0.05");
    g->SetAttribute("pos", Nums({0.0, 0.0, flat->height()}).c_str());
    g->SetAttribute("contype", "0");
    g->SetAttribute("conaffinity", "1");
    g->SetAttribute("group", "0");
    g->SetAttribute("material", "ground");
  } else {
    const Extent e = TerrainExtent(config, x0);
    double spacing = options.hfield_spacing;
    constexpr double kMaxCells = 4.0e6;
    while ((e.x1 - e.x0) * (e.y1 - e.y0) / (spacing * spacing) > kMaxCells) spacing *= 1.25;
    if (spacing > options.hfield_spacing) {
      model.notes.push_back("height field spacing raised to " + Num(spacing) + " m to stay within " +
                            Num(kMaxCells) + " cells");
    }
    hf.ncol = static_cast<int>(std::ceil((e.x1 - e.x0) / spacing)) + 1;
    hf.nrow = static_cast<int>(std::ceil((e.y1 - e.y0) / spacing)) + 1;
    hf.x0 = e.x0;
    hf.y0 = e.y0;
    hf.spacing = spacing;
    hf.data.resize(Z(hf.nrow) * Z(hf.ncol));
    double zmin = 1e300, zmax = -1e300;
    for (int r = 0; r < hf.nrow; ++r) {
      for (int c = 0; c < hf.ncol; ++c) {
        const double x = hf.x0 + c * spacing, y = hf.y0 + r * spacing;
        double z = config.terrain.height->Height(x, y);
        if (config.terrain.InsideAnyDitch(x, y)) z -= options.ditch_depth;
        hf.data[Z(r) * Z(hf.ncol) + Z(c)] = z;
        zmin = std::min(zmin, z);
        zmax = std::max(zmax, z);
      }
    }
    hf.zmin = zmin;
    hf.zrange = std::max(zmax - zmin, 1e-3);
    auto* h = asset->InsertNewChildElement("hfield");
    h->SetAttribute("name", "terrain");
    h->SetAttribute("nrow", hf.nrow);
    h->SetAttribute("ncol", hf.ncol);
    const double rx = 0.5 * (hf.ncol - 1) * spacing, ry = 0.5 * (hf.nrow - 1) * spacing;
    h->SetAttribute("size", Nums({rx, ry, hf.zrange, 0.5}).c_str());
    auto* g = world->InsertNewChildElement("geom");
    g->SetAttribute("name", "ground");
    g->SetAttribute("type", "hfield");
    g->SetAttribute("hfield", "terrain");
    g->SetAttribute("pos", Nums({hf.x0 + rx, hf.y0 + ry, zmin}).c_str());
    g->SetAttribute("contype", "0");
    g->SetAttribute("conaffinity", "1");
    g->SetAttribute("group", "0");
    g->SetAttribute("material", "ground");
  }

  // Robots.
  std::vector<std::pair<std::string, double>> actuators;
  std::vector<std::unique_ptr<UrdfTree>> trees;
  std::vector<std::string> hand_bodies;
  for (int i = 1; i <= R; ++i) {
    const std::string& preset = presets[Z(i - 1)];
    if (preset.empty()) {
      throw std::invalid_argument("robot " + std::to_string(i) +
                                  " has no preset: the full-body plant builds robots from their presets' URDFs");
    }
    std::string error;
    const auto details = LoadRobotPresetDetails(preset, &error);
    if (!details) throw std::invalid_argument("robot " + std::to_string(i) + ": " + error);
    FullBodyRobotInfo info;
    info.preset = preset;
    info.details = *details;
    auto quad = ReadUrdf(details->urdf, &error);
    if (!quad) throw std::invalid_argument("robot " + std::to_string(i) + ": " + error);
    auto arm = ReadUrdf(details->arm_urdf, &error);
    if (!arm) throw std::invalid_argument("robot " + std::to_string(i) + ": " + error);
    trees.push_back(std::make_unique<UrdfTree>(std::move(*quad)));
    const UrdfIndex qidx(*trees.back());
    trees.push_back(std::make_unique<UrdfTree>(std::move(*arm)));
    const UrdfIndex aidx(*trees.back());

    // The trunk is the hip joints' parent; its ancestors (massless "base", "world") are dropped.
    const std::string hip0 = std::string(kUnitreeLeg[0]) + "_hip_joint";
    const UrdfJoint* hip_joint = nullptr;
    for (const auto& j : qidx.tree->joints) {
      if (j.name == hip0) hip_joint = &j;
    }
    if (hip_joint == nullptr) throw std::invalid_argument(details->urdf + " has no joint " + hip0);
    const std::string trunk = hip_joint->parent;

    BuildContext ctx;
    ctx.prefix = RobotPrefix(i);
    ctx.mu = mu;
    ctx.damping = options.joint_damping;
    ctx.foot_radius = &info.foot_radius;
    for (int f = 0; f < kNumFeet; ++f) {
      const std::string fixed = std::string(kUnitreeLeg[Z(f)]) + "_foot_fixed";
      for (const auto& j : qidx.tree->joints) {
        if (j.name == fixed) ctx.foot_of_link[j.child] = f;
      }
      if (ctx.foot_of_link.size() != Z(f + 1)) throw std::invalid_argument(details->urdf + " has no joint " + fixed);
    }
    std::vector<std::string> quad_joints, arm_joints;
    ctx.actuators = &actuators;

    // Trunk pose from the lumped CoM state: p_T = p - R com_T.
    const BodyState& xi = x0[Z(i)];
    Iso3 X_WT = Iso3::Identity();
    X_WT.linear() = xi.q.toRotationMatrix();
    X_WT.translation() = xi.p - X_WT.linear() * details->com_T;
    auto* body = world->InsertNewChildElement("body");
    body->SetAttribute("name", (ctx.prefix + trunk).c_str());
    SetPose(body, X_WT);
    auto* fj = body->InsertNewChildElement("freejoint");
    fj->SetAttribute("name", (ctx.prefix + "root").c_str());
    const UrdfLink& trunk_link = *qidx.links.at(trunk);
    if (trunk_link.inertial) AddInertial(body, *trunk_link.inertial);
    double unused = 0.0;
    AddCollisions(body, trunk_link, ctx.prefix, mu, false, &unused);
    auto* imu = body->InsertNewChildElement("site");
    imu->SetAttribute("name", (ctx.prefix + "imu").c_str());
    imu->SetAttribute("size", "0.01");
    ctx.armature = options.leg_armature;
    ctx.joints_out = &quad_joints;
    if (const auto it = qidx.children.find(trunk); it != qidx.children.end()) {
      for (const UrdfJoint* j : it->second) AddLinkTree(body, qidx, j->child, j->X_PJ, j, ctx);
    }
    // The arm: its URDF root frame at the preset's mount, trunk frame.
    ctx.armature = options.arm_armature;
    ctx.joints_out = &arm_joints;
    ctx.foot_of_link.clear();
    std::string arm_root;
    for (const auto& l : aidx.tree->links) {
      if (!aidx.parent_joint.count(l.name)) arm_root = l.name;
    }
    const UrdfLink& arm_root_link = *aidx.links.at(arm_root);
    auto* arm_body = body->InsertNewChildElement("body");
    arm_body->SetAttribute("name", (ctx.prefix + "arm_" + arm_root).c_str());
    SetPose(arm_body, details->arm_mount);
    if (arm_root_link.inertial) AddInertial(arm_body, *arm_root_link.inertial);
    AddCollisions(arm_body, arm_root_link, ctx.prefix, mu, false, &unused);
    if (const auto it = aidx.children.find(arm_root); it != aidx.children.end()) {
      for (const UrdfJoint* j : it->second) AddLinkTree(arm_body, aidx, j->child, j->X_PJ, j, ctx);
    }
    for (const auto& n : ctx.notes) model.notes.push_back(n);
    // The hand site at the grasp point.
    XMLElement* hand = nullptr;
    const std::string hand_name = ctx.prefix + details->hand_link;
    std::function<void(XMLElement*)> find = [&](XMLElement* e) {
      for (auto* c = e->FirstChildElement("body"); c && !hand; c = c->NextSiblingElement("body")) {
        if (hand_name == c->Attribute("name")) hand = c;
        else find(c);
      }
    };
    find(arm_body);
    if (hand == nullptr) throw std::invalid_argument(details->arm_urdf + " has no link " + details->hand_link);
    auto* hs = hand->InsertNewChildElement("site");
    hs->SetAttribute("name", (ctx.prefix + "hand").c_str());
    hs->SetAttribute("pos", PosAttr(details->hand_point).c_str());
    hs->SetAttribute("size", "0.015");
    hand_bodies.push_back(hand_name);

    // Leg joints in the paper's order.
    for (int f = 0; f < kNumFeet; ++f) {
      for (const char* part : {"hip", "thigh", "calf"}) {
        const std::string n = ctx.prefix + kUnitreeLeg[Z(f)] + "_" + part + "_joint";
        if (std::find(quad_joints.begin(), quad_joints.end(), n) == quad_joints.end())
          throw std::invalid_argument(details->urdf + " has no movable joint " + n.substr(ctx.prefix.size()));
        info.leg_joints.push_back(n);
      }
      if (!(info.foot_radius[Z(f)] > 0.0)) {
        throw std::invalid_argument(details->urdf + ": foot " + kFootNames[Z(f)] + " has no collision sphere");
      }
    }
    info.arm_joints = arm_joints;
    model.robots.push_back(std::move(info));
  }

  // The payload: a free box; an inertia that no rigid body can have is replaced by the solid box's.
  const PayloadDescription& payload = plant_team.payload;
  model.payload_mass = payload.mass;
  model.payload_inertia = payload.inertia;
  if (!IsPhysicalInertia(payload.inertia)) {
    const Vec3 s = payload.size;
    const double m = payload.mass / 12.0;
    model.payload_inertia = Vec3(m * (s.y() * s.y() + s.z() * s.z()), m * (s.x() * s.x() + s.z() * s.z()),
                                 m * (s.x() * s.x() + s.y() * s.y()))
                                .asDiagonal();
    std::ostringstream os;
    os << "payload inertia diag(" << payload.inertia(0, 0) << ", " << payload.inertia(1, 1) << ", "
       << payload.inertia(2, 2) << ") kg m^2 violates the triangle inequality (no rigid body has it); the model "
       << "uses the solid " << s.x() << " x " << s.y() << " x " << s.z() << " m box's diag("
       << model.payload_inertia(0, 0) << ", " << model.payload_inertia(1, 1) << ", " << model.payload_inertia(2, 2)
       << ")";
    model.notes.push_back(os.str());
  }
  {
    auto* body = world->InsertNewChildElement("body");
    body->SetAttribute("name", "payload");
    Iso3 X = Iso3::Identity();
    X.linear() = x0[0].q.toRotationMatrix();
    X.translation() = x0[0].p;
    SetPose(body, X);
    body->InsertNewChildElement("freejoint")->SetAttribute("name", "payload/root");
    auto* in = body->InsertNewChildElement("inertial");
    in->SetAttribute("pos", "0 0 0");
    in->SetAttribute("mass", Num(payload.mass).c_str());
    const Mat3& I = model.payload_inertia;
    in->SetAttribute("fullinertia", Nums({I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)}).c_str());
    auto* g = body->InsertNewChildElement("geom");
    g->SetAttribute("name", "payload_geom");
    g->SetAttribute("type", "box");
    g->SetAttribute("size", PosAttr(0.5 * payload.size).c_str());
    g->SetAttribute("rgba", "0.3 0.4 0.8 1");
    g->SetAttribute("group", "2");
  }

  auto* act = root->InsertNewChildElement("actuator");
  for (const auto& [joint, effort] : actuators) {
    auto* m = act->InsertNewChildElement("motor");
    m->SetAttribute("name", joint.c_str());
    m->SetAttribute("joint", joint.c_str());
    m->SetAttribute("ctrlrange", Nums({-effort, effort}).c_str());
  }

  // First pass: compile without the welds, solve the legs' inverse kinematics on the initial feet and
  // read the hands' poses in the payload frame, which the welds then hold.
  tinyxml2::XMLPrinter first;
  doc.Print(&first);
  CompiledModel compiled = CompileMjcf(first.CStr(), hf);
  const mjModel* m = compiled.model.get();
  mjData* d = compiled.data.get();
  InitialPose(m, d, model, x0, config.team.payload.handles, feet0, config.terrain);
  model.initial_qpos.assign(d->qpos, d->qpos + m->nq);

  auto* eq = root->InsertNewChildElement("equality");
  const int payload_id = mj_name2id(m, mjOBJ_BODY, "payload");
  for (int i = 1; i <= R; ++i) {
    const int hb = mj_name2id(m, mjOBJ_BODY, hand_bodies[Z(i - 1)].c_str());
    const Eigen::Map<const Vec3> p0(d->xpos + 3 * payload_id), ph(d->xpos + 3 * hb);
    const Quat q0(d->xquat[4 * payload_id], d->xquat[4 * payload_id + 1], d->xquat[4 * payload_id + 2],
                  d->xquat[4 * payload_id + 3]);
    const Quat qh(d->xquat[4 * hb], d->xquat[4 * hb + 1], d->xquat[4 * hb + 2], d->xquat[4 * hb + 3]);
    // MuJoCo's weld holds body2's anchor (the grasp point) at relpose's position in body1's frame.
    const Vec3 anchor_W = ph + qh * model.robots[Z(i - 1)].details.hand_point;
    const Vec3 rel_p = q0.conjugate() * (anchor_W - p0);
    const Quat rel_q = q0.conjugate() * qh;
    auto* w = eq->InsertNewChildElement("weld");
    w->SetAttribute("name", (RobotPrefix(i) + "grasp").c_str());
    w->SetAttribute("body1", "payload");
    w->SetAttribute("body2", hand_bodies[Z(i - 1)].c_str());
    w->SetAttribute("anchor", PosAttr(model.robots[Z(i - 1)].details.hand_point).c_str());
    w->SetAttribute("relpose", (PosAttr(rel_p) + " " + QuatAttr(rel_q)).c_str());
    w->SetAttribute("torquescale", "1");
    w->SetAttribute("solref", Nums({options.weld_timeconst, 1.0}).c_str());
  }
  auto* key = root->InsertNewChildElement("keyframe")->InsertNewChildElement("key");
  key->SetAttribute("name", "initial");
  std::string qpos;
  for (double v : model.initial_qpos) {
    if (!qpos.empty()) qpos += ' ';
    qpos += Num(v);
  }
  key->SetAttribute("qpos", qpos.c_str());

  tinyxml2::XMLPrinter out;
  doc.Print(&out);
  model.xml = out.CStr();
  model.height_field = std::move(hf);
  return model;
}

}  // namespace caravan
