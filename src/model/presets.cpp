// Robot presets: data/presets/<name>.yaml names a quadruped URDF, its nominal stance, a Z1-class
// arm URDF with its mount and nominal pose, and optional overrides; LoadRobotPreset lumps both
// into the single rigid body of Assumptions 1 and 2.
#include "caravan/model/presets.hpp"

#include "caravan/model/urdf.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

namespace caravan {
namespace {

namespace fs = std::filesystem;

class PresetError {
 public:
  explicit PresetError(std::string what, std::string key = {}) : what_(std::move(what)), key_(std::move(key)) {}
  const std::string& what() const { return what_; }
  const std::string& key() const { return key_; }  ///< the dotted key at fault, when known

 private:
  std::string what_;
  std::string key_;
};

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// Typed access to one preset file; every error names the file, the line and the dotted key.
class PresetReader {
 public:
  explicit PresetReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key, const std::string& message) const {
    std::ostringstream os;
    os << file_;
    if (node.IsDefined() && node.Mark().line >= 0) os << ":" << node.Mark().line + 1;
    os << ": key '" << key << "' " << message;
    throw PresetError(os.str(), key);
  }

  // The map at `key`; rejects keys outside `allowed` so that a typo does not pass silently.
  void CheckKeys(const YAML::Node& map, const std::string& key, const std::set<std::string>& allowed) const {
    if (!map.IsMap()) Fail(map, key, "must be a map");
    for (const auto& kv : map) {
      const auto k = kv.first.as<std::string>();
      if (!allowed.count(k)) {
        std::vector<std::string> names(allowed.begin(), allowed.end());
        Fail(kv.first, key.empty() ? k : key + "." + k,
             "is not a known key (expected one of: " + Join(names) + ")");
      }
    }
  }

  YAML::Node Required(const YAML::Node& map, const std::string& parent, const std::string& key) const {
    const YAML::Node node = map[key];
    if (!node.IsDefined() || node.IsNull()) Fail(map, Dotted(parent, key), "is missing");
    return node;
  }

  double Number(const YAML::Node& node, const std::string& key) const {
    double v = 0.0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, v) || !std::isfinite(v)) {
      Fail(node, key, "must be a finite number");
    }
    return v;
  }

  double RequiredNumber(const YAML::Node& map, const std::string& parent, const std::string& key) const {
    return Number(Required(map, parent, key), Dotted(parent, key));
  }

  std::string RequiredString(const YAML::Node& map, const std::string& parent, const std::string& key) const {
    const YAML::Node node = Required(map, parent, key);
    if (!node.IsScalar() || node.Scalar().empty())
      Fail(node, Dotted(parent, key), "must be a non-empty string");
    return node.Scalar();
  }

  std::vector<double> Numbers(const YAML::Node& node, const std::string& key,
                              const std::vector<size_t>& sizes) const {
    std::string expected;
    for (const size_t s : sizes) expected += (expected.empty() ? "" : " or ") + std::to_string(s);
    if (!node.IsSequence() || std::find(sizes.begin(), sizes.end(), node.size()) == sizes.end()) {
      Fail(node, key, "must be a list of " + expected + " numbers");
    }
    std::vector<double> out;
    for (size_t i = 0; i < node.size(); ++i)
      out.push_back(Number(node[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }

  Vec3 Vector(const YAML::Node& node, const std::string& key) const {
    const auto v = Numbers(node, key, {3});
    return Vec3(v[0], v[1], v[2]);
  }

  static std::string Dotted(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

// Composite inertia about the common CoM of two bodies (parallel-axis theorem), all in one frame.
struct MassProperties {
  double mass = 0.0;
  Vec3 com = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();  // about com
};

MassProperties Combine(const MassProperties& a, const MassProperties& b) {
  MassProperties out;
  out.mass = a.mass + b.mass;
  out.com = (a.mass * a.com + b.mass * b.com) / out.mass;
  out.inertia.setZero();
  for (const auto* body : {&a, &b}) {
    const Vec3 d = body->com - out.com;
    out.inertia += body->inertia + body->mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  return out;
}

// Sum of the segment lengths from the shoulder joint down the chain to the hand point: the
// arm's reach when fully stretched (an upper bound on any shoulder-to-hand distance).
double StretchedArmLength(const UrdfBody& arm, const std::string& shoulder_link, const std::string& hand_link,
                          const Vec3& hand_point_R, bool* on_chain) {
  double length = 0.0;
  Vec3 below = hand_point_R;
  std::string link = hand_link;
  while (true) {
    const Vec3 here = arm.X_RL.at(link).translation();
    length += (below - here).norm();
    if (link == shoulder_link) {
      *on_chain = true;
      return length;
    }
    const auto it = arm.parent_link.find(link);
    if (it == arm.parent_link.end()) {
      *on_chain = false;
      return length;
    }
    below = here;
    link = it->second;
  }
}

std::string CheckInertiaMatrix(const Mat3& inertia) {
  if (!inertia.allFinite()) return "has a non-finite entry";
  if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + inertia.norm())) {
    return "is not symmetric";
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  const Vec3 l = eig.eigenvalues();
  if (l.minCoeff() <= 0.0) return "is not positive definite";
  // Principal moments of a physical body satisfy the triangle inequality.
  if (l(0) + l(1) < l(2) * (1.0 - 1e-9)) return "violates the triangle inequality of principal moments";
  return {};
}

// A preset from its YAML map (a file's, or one LoadRobotFromUrdf writes). `legs`: the leg names to lump
// with (null: Unitree naming); `arm_optional`: no `arm` key means a robot without an arm.
RobotPresetDetails BuildPreset(const YAML::Node& root, const PresetReader& in, const std::string& data_dir,
                               const QuadrupedLegNames* legs, bool arm_optional) {
  RobotPresetDetails details;
  details.file = in.file();
  RobotDescription& robot = details.robot;
  in.CheckKeys(root, "", {"name", "urdf", "stance", "leg_reach_margin", "arm", "body_size", "overrides"});
  const auto resolve = [&](const std::string& p) {
    return fs::path(p).is_absolute() ? p : (fs::path(data_dir) / p).string();
  };

  robot.name = in.RequiredString(root, "", "name");

  // The quadruped at its nominal stance.
  const YAML::Node stance = in.Required(root, "", "stance");
  in.CheckKeys(stance, "stance", {"hip", "thigh", "calf"});
  const double hip = in.RequiredNumber(stance, "stance", "hip");
  const double thigh = in.RequiredNumber(stance, "stance", "thigh");
  const double calf = in.RequiredNumber(stance, "stance", "calf");
  std::string error;
  const std::string quad_urdf = resolve(in.RequiredString(root, "", "urdf"));
  const auto quad = legs != nullptr ? LumpQuadrupedUrdf(quad_urdf, *legs, hip, thigh, calf, &error)
                                    : LumpQuadrupedUrdf(quad_urdf, hip, thigh, calf, &error);
  if (!quad) in.Fail(root["urdf"], "urdf", "is unusable: " + error);
  details.urdf = quad_urdf;
  // The leg names the lumping used: Unitree's, with each foot the child of its *_foot_fixed joint.
  if (const auto tree = ReadUrdf(quad_urdf, &error)) {
    if (legs != nullptr) {
      details.legs = *legs;
    } else {
      for (auto& leg : details.legs) {
        const std::string fixed = leg.hip_joint.substr(0, 2) + "_foot_fixed";
        for (const UrdfJoint& j : tree->joints) {
          if (j.name == fixed) leg.foot_link = j.child;
        }
      }
    }
    for (const UrdfJoint& j : tree->joints) {
      if (j.name == details.legs[0].hip_joint) details.trunk_link = j.parent;
    }
  }

  // The arm at its nominal pose, mounted on the trunk.
  const bool has_arm = !arm_optional || root["arm"].IsDefined();
  const YAML::Node arm_node = has_arm ? in.Required(root, "", "arm") : YAML::Node();
  std::map<std::string, double> arm_q;
  std::string arm_urdf, hand_link;
  std::optional<UrdfBody> arm;
  Eigen::Isometry3d X_TA = Eigen::Isometry3d::Identity();  // arm root frame A in the trunk frame T
  Vec3 hand_point_L = Vec3::Zero(), hand_A = Vec3::Zero(), shoulder_A = Vec3::Zero();
  double stretched = 0.0;
  if (has_arm) {
    in.CheckKeys(
        arm_node, "arm",
        {"urdf", "mount_xyz", "mount_rpy", "joints", "shoulder_joint", "hand_link", "hand_point", "reach"});
    if (const YAML::Node joints = arm_node["joints"]; joints.IsDefined()) {
      if (!joints.IsMap()) in.Fail(joints, "arm.joints", "must be a map of joint name to angle");
      for (const auto& kv : joints) {
        const auto k = kv.first.as<std::string>();
        arm_q[k] = in.Number(kv.second, "arm.joints." + k);
      }
    }
    arm_urdf = resolve(in.RequiredString(arm_node, "arm", "urdf"));
    const auto arm_at_zero = LumpUrdf(arm_urdf, {}, &error);
    if (!arm_at_zero) in.Fail(arm_node["urdf"], "arm.urdf", "is unusable: " + error);
    for (const auto& [joint, q] : arm_q) {
      if (!arm_at_zero->joint_child.count(joint)) {
        in.Fail(arm_node["joints"][joint], "arm.joints." + joint, "names no joint of " + arm_urdf);
      }
    }
    arm = LumpUrdf(arm_urdf, arm_q, &error);
    if (!arm) in.Fail(arm_node["joints"], "arm.joints", "is unusable: " + error);
    X_TA.translation() = in.Vector(in.Required(arm_node, "arm", "mount_xyz"), "arm.mount_xyz");
    if (const YAML::Node rpy = arm_node["mount_rpy"]; rpy.IsDefined()) {
      const Vec3 r = in.Vector(rpy, "arm.mount_rpy");
      X_TA.linear() = (Eigen::AngleAxisd(r.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(r.y(), Vec3::UnitY()) *
                       Eigen::AngleAxisd(r.x(), Vec3::UnitX()))
                          .toRotationMatrix();
    }
    const std::string shoulder_joint = in.RequiredString(arm_node, "arm", "shoulder_joint");
    const auto shoulder_it = arm->joint_child.find(shoulder_joint);
    if (shoulder_it == arm->joint_child.end()) {
      in.Fail(arm_node["shoulder_joint"], "arm.shoulder_joint", "names no joint of the arm URDF");
    }
    hand_link = in.RequiredString(arm_node, "arm", "hand_link");
    if (!arm->X_RL.count(hand_link))
      in.Fail(arm_node["hand_link"], "arm.hand_link", "names no link of the arm URDF");
    if (const YAML::Node p = arm_node["hand_point"]; p.IsDefined())
      hand_point_L = in.Vector(p, "arm.hand_point");
    hand_A = arm->X_RL.at(hand_link) * hand_point_L;
    shoulder_A = arm->X_RL.at(shoulder_it->second).translation();
    bool on_chain = false;
    stretched = StretchedArmLength(*arm, shoulder_it->second, hand_link, hand_A, &on_chain);
    if (!on_chain)
      in.Fail(arm_node["hand_link"], "arm.hand_link", "is not below arm.shoulder_joint in the arm's chain");
    robot.arm_reach = in.RequiredNumber(arm_node, "arm", "reach");
    if (!(robot.arm_reach > 0.0) || robot.arm_reach > stretched) {
      in.Fail(arm_node["reach"], "arm.reach",
              "must be positive and at most the stretched arm length " + std::to_string(stretched) + " m");
    }
  }

  // One body: trunk, legs and arm (Assumption 2), in trunk axes; positions relative to its CoM.
  const MassProperties quad_mp{quad->total_mass, quad->com_T, quad->inertia};
  const MassProperties lumped =
      has_arm ? Combine(quad_mp, MassProperties{arm->total_mass, X_TA * arm->com_R,
                                                X_TA.linear() * arm->inertia * X_TA.linear().transpose()})
              : quad_mp;
  robot.mass = lumped.mass;
  robot.inertia = lumped.inertia;
  details.lumped_mass = lumped.mass;
  details.lumped_inertia = lumped.inertia;
  details.arm_stretched_length = stretched;
  details.stance_hip = hip;
  details.stance_thigh = thigh;
  details.stance_calf = calf;
  details.arm_urdf = arm_urdf;
  details.arm_mount = X_TA;
  details.arm_joints = arm_q;
  details.hand_link = hand_link;
  details.hand_point = hand_point_L;
  details.com_T = lumped.com;
  // Actuator limits from the URDFs' efforts: the leg joints (the front-left leg's; Unitree legs are
  // alike), and the arm's weakest joint as a conservative bound on each axis of the hand torque.
  if (const auto tree = ReadUrdf(details.urdf, &error)) {
    const UrdfLegNames& lf = details.legs[0];
    const std::array<const std::string*, 3> leg_joints = {&lf.hip_joint, &lf.thigh_joint, &lf.calf_joint};
    for (const UrdfJoint& j : tree->joints) {
      for (int k = 0; k < 3; ++k) {
        if (j.name == *leg_joints[static_cast<size_t>(k)] && j.effort > 0.0) robot.leg_torque_limit(k) = j.effort;
      }
    }
  }
  if (const auto tree = has_arm ? ReadUrdf(arm_urdf, &error) : std::nullopt) {
    double weakest = std::numeric_limits<double>::infinity();
    for (const UrdfJoint& j : tree->joints) {
      if (j.type != JointType::kFixed && j.effort > 0.0) weakest = std::min(weakest, j.effort);
    }
    robot.hand_torque_limit = weakest;
    // The joints on the chain from the arm's root to the hand link, at the nominal pose, in the
    // trunk frame and then relative to the lumped CoM (set below with the other positions).
    std::set<std::string> chain;
    for (std::string link = hand_link;;) {
      chain.insert(link);
      const auto it = arm->parent_link.find(link);
      if (it == arm->parent_link.end()) break;
      link = it->second;
    }
    for (const UrdfJoint& j : tree->joints) {
      if (j.type != JointType::kRevolute || !chain.count(j.child) || !(j.effort > 0.0)) continue;
      const Eigen::Isometry3d X_TJ = X_TA * arm->X_RL.at(j.child);  // the joint frame = its child's frame
      // The links the joint carries: those with j.child among their ancestors (or j.child itself).
      Vec3 moment = Vec3::Zero();
      for (const UrdfLink& link : tree->links) {
        if (!link.inertial || !arm->X_RL.count(link.name)) continue;
        bool beyond = false;
        for (std::string l = link.name;;) {
          if (l == j.child) {
            beyond = true;
            break;
          }
          const auto up = arm->parent_link.find(l);
          if (up == arm->parent_link.end()) break;
          l = up->second;
        }
        if (!beyond) continue;
        const Vec3 c_T = X_TA * (arm->X_RL.at(link.name) * link.inertial->X_LI.translation());
        moment += link.inertial->mass * (c_T - X_TJ.translation());
      }
      robot.arm_joints.push_back(ArmJointLimit{j.name, (X_TJ.linear() * j.axis).normalized(), X_TJ.translation(),
                                               j.effort, moment});
    }
  }
  for (int f = 0; f < kNumFeet; ++f) {
    const auto i = static_cast<size_t>(f);
    robot.hip_B[i] = quad->hip_T[i] - lumped.com;
    details.foot_B[i] = quad->foot_T[i] - lumped.com;
  }
  if (has_arm) {
    robot.shoulder_B = X_TA * shoulder_A - lumped.com;
    for (ArmJointLimit& j : robot.arm_joints) j.origin_B -= lumped.com;
    robot.hand_offset_B = X_TA * hand_A - lumped.com;
  }
  double foot_z = 0.0;
  for (const auto& p : quad->foot_T) foot_z += p.z() / kNumFeet;
  robot.nominal_height = lumped.com.z() - foot_z;  // flat ground through the foot centres
  robot.hip_offset = quad->hip_offset;
  robot.thigh_length = quad->thigh_length;
  robot.calf_length = quad->calf_length;
  const double margin = in.RequiredNumber(root, "", "leg_reach_margin");
  if (!(margin > 0.0 && margin <= 1.0))
    in.Fail(root["leg_reach_margin"], "leg_reach_margin", "must be in (0, 1]");
  robot.leg_reach = margin * (quad->thigh_length + quad->calf_length);
  robot.body_size = quad->trunk_box;
  if (const YAML::Node b = root["body_size"]; b.IsDefined()) robot.body_size = in.Vector(b, "body_size");
  if (!(robot.body_size.minCoeff() > 0.0)) {
    in.Fail(root, "body_size", "is needed: the URDF's trunk has no collision box");
  }

  // Values that replace the lumped ones (Laikago: the paper's Table I).
  if (const YAML::Node o = root["overrides"]; o.IsDefined()) {
    in.CheckKeys(o, "overrides", {"mass", "inertia", "leg_reach"});
    if (o["mass"].IsDefined()) robot.mass = in.Number(o["mass"], "overrides.mass");
    if (o["leg_reach"].IsDefined()) robot.leg_reach = in.Number(o["leg_reach"], "overrides.leg_reach");
    if (const YAML::Node i = o["inertia"]; i.IsDefined()) {
      const auto v = in.Numbers(i, "overrides.inertia", {3, 9});
      if (v.size() == 3) {
        robot.inertia = Vec3(v[0], v[1], v[2]).asDiagonal();
      } else {
        robot.inertia = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
      }
    }
  }

  // Validation of the result.
  const YAML::Node o = root["overrides"];
  const YAML::Node mass_node = o.IsDefined() && o["mass"].IsDefined() ? o["mass"] : root;
  if (!(robot.mass > 0.0)) in.Fail(mass_node, "overrides.mass", "must be positive");
  if (const auto e = CheckInertiaMatrix(robot.inertia); !e.empty()) {
    const bool overridden = o.IsDefined() && o["inertia"].IsDefined();
    in.Fail(overridden ? o["inertia"] : root, overridden ? "overrides.inertia" : "urdf",
            "gives an inertia that " + e);
  }
  if (!(robot.leg_reach > 0.0)) in.Fail(root, "leg_reach_margin", "gives a non-positive leg_reach");
  for (int f = 0; f < kNumFeet; ++f) {
    const auto i = static_cast<size_t>(f);
    const double d = (quad->foot_T[i] - quad->hip_T[i]).norm();
    if (d >= robot.leg_reach) {
      std::ostringstream os;
      os << "puts foot " << kFootNames[i] << " " << d << " m from its hip, beyond leg_reach "
         << robot.leg_reach << " m";
      in.Fail(stance, "stance", os.str());
    }
  }
  if (!(robot.nominal_height > 0.0)) in.Fail(stance, "stance", "puts the feet above the CoM");
  if (has_arm && (robot.hand_offset_B - robot.shoulder_B).norm() > robot.arm_reach) {
    std::ostringstream os;
    os << "puts the hand " << (robot.hand_offset_B - robot.shoulder_B).norm()
       << " m from the shoulder, beyond arm.reach " << robot.arm_reach << " m";
    in.Fail(arm_node["joints"].IsDefined() ? arm_node["joints"] : arm_node, "arm.joints", os.str());
  }
  return details;
}

RobotPresetDetails LoadPresetFile(const std::string& file, const std::string& data_dir) {
  const PresetReader in(file);
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);
  } catch (const YAML::Exception& e) {
    throw PresetError(file + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  return BuildPreset(root, in, data_dir, nullptr, false);
}

}  // namespace

std::vector<std::string> RobotPresetNames() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(DataDirectory()) / "presets", ec)) {
    if (entry.is_regular_file(ec) && entry.path().extension() == ".yaml")
      names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::optional<RobotDescription> LoadRobotPreset(const std::string& name, std::string* error) {
  auto details = LoadRobotPresetDetails(name, error);
  if (!details) return std::nullopt;
  return std::move(details->robot);
}

std::optional<RobotPresetDetails> LoadRobotPresetDetails(const std::string& name, std::string* error) {
  const auto fail = [&](const std::string& message) -> std::optional<RobotPresetDetails> {
    if (error != nullptr) *error = message;
    return std::nullopt;
  };
  const std::string key = Lower(name);
  const bool plain = !key.empty() && std::all_of(key.begin(), key.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '_' || c == '-';
  });
  const std::string data_dir = DataDirectory();
  const fs::path file = fs::path(data_dir) / "presets" / (key + ".yaml");
  std::error_code ec;
  if (!plain || !fs::is_regular_file(file, ec)) {
    const std::vector<std::string> names = RobotPresetNames();
    std::string message = "unknown robot preset '";
    message.append(name).append("' (no file ").append(file.string()).append(")");
    if (names.empty()) {
      message.append("; no presets in ").append(data_dir).append(
          ": set CARAVAN_DATA_DIR to the directory that holds presets/ and robots/ (share/caravan of an install)");
    } else {
      message.append("; available: ").append(Join(names));
    }
    return fail(message);
  }
  try {
    return LoadPresetFile(file.string(), data_dir);
  } catch (const PresetError& e) {
    return fail(e.what());
  } catch (const YAML::Exception& e) {
    return fail(file.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

std::optional<RobotPresetDetails> LoadRobotFromUrdf(const UrdfRobotSpec& spec, std::string* error, std::string* key) {
  const auto fail = [&](const std::string& k, const std::string& message) -> std::optional<RobotPresetDetails> {
    if (error != nullptr) *error = message;
    if (key != nullptr) *key = k;
    return std::nullopt;
  };
  std::string e, k;
  const auto tree = ReadUrdf(spec.urdf, &e);
  if (!tree) return fail("urdf", e);
  const std::string file = "URDF file '" + spec.urdf + "'";
  const auto legs = FindQuadrupedLegs(*tree, spec.legs, &e, &k);
  if (!legs) return fail(k, file + ": " + e);
  const auto geometry = CheckClosedFormLegs(*tree, *legs, &e);
  if (!geometry) return fail("urdf", file + ": " + e);
  if (spec.arm != "z1" && spec.arm != "none") return fail("arm", "must be z1 or none, got '" + spec.arm + "'");
  if (spec.arm == "none" && spec.arm_mount) return fail("arm_mount", "needs arm: z1");

  // The preset map that a data/presets file would hold for this robot.
  YAML::Node root(YAML::NodeType::Map);
  root["name"] = tree->robot_name.empty() ? fs::path(spec.urdf).stem().string() : tree->robot_name;
  root["urdf"] = fs::absolute(spec.urdf).lexically_normal().string();
  Vec3 stance = Vec3::Zero();
  if (spec.stance) {
    stance = *spec.stance;
  } else {
    // Feet straight under the thigh joints at a fraction of the stretched leg: the law of cosines for
    // the knee, then the flexion that cancels the foot's x (leg_kinematics.hpp's LegForward).
    const double l1 = geometry->thigh_length, l2 = geometry->calf_length;
    const double D = kDefaultStanceExtension * (l1 + l2);
    stance.z() = -std::acos(std::clamp((D * D - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0));
    stance.y() = -std::atan2(l2 * std::sin(stance.z()), l1 + l2 * std::cos(stance.z()));
  }
  root["stance"]["hip"] = stance.x();
  root["stance"]["thigh"] = stance.y();
  root["stance"]["calf"] = stance.z();
  root["leg_reach_margin"] = spec.leg_reach_margin;
  // The trunk's first collision box: the drawn body, and where the Z1 sits by default.
  const UrdfLink* trunk = nullptr;
  for (const auto& l : tree->links) {
    if (l.name == geometry->trunk_link) trunk = &l;
  }
  const UrdfCollision* box = nullptr;
  for (const auto& c : trunk->collisions) {
    if (c.shape == UrdfShape::kBox && box == nullptr) box = &c;
  }
  if (box == nullptr) {
    // No box: the one spanned by the hips, as high as it is wide (drawing only).
    Vec3 lo = geometry->hip_T[0], hi = geometry->hip_T[0];
    for (const Vec3& h : geometry->hip_T) lo = lo.cwiseMin(h), hi = hi.cwiseMax(h);
    const Vec3 size(hi.x() - lo.x(), hi.y() - lo.y(), hi.y() - lo.y());
    if (!(size.minCoeff() > 0.0)) return fail("urdf", file + ": the trunk '" + trunk->name + "' has no collision box and its hips span no box");
    for (int i = 0; i < 3; ++i) root["body_size"].push_back(size(i));
  }
  if (spec.arm == "z1") {
    Vec3 mount = Vec3::Zero();
    if (spec.arm_mount) {
      mount = *spec.arm_mount;
    } else if (box != nullptr) {
      mount = box->X_LG * Vec3(0.0, 0.0, 0.5 * box->size.z());  // on top of the trunk box, at its centre
    } else {
      return fail("arm_mount", file + ": the trunk '" + trunk->name + "' has no collision box to put the Z1 on: give arm_mount");
    }
    YAML::Node arm;
    // The shipped presets' Z1 (data/presets/*.yaml): folded forward, flange level; l_h the paper's 0.4 m.
    arm["urdf"] = "robots/z1_arm.urdf";
    for (int i = 0; i < 3; ++i) arm["mount_xyz"].push_back(mount(i));
    const std::array<std::pair<const char*, double>, 6> q = {
        {{"joint1", 0.0}, {"joint2", 1.1}, {"joint3", -0.3}, {"joint4", -0.8}, {"joint5", 0.0}, {"joint6", 0.0}}};
    for (const auto& [name, angle] : q) arm["joints"][name] = angle;
    arm["shoulder_joint"] = "joint2";
    arm["hand_link"] = "link06";
    for (const double v : {0.051, 0.0, 0.0}) arm["hand_point"].push_back(v);
    arm["reach"] = 0.4;
    root["arm"] = arm;
  }
  try {
    RobotPresetDetails details = BuildPreset(root, PresetReader(file), DataDirectory(), &*legs, true);
    details.file = spec.urdf;
    return details;
  } catch (const PresetError& p) {
    const std::string& pk = p.key();
    const std::string scenario_key = pk.rfind("stance", 0) == 0 ? "stance"
                                     : pk == "leg_reach_margin" ? "leg_reach_margin"
                                     : pk.rfind("arm", 0) == 0  ? (spec.arm_mount ? "arm_mount" : "arm")
                                                                : "urdf";
    return fail(scenario_key, p.what());
  } catch (const YAML::Exception& y) {
    return fail("urdf", file + ": " + y.msg);
  }
}

}  // namespace caravan
