// Quadruped legs in a user's URDF (issue 13, item 5): the leg joints and feet found by name, the leg
// checked against the closed-form model of leg_kinematics.hpp, and the lumping with those names. Apart
// from urdf.cpp so that the shipped presets' lumping there compiles as before: the same arithmetic in
// another inlining context is contracted into other fused multiply-adds, which moved their inertias by
// an ulp.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <sstream>

#include "caravan/model/presets.hpp"
#include "caravan/model/urdf.hpp"

namespace caravan {
namespace {

using Iso3 = Eigen::Isometry3d;

// Every link's frame in the root's at zero joint angles, and each link's parent; nullopt unless the
// joints form one tree over the links.
std::optional<UrdfBody> ZeroAngleFrames(const UrdfTree& tree, std::string* error) {
  std::map<std::string, std::vector<const UrdfJoint*>> children;
  std::set<std::string> has_parent;
  for (const auto& j : tree.joints) {
    children[j.parent].push_back(&j);
    has_parent.insert(j.child);
  }
  std::vector<std::string> roots;
  for (const auto& l : tree.links) {
    if (!has_parent.count(l.name)) roots.push_back(l.name);
  }
  if (roots.size() != 1) {
    *error = "the URDF is not one tree (" + std::to_string(roots.size()) + " root links)";
    return std::nullopt;
  }
  UrdfBody body;
  body.root_link = roots.front();
  body.X_RL[body.root_link] = Iso3::Identity();
  std::deque<std::string> queue = {body.root_link};
  while (!queue.empty()) {
    const std::string parent = queue.front();
    queue.pop_front();
    const auto it = children.find(parent);
    if (it == children.end()) continue;
    for (const UrdfJoint* j : it->second) {
      body.X_RL[j->child] = body.X_RL[parent] * j->X_PJ;  // zero angle: the joint frame is the child's
      body.parent_link[j->child] = parent;
      body.joint_child[j->name] = j->child;
      queue.push_back(j->child);
    }
  }
  return body;
}


// Lower-case tokens of a name split at every character that is not a letter or digit.
std::vector<std::string> Tokens(const std::string& name) {
  std::vector<std::string> out(1);
  for (const char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out.back() += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!out.back().empty()) {
      out.emplace_back();
    }
  }
  if (out.back().empty()) out.pop_back();
  return out;
}

bool HasToken(const std::vector<std::string>& tokens, const std::vector<std::string>& any) {
  for (const auto& t : tokens) {
    for (const auto& a : any) {
      if (t == a) return true;
    }
  }
  return false;
}

constexpr std::array<const char*, 3> kPartKeys = {"hip_joint", "thigh_joint", "calf_joint"};

std::string& Part(UrdfLegNames& leg, size_t k) {
  return k == 0 ? leg.hip_joint : k == 1 ? leg.thigh_joint : leg.calf_joint;
}

std::string LegKey(size_t f, const std::string& part) { return std::string("legs.") + kFootNames[f] + "." + part; }

// The lumping of LumpQuadrupedUrdf with the legs named by `legs` (hip mirrored on the right legs).
std::optional<UrdfLumped> LumpQuadrupedTree(const UrdfTree& tree, const std::string& path,
                                            const QuadrupedLegNames& legs, double hip_angle, double thigh_angle,
                                            double calf_angle, std::string* error) {
  static constexpr std::array<double, kNumFeet> kHipSign = {1.0, -1.0, 1.0, -1.0};
  const auto fail = [&](const std::string& message) -> std::optional<UrdfLumped> {
    if (error != nullptr) *error = message;
    return std::nullopt;
  };
  std::map<std::string, const UrdfJoint*> joints;
  std::set<std::string> links;
  for (const auto& j : tree.joints) joints[j.name] = &j;
  for (const auto& l : tree.links) links.insert(l.name);
  std::map<std::string, double> q;
  for (size_t f = 0; f < legs.size(); ++f) {
    const UrdfLegNames& leg = legs[f];
    for (const auto* n : {&leg.hip_joint, &leg.thigh_joint, &leg.calf_joint}) {
      if (!joints.count(*n)) return fail("URDF file '" + path + "' lacks the joint '" + *n + "'");
    }
    if (!links.count(leg.foot_link)) return fail("URDF file '" + path + "' lacks the link '" + leg.foot_link + "'");
    q[leg.hip_joint] = kHipSign[f] * hip_angle;
    q[leg.thigh_joint] = thigh_angle;
    q[leg.calf_joint] = calf_angle;
  }
  const std::string trunk = joints.at(legs[0].hip_joint)->parent;
  for (const auto& leg : legs) {
    if (joints.at(leg.hip_joint)->parent != trunk) {
      return fail("URDF file '" + path + "': the hip joints do not share one parent link");
    }
  }
  std::string lump_error;
  const auto lumped = LumpUrdf(path, q, &lump_error);
  if (!lumped) return fail(lump_error);
  const UrdfBody& body = *lumped;

  // Re-express everything in the trunk frame T (the root may be a massless "base" above it).
  const Iso3 X_TR = body.X_RL.at(trunk).inverse();
  UrdfLumped out;
  out.robot_name = body.robot_name;
  out.total_mass = body.total_mass;
  out.com_T = X_TR * body.com_R;
  out.inertia = X_TR.linear() * body.inertia * X_TR.linear().transpose();
  const auto p_T = [&](const std::string& joint) -> Vec3 {
    return X_TR * body.X_RL.at(body.joint_child.at(joint)).translation();
  };
  double thigh = 0.0;
  double calf = 0.0;
  double offset = 0.0;
  for (int f = 0; f < kNumFeet; ++f) {
    const UrdfLegNames& leg = legs[static_cast<size_t>(f)];
    const Vec3 hip = p_T(leg.hip_joint);
    const Vec3 knee_top = p_T(leg.thigh_joint);
    const Vec3 knee = p_T(leg.calf_joint);
    const Vec3 foot = X_TR * body.X_RL.at(leg.foot_link).translation();
    out.hip_T[static_cast<size_t>(f)] = hip;
    out.foot_T[static_cast<size_t>(f)] = foot;
    thigh += (knee - knee_top).norm() / kNumFeet;
    calf += (foot - knee).norm() / kNumFeet;
    offset += (knee_top - hip).norm() / kNumFeet;
  }
  out.thigh_length = thigh;
  out.calf_length = calf;
  out.hip_offset = offset;
  if (const auto it = body.box_size.find(trunk); it != body.box_size.end()) out.trunk_box = it->second;
  return out;
}

}  // namespace

QuadrupedLegNames UnitreeLegNames() {
  // Paper order LF RF LH RH = Unitree FL FR RL RR.
  static constexpr std::array<const char*, kNumFeet> kPrefix = {"FL", "FR", "RL", "RR"};
  QuadrupedLegNames legs;
  for (size_t f = 0; f < legs.size(); ++f) {
    const std::string p = kPrefix[f];
    legs[f] = {p + "_hip_joint", p + "_thigh_joint", p + "_calf_joint", p + "_foot"};
  }
  return legs;
}


std::optional<QuadrupedLegNames> FindQuadrupedLegs(const UrdfTree& tree, const QuadrupedLegNames& given,
                                                   std::string* error, std::string* key) {
  const auto fail = [&](const std::string& k, const std::string& message) -> std::optional<QuadrupedLegNames> {
    if (error != nullptr) *error = message;
    if (key != nullptr) *key = k;
    return std::nullopt;
  };
  const std::vector<std::vector<std::string>> leg_tokens = {
      {"fl", "lf"}, {"fr", "rf"}, {"rl", "hl", "lh"}, {"rr", "hr", "rh"}};
  const std::vector<std::vector<std::string>> part_tokens = {
      {"hip", "haa"}, {"thigh", "hfe"}, {"calf", "knee", "kfe"}};
  const std::array<const char*, 3> part_names = {"hip (abduction)", "thigh (hip flexion)", "calf (knee)"};
  std::map<std::string, const UrdfJoint*> joints;
  std::map<std::string, std::vector<const UrdfJoint*>> children;
  std::set<std::string> links;
  for (const auto& l : tree.links) links.insert(l.name);
  for (const auto& j : tree.joints) {
    joints[j.name] = &j;
    children[j.parent].push_back(&j);
  }
  QuadrupedLegNames legs = given;
  for (size_t f = 0; f < legs.size(); ++f) {
    for (size_t k = 0; k < 3; ++k) {
      std::string& name = Part(legs[f], k);
      if (!name.empty()) {
        const auto it = joints.find(name);
        const std::string who = "leg " + std::string(kFootNames[f]) + ": ";
        if (it == joints.end()) return fail(LegKey(f, kPartKeys[k]), who + "there is no joint '" + name + "'");
        if (it->second->type == JointType::kFixed) {
          return fail(LegKey(f, kPartKeys[k]), who + "joint '" + name + "' is fixed; a leg joint must be movable");
        }
        continue;
      }
      std::vector<std::string> found;
      for (const auto& j : tree.joints) {
        if (j.type == JointType::kFixed) continue;
        const auto t = Tokens(j.name);
        if (HasToken(t, leg_tokens[f]) && HasToken(t, part_tokens[k])) found.push_back(j.name);
      }
      if (found.size() != 1) {
        std::string list;
        for (const auto& n : found) list += (list.empty() ? "" : ", ") + n;
        std::string tokens;
        for (const auto& t : leg_tokens[f]) tokens += (tokens.empty() ? "" : "/") + t;
        std::string parts;
        for (const auto& t : part_tokens[k]) parts += (parts.empty() ? "" : "/") + t;
        return fail(LegKey(f, kPartKeys[k]),
                    "leg " + std::string(kFootNames[f]) + ": " +
                        (found.empty() ? "no movable joint" : std::to_string(found.size()) + " movable joints (" + list + ")") +
                        " named like its " + part_names[k] + " joint (a name with the tokens " + tokens + " and " +
                        parts + "); name it with " + LegKey(f, kPartKeys[k]));
      }
      name = found.front();
    }
    // The foot: a link below the calf joint through fixed joints only.
    const std::string calf_child = joints.at(legs[f].calf_joint)->child;
    std::vector<std::string> below, leaves;
    std::vector<std::string> stack = {calf_child};
    while (!stack.empty()) {
      const std::string l = stack.back();
      stack.pop_back();
      below.push_back(l);
      bool leaf = true;
      if (const auto it = children.find(l); it != children.end()) {
        for (const UrdfJoint* j : it->second) {
          if (j->type != JointType::kFixed) continue;
          leaf = false;
          stack.push_back(j->child);
        }
      }
      if (leaf && l != calf_child) leaves.push_back(l);
    }
    std::string& foot = legs[f].foot_link;
    if (!foot.empty()) {
      const std::string who = "leg " + std::string(kFootNames[f]) + ": ";
      if (!links.count(foot)) return fail(LegKey(f, "foot_link"), who + "there is no foot link '" + foot + "'");
      if (std::find(below.begin(), below.end(), foot) == below.end()) {
        return fail(LegKey(f, "foot_link"), who + "link '" + foot + "' is not attached below the calf joint '" +
                                                legs[f].calf_joint + "' by fixed joints");
      }
      continue;
    }
    std::vector<std::string> named;
    for (const auto& l : below) {
      if (HasToken(Tokens(l), {"foot", "toe"})) named.push_back(l);
    }
    if (named.size() == 1) {
      foot = named.front();
    } else if (named.empty() && leaves.size() == 1) {
      foot = leaves.front();
    } else {
      return fail(LegKey(f, "foot_link"),
                  "leg " + std::string(kFootNames[f]) + ": no foot link below the calf joint '" + legs[f].calf_joint +
                      "' (expected one link attached by fixed joints whose name has a foot or toe token, or a "
                      "single such leaf link; found " +
                      std::to_string(named.empty() ? leaves.size() : named.size()) +
                      "); name it with " + LegKey(f, "foot_link"));
    }
  }
  return legs;
}

std::optional<QuadrupedLegGeometry> CheckClosedFormLegs(const UrdfTree& tree, const QuadrupedLegNames& legs,
                                                        std::string* error) {
  const auto fail = [&](const std::string& message) -> std::optional<QuadrupedLegGeometry> {
    if (error != nullptr) *error = message;
    return std::nullopt;
  };
  constexpr double kTol = 1e-3;  // [m] and in the unit axes
  std::string fk_error;
  const auto body = ZeroAngleFrames(tree, &fk_error);
  if (!body) return fail(fk_error);
  std::map<std::string, const UrdfJoint*> joints;
  for (const auto& j : tree.joints) joints[j.name] = &j;
  for (const auto& leg : legs) {
    for (const auto* n : {&leg.hip_joint, &leg.thigh_joint, &leg.calf_joint}) {
      if (!joints.count(*n)) return fail("has no joint '" + *n + "'");
    }
    if (!body->X_RL.count(leg.foot_link)) return fail("has no link '" + leg.foot_link + "'");
  }
  QuadrupedLegGeometry g;
  g.trunk_link = joints.at(legs[0].hip_joint)->parent;
  const Iso3 X_TR = body->X_RL.at(g.trunk_link).inverse();
  const auto below = [&](std::string link, const std::string& ancestor) {
    for (;;) {
      if (link == ancestor) return true;
      const auto it = body->parent_link.find(link);
      if (it == body->parent_link.end()) return false;
      link = it->second;
    }
  };
  const auto fmt = [](const Vec3& v) {
    std::ostringstream os;
    os << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
    return os.str();
  };
  const std::string kModel = "; the closed-form leg model (model/leg_kinematics.hpp) would give wrong joint torques";
  std::array<Vec3, kNumFeet> dims = ZeroVec3s();  // (d, l1, l2) per leg
  for (size_t f = 0; f < legs.size(); ++f) {
    const UrdfLegNames& leg = legs[f];
    const std::string who = "leg " + std::string(kFootNames[f]) + ": ";
    const UrdfJoint& hip = *joints.at(leg.hip_joint);
    const UrdfJoint& thigh = *joints.at(leg.thigh_joint);
    const UrdfJoint& calf = *joints.at(leg.calf_joint);
    if (hip.parent != g.trunk_link) {
      return fail(who + "hip joint '" + hip.name + "' hangs from link '" + hip.parent + "', not from the trunk '" +
                  g.trunk_link + "' that the " + kFootNames[0] + " hip joint hangs from");
    }
    if (!below(thigh.parent, hip.child)) return fail(who + "thigh joint '" + thigh.name + "' is not below the hip joint '" + hip.name + "'");
    if (!below(calf.parent, thigh.child)) return fail(who + "calf joint '" + calf.name + "' is not below the thigh joint '" + thigh.name + "'");
    if (!below(leg.foot_link, calf.child)) return fail(who + "foot link '" + leg.foot_link + "' is not below the calf joint '" + calf.name + "'");
    for (const UrdfJoint* j : {&hip, &thigh, &calf}) {
      if (j->type != JointType::kRevolute) return fail(who + "joint '" + j->name + "' is not revolute" + kModel);
    }
    const auto frame = [&](const std::string& link) { return X_TR * body->X_RL.at(link); };
    const std::array<Vec3, 3> want = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitY()};
    const std::array<const UrdfJoint*, 3> chain = {&hip, &thigh, &calf};
    for (size_t k = 0; k < 3; ++k) {
      const Vec3 axis_T = frame(chain[k]->child).linear() * chain[k]->axis;
      if ((axis_T - want[k]).norm() > kTol) {
        return fail(who + "joint '" + chain[k]->name + "' turns about " + fmt(axis_T) + " in the trunk frame at zero angles, not " +
                    fmt(want[k]) + (k == 0 ? " (abduction about +x)" : " (flexion about +y)") + kModel);
      }
    }
    const Vec3 p_hip = frame(hip.child).translation(), p_thigh = frame(thigh.child).translation();
    const Vec3 p_knee = frame(calf.child).translation(), p_foot = frame(leg.foot_link).translation();
    const double side = (f == 0 || f == 2) ? 1.0 : -1.0;
    const Vec3 a = p_thigh - p_hip, b = p_knee - p_thigh, c = p_foot - p_knee;
    if (std::abs(a.x()) > kTol || std::abs(a.z()) > kTol || side * a.y() < -kTol) {
      return fail(who + "the thigh joint '" + thigh.name + "' is at " + fmt(a) + " from the hip joint, trunk frame; the leg model needs it beside the hip along " +
                  (side > 0 ? "+y" : "-y") + " only (outwards)" + kModel);
    }
    if (std::abs(b.x()) > kTol || std::abs(b.y()) > kTol || !(b.z() < 0.0)) {
      return fail(who + "the calf joint '" + calf.name + "' is at " + fmt(b) + " from the thigh joint at zero angles; the leg model needs it straight below (along -z)" + kModel);
    }
    if (std::abs(c.x()) > kTol || std::abs(c.y()) > kTol || !(c.z() < 0.0)) {
      return fail(who + "the foot link '" + leg.foot_link + "' is at " + fmt(c) + " from the calf joint at zero angles; the leg model needs it straight below (along -z)" + kModel);
    }
    dims[f] = Vec3(std::abs(a.y()), -b.z(), -c.z());
    g.hip_T[f] = p_hip;
  }
  for (size_t f = 1; f < dims.size(); ++f) {
    const Vec3 diff = dims[f] - dims[0];
    if (diff.cwiseAbs().maxCoeff() > kTol) {
      return fail("leg " + std::string(kFootNames[f]) + " has (hip offset, thigh, calf) = " + fmt(dims[f]) + " m, leg " +
                  kFootNames[0] + " " + fmt(dims[0]) + " m: the robot description has one leg geometry for all four legs");
    }
  }
  Vec3 mean = Vec3::Zero();
  for (const Vec3& d : dims) mean += d / kNumFeet;
  g.hip_offset = mean.x();
  g.thigh_length = mean.y();
  g.calf_length = mean.z();
  return g;
}

std::optional<UrdfLumped> LumpQuadrupedUrdf(const std::string& path, const QuadrupedLegNames& legs,
                                            double hip_angle, double thigh_angle, double calf_angle,
                                            std::string* error) {
  const auto tree = ReadUrdf(path, error);
  if (!tree) return std::nullopt;
  return LumpQuadrupedTree(*tree, path, legs, hip_angle, thigh_angle, calf_angle, error);
}

}  // namespace caravan
