// The full-body plant's model and measurements (issue 9): the MJCF built from the URDFs, the initial
// pose, the terrain as a height field, and the state and wrenches the plant reports against MuJoCo's
// own equations.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <random>

#include "caravan/model/presets.hpp"
#include "caravan/model/urdf.hpp"
#include "caravan/ocp/references.hpp"
#include "caravan/sim/mujoco_model.hpp"
#include "caravan/sim/mujoco_plant.hpp"
#include "testing/scratch_dir.hpp"

namespace caravan {
namespace {

namespace fs = std::filesystem;
const fs::path kScratch = testing::AddScratchRoot("caravan_mujoco_model_test_");
inline size_t Z(int i) { return static_cast<size_t>(i); }

// A team of presets along x holding a 4.2 m beam, standing (or with `gait`), on `terrain`.
SimulationConfig TeamConfig(const std::vector<std::string>& presets, Terrain terrain = {},
                            const Gait& gait = Gait::Stand()) {
  SimulationConfig c;
  c.plant_model = "mujoco";
  c.presets = presets;
  c.terrain = std::move(terrain);
  const int R = static_cast<int>(presets.size());
  for (int i = 0; i < R; ++i) {
    std::string error;
    const auto robot = LoadRobotPreset(presets[Z(i)], &error);
    EXPECT_TRUE(robot) << error;
    c.team.robots.push_back(*robot);
    // Hands at one height for the whole team (team3.yaml's offsets).
    if (presets[Z(i)] == "laikago") c.team.robots.back().hand_offset_B = Vec3(0.293, 0.0, 0.195);
    if (presets[Z(i)] == "a1") c.team.robots.back().hand_offset_B = Vec3(0.248, 0.0, 0.347);
    if (presets[Z(i)] == "aliengo") c.team.robots.back().hand_offset_B = Vec3(0.306, 0.0, 0.231);
    HandAttachment h;
    h.p_B0 = Vec3(R == 1 ? 0.0 : 1.2 - 2.4 * i / (R - 1), 0.0, 0.0);
    c.team.payload.handles.push_back(h);
    c.gaits.emplace_back(gait);
  }
  c.team.payload.inertia = SolidBoxInertia(c.team.payload.mass, c.team.payload.size);
  c.payload_initial_position = PayloadPoseOnTerrain(c.team, c.terrain, PlanarPose{}).p;
  return c;
}

struct Loaded {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  ~Loaded() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

// Writes the model as `caravan model` does and loads it with MuJoCo's own loader, at the keyframe.
void LoadWritten(const FullBodyModel& model, const std::string& name, Loaded& out) {
  fs::create_directories(kScratch);
  const std::string path = (kScratch / (name + ".xml")).string();
  std::string error;
  ASSERT_TRUE(WriteFullBodyModel(model, path, &error)) << error;
  char err[1024] = "";
  out.m = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  ASSERT_NE(out.m, nullptr) << err;
  out.d = mj_makeData(out.m);
  ASSERT_EQ(out.m->nkey, 1);
  mj_resetDataKeyframe(out.m, out.d, 0);
  mj_forward(out.m, out.d);
}

TEST(FullBodyModel, EveryJointHasItsUrdfLimitsAndEveryRobotItsUrdfMass) {
  const SimulationConfig c = TeamConfig({"laikago", "a1", "aliengo"});
  const FullBodyModel model = BuildFullBodyModel(c);
  Loaded l;
  LoadWritten(model, "hetero", l);
  ASSERT_EQ(model.robots.size(), 3u);
  int movable = 0;
  for (size_t i = 0; i < model.robots.size(); ++i) {
    const FullBodyRobotInfo& info = model.robots[i];
    const std::string prefix = "r" + std::to_string(i + 1) + "/";
    // Mass: the robot's subtree is every URDF link of quadruped and arm (the preset's lumped mass).
    const int trunk = mj_name2id(l.m, mjOBJ_BODY, (prefix + "trunk").c_str());
    ASSERT_GE(trunk, 0);
    EXPECT_NEAR(l.m->body_subtreemass[trunk], info.details.lumped_mass, 1e-9 * info.details.lumped_mass);
    // Joints: range and actuator ctrlrange from the URDF's <limit>, for quadruped and arm alike.
    for (const std::string& urdf_path : {info.details.urdf, info.details.arm_urdf}) {
      std::string error;
      const auto tree = ReadUrdf(urdf_path, &error);
      ASSERT_TRUE(tree) << error;
      for (const UrdfJoint& j : tree->joints) {
        if (j.type == JointType::kFixed) continue;
        const int id = mj_name2id(l.m, mjOBJ_JOINT, (prefix + j.name).c_str());
        ASSERT_GE(id, 0) << prefix << j.name;
        ++movable;
        EXPECT_EQ(l.m->jnt_limited[id] != 0, j.limited) << j.name;
        if (j.limited) {
          EXPECT_DOUBLE_EQ(l.m->jnt_range[2 * id], j.lower) << j.name;
          EXPECT_DOUBLE_EQ(l.m->jnt_range[2 * id + 1], j.upper) << j.name;
        }
        const int a = mj_name2id(l.m, mjOBJ_ACTUATOR, (prefix + j.name).c_str());
        ASSERT_GE(a, 0) << j.name;
        EXPECT_EQ(l.m->actuator_trnid[2 * a], id);
        EXPECT_TRUE(l.m->actuator_ctrllimited[a]);
        EXPECT_DOUBLE_EQ(l.m->actuator_ctrlrange[2 * a + 1], j.effort) << j.name;
        EXPECT_DOUBLE_EQ(l.m->actuator_ctrlrange[2 * a], -j.effort) << j.name;
      }
    }
    EXPECT_EQ(info.leg_joints.size(), 12u);
    EXPECT_EQ(info.arm_joints.size(), 6u);
    EXPECT_EQ(FullBodyJointNames(c)[i].size(), 18u);
  }
  EXPECT_EQ(movable, 3 * 18);
  EXPECT_EQ(l.m->nu, 3 * 18);
  EXPECT_EQ(l.m->nv, 3 * (6 + 18) + 6);
  // The payload: a free box with the mass given and a physical inertia.
  const int payload = mj_name2id(l.m, mjOBJ_BODY, "payload");
  EXPECT_DOUBLE_EQ(l.m->body_mass[payload], c.team.payload.mass);
  const Vec3 I(l.m->body_inertia[3 * payload], l.m->body_inertia[3 * payload + 1], l.m->body_inertia[3 * payload + 2]);
  EXPECT_GE(I[0] + I[1], I[2]);
  EXPECT_GE(I[1] + I[2], I[0]);
  EXPECT_GE(I[0] + I[2], I[1]);
}

TEST(FullBodyModel, StartsWithFeetOnTheInitialFootholdsAndTheGraspsClosed) {
  const SimulationConfig c = TeamConfig({"laikago", "laikago"});
  const FullBodyModel model = BuildFullBodyModel(c);
  Loaded l;
  LoadWritten(model, "pair", l);
  TeamState x0;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u0;
  InitialTeamState(c, x0, feet, u0);
  for (int i = 1; i <= 2; ++i) {
    const std::string prefix = "r" + std::to_string(i) + "/";
    for (int f = 0; f < kNumFeet; ++f) {
      const int site = mj_name2id(l.m, mjOBJ_SITE, (prefix + "foot_" + kFootNames[Z(f)]).c_str());
      ASSERT_GE(site, 0);
      const Vec3 centre(l.d->site_xpos[3 * site], l.d->site_xpos[3 * site + 1], l.d->site_xpos[3 * site + 2]);
      const Vec3 expected = feet[Z(i - 1)][Z(f)] + model.robots[Z(i - 1)].foot_radius[Z(f)] * Vec3::UnitZ();
      EXPECT_LT((centre - expected).norm(), 1e-3) << prefix << kFootNames[Z(f)];
    }
    // The hand's grasp point sits on the handle: the weld holds it with no violation.
    const int hand = mj_name2id(l.m, mjOBJ_SITE, (prefix + "hand").c_str());
    const Vec3 grasp(l.d->site_xpos[3 * hand], l.d->site_xpos[3 * hand + 1], l.d->site_xpos[3 * hand + 2]);
    const Vec3 handle = x0[0].p + x0[0].q * c.team.payload.handles[Z(i - 1)].p_B0;
    EXPECT_LT((grasp - handle).norm(), 1e-6) << "robot " << i;
  }
  int weld_rows = 0;
  for (int r = 0; r < l.d->nefc; ++r) {
    if (l.d->efc_type[r] != mjCNSTR_EQUALITY) continue;
    ++weld_rows;
    EXPECT_LT(std::abs(l.d->efc_pos[r]), 1e-9) << "row " << r;
  }
  EXPECT_EQ(weld_rows, 2 * 6);
}

TEST(FullBodyModel, HeightFieldFollowsTheRampAndCutsTheDitches) {
  Terrain terrain;
  terrain.height = std::make_shared<RampTerrain>(1.6, 0.8, 4.0, 0.0);
  Ditch ditch;
  ditch.a = 1.0;
  ditch.c = -2.0;  // along y at x = 2
  ditch.width = 0.3;
  terrain.ditches = {ditch};
  SimulationConfig c = TeamConfig({"laikago", "laikago"}, terrain);
  c.commands = {CommandSegment{0.0, VelocityCommand{0.5, 0.0, 0.0}}};
  c.duration = 10.0;
  const FullBodyModel model = BuildFullBodyModel(c);
  ASSERT_FALSE(model.height_field.empty());
  Loaded l;
  LoadWritten(model, "ramp", l);
  const int ground = mj_name2id(l.m, mjOBJ_GEOM, "ground");
  ASSERT_EQ(l.m->geom_type[ground], mjGEOM_HFIELD);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(-1.5, 7.5), uy(-1.5, 1.5);
  const mjtNum down[3] = {0.0, 0.0, -1.0};
  int outside = 0, inside = 0;
  for (int k = 0; k < 400; ++k) {
    const double x = ux(rng), y = uy(rng);
    const mjtNum from[3] = {x, y, 5.0};
    int geom = -1;
    const mjtByte ground_only[mjNGROUP] = {1, 0, 0, 0, 0, 0};  // robots are group 1, the payload 2
    const mjtNum dist = mj_ray(l.m, l.d, from, down, ground_only, 1, -1, &geom);
    ASSERT_EQ(geom, ground) << x << " " << y;
    const double z = 5.0 - dist;
    const double edge = std::abs(x - 2.0) - 0.5 * ditch.width;
    if (edge > 0.05) {  // away from the ditch: the ramp, to the grid's interpolation error
      EXPECT_NEAR(z, terrain.height->Height(x, y), 5e-3) << x << " " << y;
      ++outside;
    } else if (edge < -0.03) {  // well inside: the ditch's floor
      EXPECT_NEAR(z, terrain.height->Height(x, y) - c.full_body.ditch_depth, 2e-2) << x << " " << y;
      ++inside;
    }
  }
  EXPECT_GT(outside, 300);
  EXPECT_GT(inside, 5);
}

TEST(FullBodyModel, RefusesRobotsWithoutPresets) {
  SimulationConfig c = TeamConfig({"laikago", "laikago"});
  c.presets[1].clear();
  try {
    BuildFullBodyModel(c);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot 2 has no preset"), std::string::npos) << e.what();
  }
  c.presets.pop_back();
  EXPECT_THROW(BuildFullBodyModel(c), std::invalid_argument);
}

// The plant's single-rigid-body estimate moves as its own velocities say (frames and CoM offset right),
// and the weld wrenches it reports are the ones that accelerate the payload in MuJoCo's step.
TEST(MujocoPlant, EstimatesAndGraspWrenchesAgreeWithTheSimulatedMotion) {
  const SimulationConfig c = TeamConfig({"laikago", "a1"}, Terrain{}, Gait::Trot(0.5, 0.6));
  MujocoPlant plant(c, c.gaits, c.plant);
  TeamState x0;
  std::vector<std::array<Vec3, kNumFeet>> feet;
  TeamInput u;
  InitialTeamState(c, x0, feet, u);
  plant.Reset(x0, feet);
  // A wrench that makes everything move: the standing input with sideways hand forces and torques.
  u[0].f_h += Vec3(0.0, 30.0, 0.0);
  u[1].tau_h += Vec3(5.0, 0.0, 3.0);
  const double h = plant.dt();
  const FullBodyModel& model = plant.model();
  const Mat3 I0 = model.payload_inertia;
  const double m0 = model.payload_mass;
  double max_v = 0.0, max_w = 0.0;
  for (int k = 0; k < 300; ++k) {
    const TeamState before = plant.state();
    plant.ApplyInputs(u);
    plant.Advance();
    const TeamState& after = plant.state();
    for (size_t b = 0; b < after.size(); ++b) {
      // Semi-implicit Euler: positions move with the new velocities.
      const Vec3 dp = (after[b].p - before[b].p) / h;
      const Vec3 dth = QuatLog(before[b].q.conjugate() * after[b].q) / h;
      EXPECT_LT((dth - after[b].w).norm(), 1e-6 * (1.0 + after[b].w.norm())) << "body " << b << " step " << k;
      // The CoM offset makes p move with v up to O(h |w|^2 |c|).
      EXPECT_LT((dp - after[b].v).norm(), 1e-3 + 1e-6 * after[b].v.norm()) << "body " << b << " step " << k;
      max_v = std::max(max_v, after[b].v.norm());
      max_w = std::max(max_w, after[b].w.norm());
    }
    // Payload (its body frame is its principal frame at its CoM): the welds' wrenches the plant
    // reports are what MuJoCo's semi-implicit Euler step applied, m dv = h (F + m g) and
    // I dw = h (R' T - w x I w), T about the CoM.
    const FullBodyStatus& fb = *plant.full_body();
    Vec3 force = m0 * c.team.gravity;
    Vec3 torque_W = Vec3::Zero();
    for (const FullBodyRobotStatus& r : fb.robots) {
      force -= r.grasp_force_W;
      torque_W += -r.grasp_torque_W + (r.grasp_point_W - before[0].p).cross(-r.grasp_force_W);
    }
    const Vec3 acc = (after[0].v - before[0].v) / h;
    EXPECT_LT((m0 * acc - force).norm(), 1e-6 * (1.0 + force.norm())) << "step " << k;
    const Vec3& w = before[0].w;
    const Vec3 lhs = I0 * (after[0].w - w) / h;
    const Vec3 rhs = before[0].q.conjugate() * torque_W - w.cross(I0 * w);
    EXPECT_LT((lhs - rhs).norm(), 1e-6 * (1.0 + rhs.norm())) << "step " << k;
  }
  EXPECT_GT(max_v, 1e-3);  // it moved
  EXPECT_GT(max_w, 1e-3);
}

}  // namespace
}  // namespace caravan
