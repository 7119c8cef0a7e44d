// URDF reading and mass lumping (tinyxml2): links' <inertial> and <collision> primitives (box,
// cylinder, sphere; meshes are skipped), joints' origin, axis, type, parent, child, limits and dynamics.
#include <tinyxml2.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <set>
#include <sstream>

#include "caravan/model/presets.hpp"
#include "caravan/model/urdf.hpp"

namespace caravan {
namespace {

using Iso3 = Eigen::Isometry3d;

class ParseError {
 public:
  explicit ParseError(std::string what) : what_(std::move(what)) {}
  const std::string& what() const { return what_; }

 private:
  std::string what_;
};

// "x y z" (exactly n numbers) -> values; throws naming the element and attribute.
std::vector<double> ParseNumbers(const char* text, size_t n, const std::string& where) {
  std::vector<double> out;
  const char* p = text;
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    if (*p == '\0') break;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || errno == ERANGE || !std::isfinite(v)) {
      throw ParseError(where + " = \"" + text + "\" is not a list of " + std::to_string(n) + " numbers");
    }
    out.push_back(v);
    p = end;
  }
  if (out.size() != n) {
    throw ParseError(where + " = \"" + text + "\" has " + std::to_string(out.size()) + " numbers, expected " +
                     std::to_string(n));
  }
  return out;
}

Vec3 ParseVec3(const char* text, const std::string& where) {
  const auto v = ParseNumbers(text, 3, where);
  return Vec3(v[0], v[1], v[2]);
}

double ParseDouble(const tinyxml2::XMLElement* e, const char* attribute, const std::string& where,
                   std::optional<double> fallback) {
  const char* text = e->Attribute(attribute);
  if (text == nullptr) {
    if (fallback) return *fallback;
    throw ParseError(where + " lacks the attribute '" + attribute + "'");
  }
  return ParseNumbers(text, 1, where + "@" + attribute)[0];
}

// URDF's rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
Mat3 RotationFromRpy(const Vec3& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

// <origin xyz rpy> (both optional, default zero); identity when the element is absent.
Iso3 ParseOrigin(const tinyxml2::XMLElement* parent, const std::string& where) {
  Iso3 x = Iso3::Identity();
  const auto* origin = parent->FirstChildElement("origin");
  if (origin == nullptr) return x;
  if (const char* xyz = origin->Attribute("xyz")) x.translation() = ParseVec3(xyz, where + "/origin@xyz");
  if (const char* rpy = origin->Attribute("rpy"))
    x.linear() = RotationFromRpy(ParseVec3(rpy, where + "/origin@rpy"));
  return x;
}

UrdfLink ParseLink(const tinyxml2::XMLElement* e) {
  UrdfLink link;
  const char* name = e->Attribute("name");
  if (name == nullptr || *name == '\0') {
    throw ParseError("a <link> on line " + std::to_string(e->GetLineNum()) + " has no name");
  }
  link.name = name;
  const std::string where = "link '" + link.name + "'";
  if (const auto* in = e->FirstChildElement("inertial")) {
    UrdfInertial inertial;
    inertial.X_LI = ParseOrigin(in, where + "/inertial");
    const auto* mass = in->FirstChildElement("mass");
    if (mass == nullptr) throw ParseError(where + "/inertial has no <mass>");
    inertial.mass = ParseDouble(mass, "value", where + "/inertial/mass", std::nullopt);
    if (inertial.mass < 0.0) throw ParseError(where + "/inertial/mass is negative");
    const auto* inertia = in->FirstChildElement("inertia");
    if (inertia == nullptr) throw ParseError(where + "/inertial has no <inertia>");
    const std::string iw = where + "/inertial/inertia";
    const double ixx = ParseDouble(inertia, "ixx", iw, std::nullopt);
    const double iyy = ParseDouble(inertia, "iyy", iw, std::nullopt);
    const double izz = ParseDouble(inertia, "izz", iw, std::nullopt);
    const double ixy = ParseDouble(inertia, "ixy", iw, 0.0);
    const double ixz = ParseDouble(inertia, "ixz", iw, 0.0);
    const double iyz = ParseDouble(inertia, "iyz", iw, 0.0);
    inertial.inertia_I << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
    link.inertial = inertial;
  }
  for (const auto* collision = e->FirstChildElement("collision"); collision;
       collision = collision->NextSiblingElement("collision")) {
    const auto* geometry = collision->FirstChildElement("geometry");
    if (geometry == nullptr) continue;
    const std::string cw = where + "/collision/geometry";
    UrdfCollision c;
    c.X_LG = ParseOrigin(collision, where + "/collision");
    if (const auto* box = geometry->FirstChildElement("box")) {
      const char* size = box->Attribute("size");
      if (size == nullptr) throw ParseError(cw + "/box has no size");
      c.shape = UrdfShape::kBox;
      c.size = ParseVec3(size, cw + "/box@size");
      if (!link.box_size) link.box_size = c.size;
    } else if (const auto* cyl = geometry->FirstChildElement("cylinder")) {
      c.shape = UrdfShape::kCylinder;
      c.size = Vec3(ParseDouble(cyl, "radius", cw + "/cylinder", std::nullopt),
                    ParseDouble(cyl, "length", cw + "/cylinder", std::nullopt), 0.0);
    } else if (const auto* sph = geometry->FirstChildElement("sphere")) {
      c.shape = UrdfShape::kSphere;
      c.size = Vec3(ParseDouble(sph, "radius", cw + "/sphere", std::nullopt), 0.0, 0.0);
    } else {
      continue;  // a mesh: not needed (the shipped URDFs collide with primitives only)
    }
    if (!(c.size.minCoeff() >= 0.0) || !(c.size.x() > 0.0)) throw ParseError(cw + " has a non-positive size");
    link.collisions.push_back(c);
  }
  return link;
}

UrdfJoint ParseJoint(const tinyxml2::XMLElement* e) {
  UrdfJoint joint;
  const char* name = e->Attribute("name");
  if (name == nullptr || *name == '\0') {
    throw ParseError("a <joint> on line " + std::to_string(e->GetLineNum()) + " has no name");
  }
  joint.name = name;
  const std::string where = "joint '" + joint.name + "'";
  const char* type = e->Attribute("type");
  if (type == nullptr) throw ParseError(where + " has no type");
  const std::string t = type;
  if (t == "revolute" || t == "continuous") {
    joint.type = JointType::kRevolute;
  } else if (t == "prismatic") {
    joint.type = JointType::kPrismatic;
  } else if (t == "fixed" || t == "floating" || t == "planar") {
    // A floating or planar joint at its zero configuration is rigid, which is all lumping needs.
    joint.type = JointType::kFixed;
  } else {
    throw ParseError(where + " has the unknown type '" + t + "'");
  }
  const auto link_of = [&](const char* tag) {
    const auto* el = e->FirstChildElement(tag);
    const char* l = el != nullptr ? el->Attribute("link") : nullptr;
    if (l == nullptr || *l == '\0') throw ParseError(where + " has no <" + tag + " link=...>");
    return std::string(l);
  };
  joint.parent = link_of("parent");
  joint.child = link_of("child");
  joint.X_PJ = ParseOrigin(e, where);
  if (t == "continuous") joint.continuous = true;
  if (const auto* limit = e->FirstChildElement("limit"); limit != nullptr && joint.type != JointType::kFixed) {
    joint.effort = ParseDouble(limit, "effort", where + "/limit", 0.0);
    joint.velocity = ParseDouble(limit, "velocity", where + "/limit", 0.0);
    if (!joint.continuous) {
      joint.lower = ParseDouble(limit, "lower", where + "/limit", 0.0);
      joint.upper = ParseDouble(limit, "upper", where + "/limit", 0.0);
      joint.limited = joint.upper > joint.lower;
    }
  }
  if (const auto* dyn = e->FirstChildElement("dynamics")) {
    joint.damping = ParseDouble(dyn, "damping", where + "/dynamics", 0.0);
    joint.friction = ParseDouble(dyn, "friction", where + "/dynamics", 0.0);
  }
  if (const auto* axis = e->FirstChildElement("axis")) {
    if (const char* xyz = axis->Attribute("xyz")) {
      const Vec3 a = ParseVec3(xyz, where + "/axis@xyz");
      if (a.norm() < 1e-12) throw ParseError(where + "/axis is zero");
      joint.axis = a.normalized();
    }
  }
  return joint;
}

UrdfTree ParseUrdfFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw ParseError("cannot open URDF file '" + path + "'");
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw ParseError("URDF file '" + path + "' is not well-formed XML: " + doc.ErrorStr());
  }
  const auto* robot = doc.RootElement();
  if (robot == nullptr || std::string(robot->Name()) != "robot") {
    throw ParseError("URDF file '" + path + "' has no <robot> root element");
  }
  UrdfTree tree;
  if (const char* n = robot->Attribute("name")) tree.robot_name = n;
  try {
    // Only <robot>'s own children: <transmission> also holds <joint name=...> elements.
    for (const auto* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link")) {
      tree.links.push_back(ParseLink(e));
    }
    for (const auto* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
      tree.joints.push_back(ParseJoint(e));
    }
  } catch (const ParseError& e) {
    throw ParseError("URDF file '" + path + "': " + e.what());
  }
  if (tree.links.empty()) throw ParseError("URDF file '" + path + "' has no <link>");
  return tree;
}

Iso3 JointMotion(const UrdfJoint& joint, double q) {
  Iso3 x = Iso3::Identity();
  if (joint.type == JointType::kRevolute) x.linear() = Eigen::AngleAxisd(q, joint.axis).toRotationMatrix();
  if (joint.type == JointType::kPrismatic) x.translation() = q * joint.axis;
  return x;
}

UrdfBody Lump(const UrdfTree& tree, const std::map<std::string, double>& joint_positions,
              const std::string& path) {
  const std::string file = "URDF file '" + path + "'";
  std::map<std::string, const UrdfLink*> links;
  for (const auto& l : tree.links) {
    if (!links.emplace(l.name, &l).second) throw ParseError(file + " defines link '" + l.name + "' twice");
  }
  std::map<std::string, const UrdfJoint*> joints;
  std::map<std::string, std::vector<const UrdfJoint*>> children;
  std::set<std::string> has_parent;
  for (const auto& j : tree.joints) {
    if (!joints.emplace(j.name, &j).second) throw ParseError(file + " defines joint '" + j.name + "' twice");
    for (const auto* l : {&j.parent, &j.child}) {
      if (!links.count(*l))
        throw ParseError(file + ": joint '" + j.name + "' names the unknown link '" + *l + "'");
    }
    if (!has_parent.insert(j.child).second) {
      throw ParseError(file + ": link '" + j.child + "' is the child of more than one joint");
    }
    children[j.parent].push_back(&j);
  }
  for (const auto& [name, q] : joint_positions) {
    const auto it = joints.find(name);
    if (it == joints.end()) throw ParseError(file + " has no joint '" + name + "'");
    if (it->second->type == JointType::kFixed) {
      throw ParseError(file + ": joint '" + name + "' is not movable but was given a position");
    }
    if (!std::isfinite(q)) throw ParseError(file + ": the position of joint '" + name + "' is not finite");
  }
  std::vector<std::string> roots;
  for (const auto& l : tree.links) {
    if (!has_parent.count(l.name)) roots.push_back(l.name);
  }
  if (roots.size() != 1) {
    std::string names;
    for (const auto& r : roots) names += (names.empty() ? "" : ", ") + r;
    throw ParseError(file + " is not one tree: " + std::to_string(roots.size()) + " root links (" + names +
                     ")");
  }

  UrdfBody body;
  body.robot_name = tree.robot_name;
  body.root_link = roots.front();
  // Forward kinematics, breadth first from the root: X_RC = X_RP * X_PJ * motion(q).
  body.X_RL[body.root_link] = Iso3::Identity();
  std::deque<std::string> queue = {body.root_link};
  while (!queue.empty()) {
    const std::string parent = queue.front();
    queue.pop_front();
    const auto it = children.find(parent);
    if (it == children.end()) continue;
    for (const UrdfJoint* j : it->second) {
      const auto q_it = joint_positions.find(j->name);
      const double q = q_it == joint_positions.end() ? 0.0 : q_it->second;
      body.X_RL[j->child] = body.X_RL[parent] * j->X_PJ * JointMotion(*j, q);
      body.parent_link[j->child] = parent;
      body.joint_child[j->name] = j->child;
      queue.push_back(j->child);
    }
  }
  if (body.X_RL.size() != links.size()) {
    throw ParseError(file + " is not one tree: some links are not reachable from '" + body.root_link + "'");
  }

  // Total mass and CoM, then the composite inertia about the CoM (parallel-axis theorem).
  double mass = 0.0;
  Vec3 first_moment = Vec3::Zero();
  for (const auto& l : tree.links) {
    if (!l.inertial) continue;
    mass += l.inertial->mass;
    first_moment += l.inertial->mass * (body.X_RL.at(l.name) * l.inertial->X_LI).translation();
  }
  if (!(mass > 0.0)) throw ParseError(file + " has no mass (the links' <mass> values sum to zero)");
  body.total_mass = mass;
  body.com_R = first_moment / mass;
  for (const auto& l : tree.links) {
    if (l.box_size) body.box_size[l.name] = *l.box_size;
    if (!l.inertial) continue;
    const Iso3 X_RI = body.X_RL.at(l.name) * l.inertial->X_LI;
    const Mat3 R_RI = X_RI.linear();
    const Vec3 d = X_RI.translation() - body.com_R;
    body.inertia += R_RI * l.inertial->inertia_I * R_RI.transpose() +
                    l.inertial->mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  body.inertia = 0.5 * (body.inertia + body.inertia.transpose());
  return body;
}

}  // namespace

std::optional<UrdfTree> ReadUrdf(const std::string& path, std::string* error) {
  try {
    return ParseUrdfFile(path);
  } catch (const ParseError& e) {
    if (error != nullptr) *error = e.what();
    return std::nullopt;
  }
}

std::optional<UrdfBody> LumpUrdf(const std::string& path,
                                 const std::map<std::string, double>& joint_positions, std::string* error) {
  try {
    return Lump(ParseUrdfFile(path), joint_positions, path);
  } catch (const ParseError& e) {
    if (error != nullptr) *error = e.what();
    return std::nullopt;
  }
}

std::optional<UrdfLumped> LumpQuadrupedUrdf(const std::string& path, double hip_angle, double thigh_angle,
                                            double calf_angle, std::string* error) {
  // Paper order LF RF LH RH = Unitree FL FR RL RR.
  static constexpr std::array<const char*, kNumFeet> kPrefix = {"FL", "FR", "RL", "RR"};
  static constexpr std::array<double, kNumFeet> kHipSign = {1.0, -1.0, 1.0, -1.0};
  const auto fail = [&](const std::string& message) -> std::optional<UrdfLumped> {
    if (error != nullptr) *error = message;
    return std::nullopt;
  };
  UrdfTree tree;
  try {
    tree = ParseUrdfFile(path);
  } catch (const ParseError& e) {
    return fail(e.what());
  }
  std::map<std::string, const UrdfJoint*> joints;
  for (const auto& j : tree.joints) joints[j.name] = &j;
  std::map<std::string, double> q;
  for (int f = 0; f < kNumFeet; ++f) {
    const std::string p = kPrefix[static_cast<size_t>(f)];
    for (const char* suffix : {"_hip_joint", "_thigh_joint", "_calf_joint", "_foot_fixed"}) {
      if (!joints.count(p + suffix)) {
        return fail("URDF file '" + path + "' lacks the joint '" + p + suffix +
                    "' (expected Unitree naming)");
      }
    }
    q[p + "_hip_joint"] = kHipSign[static_cast<size_t>(f)] * hip_angle;
    q[p + "_thigh_joint"] = thigh_angle;
    q[p + "_calf_joint"] = calf_angle;
  }
  const std::string trunk = joints.at("FL_hip_joint")->parent;
  for (const char* p : kPrefix) {
    if (joints.at(std::string(p) + "_hip_joint")->parent != trunk) {
      return fail("URDF file '" + path + "': the hip joints do not share one parent link");
    }
  }
  UrdfBody body;
  try {
    body = Lump(tree, q, path);
  } catch (const ParseError& e) {
    return fail(e.what());
  }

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
    const std::string p = kPrefix[static_cast<size_t>(f)];
    const Vec3 hip = p_T(p + "_hip_joint");
    const Vec3 knee_top = p_T(p + "_thigh_joint");
    const Vec3 knee = p_T(p + "_calf_joint");
    const Vec3 foot = p_T(p + "_foot_fixed");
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

}  // namespace caravan
