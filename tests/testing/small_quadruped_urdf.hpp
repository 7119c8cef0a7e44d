#pragma once
// A small hand-written quadruped URDF for the tests of robots given by their own URDF (issue 13, item 5):
// ANYmal-style names (LF_HAA, LF_HFE, LF_KFE, LF_FOOT), masses and lengths unlike the shipped robots,
// and decoys for the naming convention (a fixed joint named like a hip, a leaf link beside the foot).
#include <array>
#include <sstream>
#include <string>

#include "caravan/model/team.hpp"

namespace caravan::testing {

// The test robot's numbers (none of them a shipped robot's).
inline constexpr double kTrunkMass = 9.0, kHipMass = 0.6, kThighMass = 0.9, kShankMass = 0.25, kFootMass = 0.05;
inline constexpr double kHipX = 0.26, kHipY = 0.09;  // hip joints at (+-kHipX, +-kHipY, 0) in the trunk frame
inline constexpr double kD = 0.07, kL1 = 0.22, kL2 = 0.24;
inline constexpr double kThighCom = 0.08, kShankCom = 0.1;  // along -z of their links
inline const Vec3 kTrunkCom(0.012, -0.004, 0.021);
inline const Vec3 kTrunkInertia(0.05, 0.17, 0.19);
inline const Vec3 kHipInertia(4e-4, 6e-4, 5e-4), kThighInertia(3e-3, 3.2e-3, 6e-4), kShankInertia(8e-4, 9e-4, 5e-5);
inline constexpr double kHaaEffort = 33.0, kHfeEffort = 44.0, kKfeEffort = 55.0;
inline constexpr std::array<const char*, kNumFeet> kLegs = {"LF", "RF", "LH", "RH"};
inline constexpr std::array<double, kNumFeet> kSide = {1.0, -1.0, 1.0, -1.0}, kFront = {1.0, 1.0, -1.0, -1.0};

inline std::string V(const Vec3& v) {
  std::ostringstream os;
  os.precision(17);
  os << v.x() << " " << v.y() << " " << v.z();
  return os.str();
}

inline std::string Inertial(double mass, const Vec3& com, const Vec3& diag) {
  std::ostringstream os;
  os.precision(17);
  os << "<inertial><origin xyz=\"" << V(com) << "\"/><mass value=\"" << mass << "\"/><inertia ixx=\"" << diag.x()
     << "\" ixy=\"0\" ixz=\"0\" iyy=\"" << diag.y() << "\" iyz=\"0\" izz=\"" << diag.z() << "\"/></inertial>";
  return os.str();
}

struct DogOptions {
  bool rh_foot = true;              // the RH leg has its foot link
  Vec3 lh_thigh_axis = Vec3::UnitY();  // the LH hip-flexion axis
  double rf_calf_length = kL2;
};

// The URDF text; `o` breaks it in one place for the error tests.
inline std::string DogUrdf(const DogOptions& o = {}) {
  std::ostringstream u;
  u.precision(17);
  u << "<?xml version=\"1.0\"?>\n<robot name=\"my_dog\">\n";
  u << "<link name=\"base\"/>\n<joint name=\"base_to_trunk\" type=\"fixed\"><parent link=\"base\"/>"
       "<child link=\"trunk\"/></joint>\n";
  u << "<link name=\"trunk\">" << Inertial(kTrunkMass, kTrunkCom, kTrunkInertia)
    << "<collision><origin xyz=\"0 0 0.01\"/><geometry><box size=\"0.6 0.2 0.12\"/></geometry></collision></link>\n";
  for (size_t f = 0; f < kNumFeet; ++f) {
    const std::string L = kLegs[f];
    const double s = kSide[f];
    const double l2 = f == 1 ? o.rf_calf_length : kL2;
    const Vec3 axis = f == 2 ? o.lh_thigh_axis : Vec3::UnitY();
    u << "<link name=\"" << L << "_hip\">" << Inertial(kHipMass, Vec3(0.0, s * 0.03, 0.0), kHipInertia) << "</link>\n";
    u << "<joint name=\"" << L << "_HAA\" type=\"revolute\"><origin xyz=\"" << V(Vec3(kFront[f] * kHipX, s * kHipY, 0.0))
      << "\"/><parent link=\"trunk\"/><child link=\"" << L << "_hip\"/><axis xyz=\"1 0 0\"/>"
      << "<limit lower=\"-1\" upper=\"1\" effort=\"" << kHaaEffort << "\" velocity=\"20\"/></joint>\n";
    u << "<link name=\"" << L << "_hip_cover\"/><joint name=\"" << L << "_hip_cover_joint\" type=\"fixed\">"
      << "<parent link=\"" << L << "_hip\"/><child link=\"" << L << "_hip_cover\"/></joint>\n";
    u << "<link name=\"" << L << "_thigh\">" << Inertial(kThighMass, Vec3(0.0, 0.0, -kThighCom), kThighInertia)
      << "</link>\n";
    u << "<joint name=\"" << L << "_HFE\" type=\"revolute\"><origin xyz=\"" << V(Vec3(0.0, s * kD, 0.0))
      << "\"/><parent link=\"" << L << "_hip\"/><child link=\"" << L << "_thigh\"/><axis xyz=\"" << V(axis) << "\"/>"
      << "<limit lower=\"-3\" upper=\"3\" effort=\"" << kHfeEffort << "\" velocity=\"20\"/></joint>\n";
    u << "<link name=\"" << L << "_shank\">" << Inertial(kShankMass, Vec3(0.0, 0.0, -kShankCom), kShankInertia)
      << "</link>\n";
    u << "<joint name=\"" << L << "_KFE\" type=\"revolute\"><origin xyz=\"" << V(Vec3(0.0, 0.0, -kL1))
      << "\"/><parent link=\"" << L << "_thigh\"/><child link=\"" << L << "_shank\"/><axis xyz=\"0 1 0\"/>"
      << "<limit lower=\"-3\" upper=\"0\" effort=\"" << kKfeEffort << "\" velocity=\"20\"/></joint>\n";
    u << "<link name=\"" << L << "_shank_cover\"/><joint name=\"" << L << "_shank_cover_joint\" type=\"fixed\">"
      << "<origin xyz=\"0 0.01 -0.05\"/><parent link=\"" << L << "_shank\"/><child link=\"" << L
      << "_shank_cover\"/></joint>\n";
    if (f != 3 || o.rh_foot) {
      u << "<link name=\"" << L << "_FOOT\">" << Inertial(kFootMass, Vec3::Zero(), Vec3::Constant(1e-5))
        << "<collision><geometry><sphere radius=\"0.02\"/></geometry></collision></link>\n";
      u << "<joint name=\"" << L << "_foot_joint\" type=\"fixed\"><origin xyz=\"" << V(Vec3(0.0, 0.0, -l2))
        << "\"/><parent link=\"" << L << "_shank\"/><child link=\"" << L << "_FOOT\"/></joint>\n";
    }
  }
  u << "</robot>\n";
  return u.str();
}

}  // namespace caravan::testing
