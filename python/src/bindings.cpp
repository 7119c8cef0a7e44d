// Python bindings (issue 13): the extension module caravan._caravan. One translation unit (pybind11
// is slow to compile). The package caravan (python/caravan/__init__.py) re-exports it and adds the
// run-folder reader. Array layouts are documented in python/caravan/__init__.py and the README.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl_bind.h>

#include <cmath>
#include <string>
#include <vector>

#include "caravan/gait/gait.hpp"
#include "caravan/io/replay.hpp"
#include "caravan/io/run_writer.hpp"
#include "caravan/io/scenario.hpp"
#include "caravan/model/presets.hpp"
#include "caravan/model/team.hpp"
#include "caravan/mpc/mpc.hpp"
#include "caravan/sim/closed_loop.hpp"
#include "caravan/sim/simulation.hpp"
#include "caravan/terrain/terrain.hpp"

namespace py = pybind11;
using namespace caravan;

// Lists held by value inside the bound structs are bound as Python sequences that refer to the C++
// elements, so that `config.team.robots[0].mass = 30` changes the config (a copied list would not).
PYBIND11_MAKE_OPAQUE(std::vector<RobotDescription>);
PYBIND11_MAKE_OPAQUE(std::vector<HandAttachment>);
PYBIND11_MAKE_OPAQUE(std::vector<GaitSchedule>);
PYBIND11_MAKE_OPAQUE(std::vector<CommandSegment>);
PYBIND11_MAKE_OPAQUE(std::vector<Disturbance>);
PYBIND11_MAKE_OPAQUE(std::vector<Ditch>);
PYBIND11_MAKE_OPAQUE(std::vector<ConvexRegion>);

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
constexpr int kStateSize = 13;  // p (3), q (w, x, y, z), v (3), w (3): trajectory.csv's order

std::string ShapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i > 0) s.append(", ");
    s.append(std::to_string(a.shape(i)));
  }
  if (a.ndim() == 1) s.append(",");
  s.append(")");
  return s;
}

// Throws ValueError "<what>: expected shape (..), got (..)" unless `a` has exactly `shape`.
void RequireShape(const py::array& a, const std::vector<py::ssize_t>& shape, const char* what) {
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = a.shape(static_cast<py::ssize_t>(i)) == shape[i];
  if (ok) return;
  std::string expected = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) expected.append(", ");
    expected.append(std::to_string(shape[i]));
  }
  if (shape.size() == 1) expected.append(",");
  expected.append(")");
  std::string message(what);
  message.append(": expected shape ").append(expected).append(", got ").append(ShapeText(a));
  throw py::value_error(message);
}

// Vec3 by value into row r of a (n, 13) state array, in the documented layout.
template <typename Row>
void PutState(const BodyState& x, Row&& put) {
  for (int j = 0; j < 3; ++j) put(j, x.p[j]);
  put(3, x.q.w());
  put(4, x.q.x());
  put(5, x.q.y());
  put(6, x.q.z());
  for (int j = 0; j < 3; ++j) put(7 + j, x.v[j]);
  for (int j = 0; j < 3; ++j) put(10 + j, x.w[j]);
}

Array StateArray(const TeamState& x) {
  Array out({static_cast<py::ssize_t>(x.size()), static_cast<py::ssize_t>(kStateSize)});
  auto a = out.mutable_unchecked<2>();
  for (size_t b = 0; b < x.size(); ++b) {
    PutState(x[b], [&](int j, double v) { a(static_cast<py::ssize_t>(b), j) = v; });
  }
  return out;
}

TeamState StateFromArray(const Array& in, int bodies) {
  RequireShape(in, {bodies, kStateSize}, "state x (bodies = payload and robots, 13: p, q_wxyz, v, w)");
  auto a = in.unchecked<2>();
  TeamState x(static_cast<size_t>(bodies));
  for (int b = 0; b < bodies; ++b) {
    x[b].p = Vec3(a(b, 0), a(b, 1), a(b, 2));
    x[b].q = Quat(a(b, 3), a(b, 4), a(b, 5), a(b, 6));  // Eigen's (w, x, y, z) constructor
    x[b].v = Vec3(a(b, 7), a(b, 8), a(b, 9));
    x[b].w = Vec3(a(b, 10), a(b, 11), a(b, 12));
  }
  return x;
}

Array FeetArray(const std::vector<std::array<Vec3, kNumFeet>>& feet) {
  Array out({static_cast<py::ssize_t>(feet.size()), static_cast<py::ssize_t>(kNumFeet), py::ssize_t{3}});
  auto a = out.mutable_unchecked<3>();
  for (size_t r = 0; r < feet.size(); ++r) {
    for (int f = 0; f < kNumFeet; ++f) {
      for (int j = 0; j < 3; ++j) a(static_cast<py::ssize_t>(r), f, j) = feet[r][f][j];
    }
  }
  return out;
}

std::vector<std::array<Vec3, kNumFeet>> FeetFromArray(const Array& in, int robots) {
  RequireShape(in, {robots, kNumFeet, 3}, "feet (robots, 4 feet LF RF LH RH, xyz world)");
  auto a = in.unchecked<3>();
  std::vector<std::array<Vec3, kNumFeet>> feet(static_cast<size_t>(robots));
  for (int r = 0; r < robots; ++r) {
    for (int f = 0; f < kNumFeet; ++f) feet[r][f] = Vec3(a(r, f, 0), a(r, f, 1), a(r, f, 2));
  }
  return feet;
}

// Four Vec3 as a (4, 3) array and back (hip_B).
Array Vec3x4Array(const std::array<Vec3, kNumFeet>& v) {
  Array out({py::ssize_t{kNumFeet}, py::ssize_t{3}});
  auto a = out.mutable_unchecked<2>();
  for (int f = 0; f < kNumFeet; ++f) {
    for (int j = 0; j < 3; ++j) a(f, j) = v[f][j];
  }
  return out;
}
std::array<Vec3, kNumFeet> Vec3x4FromArray(const Array& in, const char* what) {
  RequireShape(in, {kNumFeet, 3}, what);
  auto a = in.unchecked<2>();
  std::array<Vec3, kNumFeet> v = ZeroVec3s();
  for (int f = 0; f < kNumFeet; ++f) v[f] = Vec3(a(f, 0), a(f, 1), a(f, 2));
  return v;
}

Array QuatArray(const Quat& q) {
  Array out(py::ssize_t{4});
  auto a = out.mutable_unchecked<1>();
  a(0) = q.w();
  a(1) = q.x();
  a(2) = q.y();
  a(3) = q.z();
  return out;
}
Quat QuatFromArray(const Array& in, const char* what) {
  RequireShape(in, {4}, what);
  auto a = in.unchecked<1>();
  return Quat(a(0), a(1), a(2), a(3));
}

// The plan as numpy arrays (copies): what MpcPlan holds, with the shapes documented in the package.
py::dict PlanToDict(const MpcPlan& plan) {
  const auto n1 = static_cast<py::ssize_t>(plan.x.size());  // N + 1
  const auto bodies = n1 > 0 ? static_cast<py::ssize_t>(plan.x[0].size()) : py::ssize_t{0};
  const auto robots = static_cast<py::ssize_t>(plan.next_touchdown.size());
  const auto n = static_cast<py::ssize_t>(plan.u.size());
  Array x({n1, bodies, static_cast<py::ssize_t>(kStateSize)});
  auto xa = x.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < n1; ++k) {
    for (py::ssize_t b = 0; b < bodies; ++b) PutState(plan.x[k][b], [&](int j, double v) { xa(k, b, j) = v; });
  }
  Array u({n, robots, static_cast<py::ssize_t>(kRobotInputDim)});
  auto ua = u.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < n; ++k) {
    for (py::ssize_t r = 0; r < robots; ++r) {
      const RobotInput& in = plan.u[k][r];
      for (int f = 0; f < kNumFeet; ++f) {
        for (int j = 0; j < 3; ++j) {
          ua(k, r, InputForceIndex(f) + j) = in.f_W[f][j];
          ua(k, r, InputFootIndex(f) + j) = in.r_W[f][j];
        }
      }
      for (int j = 0; j < 3; ++j) {
        ua(k, r, kInputHandForceIndex + j) = in.f_h[j];
        ua(k, r, kInputHandTorqueIndex + j) = in.tau_h[j];
      }
    }
  }
  py::array_t<bool> contacts({n1, robots, static_cast<py::ssize_t>(kNumFeet)});
  auto ca = contacts.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < static_cast<py::ssize_t>(plan.contacts.size()); ++k) {
    for (py::ssize_t r = 0; r < robots; ++r) {
      for (int f = 0; f < kNumFeet; ++f) ca(k, r, f) = plan.contacts[k][r][f];
    }
  }
  Array feet({static_cast<py::ssize_t>(plan.feet_W.size()), robots, static_cast<py::ssize_t>(kNumFeet), py::ssize_t{3}});
  auto fa = feet.mutable_unchecked<4>();
  for (py::ssize_t k = 0; k < static_cast<py::ssize_t>(plan.feet_W.size()); ++k) {
    for (py::ssize_t r = 0; r < robots; ++r) {
      for (int f = 0; f < kNumFeet; ++f) {
        for (int j = 0; j < 3; ++j) fa(k, r, f, j) = plan.feet_W[k][r][f][j];
      }
    }
  }
  py::array_t<bool> td_valid({robots, static_cast<py::ssize_t>(kNumFeet)});
  Array td_time({robots, static_cast<py::ssize_t>(kNumFeet)});
  Array td_p({robots, static_cast<py::ssize_t>(kNumFeet), py::ssize_t{3}});
  auto tv = td_valid.mutable_unchecked<2>();
  auto tt = td_time.mutable_unchecked<2>();
  auto tp = td_p.mutable_unchecked<3>();
  for (py::ssize_t r = 0; r < robots; ++r) {
    for (int f = 0; f < kNumFeet; ++f) {
      const PlannedFoothold& h = plan.next_touchdown[r][f];
      tv(r, f) = h.valid;
      tt(r, f) = h.time;
      for (int j = 0; j < 3; ++j) tp(r, f, j) = h.p_W[j];
    }
  }
  py::dict d;
  d["t0"] = plan.t0;
  d["dt"] = plan.dt;
  d["x"] = x;
  d["u"] = u;
  d["contacts"] = contacts;
  d["feet_W"] = feet;
  d["next_touchdown_valid"] = td_valid;
  d["next_touchdown_time"] = td_time;
  d["next_touchdown_p_W"] = td_p;
  d["payload_reference"] = StateArray(plan.payload_reference);
  return d;
}

py::dict StatsToDict(const MpcStats& s) {
  py::dict d;
  d["status"] = ToString(s.status);
  d["succeeded"] = Succeeded(s.status);
  d["iterations"] = s.iterations;
  d["cost"] = s.cost;
  d["merit"] = s.merit;
  d["step_norm"] = s.step_norm;
  d["line_search_alpha"] = s.line_search_alpha;
  py::dict violation;
  for (int k = 0; k < kNumConstraintKinds; ++k) {
    violation[ToString(static_cast<ConstraintKind>(k))] = s.max_violation[static_cast<size_t>(k)];
  }
  d["max_violation"] = violation;
  d["over_tolerance"] = s.over_tolerance == ConstraintKind::kCount ? "" : ToString(s.over_tolerance);
  d["extra_iterations"] = s.extra_iterations;
  d["refinements"] = s.refinements;
  d["proximal_solves"] = s.proximal_solves;
  d["time_total_ms"] = s.time_total_ms;
  d["used_previous_plan"] = s.used_previous_plan;
  d["reinitialized"] = s.reinitialized;
  d["prediction_error_position"] = s.prediction_error_position;
  d["prediction_error_angle"] = s.prediction_error_angle;
  return d;
}

std::vector<HalfSpace> FacesFromArrays(const Array& a, const Array& b) {
  if (a.ndim() != 2 || a.shape(1) != 3) {
    throw py::value_error(std::string("ConvexRegion: A: expected shape (faces, 3), got ").append(ShapeText(a)));
  }
  RequireShape(b, {a.shape(0)}, "ConvexRegion: b (one per row of A)");
  auto aa = a.unchecked<2>();
  auto ba = b.unchecked<1>();
  std::vector<HalfSpace> faces(static_cast<size_t>(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    faces[static_cast<size_t>(i)].a = Vec3(aa(i, 0), aa(i, 1), aa(i, 2));
    faces[static_cast<size_t>(i)].b = ba(i);
  }
  return faces;
}

// Observer of caravan.run: forwards to the run writer and stops the run on Ctrl-C (checked every
// 200 plant steps, with the GIL taken only for that check).
class PythonRunObserver final : public RunObserver {
 public:
  explicit PythonRunObserver(RunWriter& writer) : writer_(writer) {}
  void OnMpcStep(const MpcStepView& view) override { writer_.OnMpcStep(view); }
  void OnPlantStep(const PlantStepView& view) override { writer_.OnPlantStep(view); }
  bool StopRequested() override {
    if (writer_.StopRequested()) return true;
    if (++polls_ % 200 == 0) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) interrupted_ = true;
    }
    return interrupted_;
  }
  bool interrupted() const { return interrupted_; }

 private:
  RunWriter& writer_;
  long polls_ = 0;
  bool interrupted_ = false;
};

// The closed loop into an existing run folder, as `caravan run` does: config.json, trajectory.csv,
// mpc.csv, summary.json, and (with `replay`) replay.html and fig5.svg. Returns the outcome.
std::string RunScenario(const Scenario& scenario, const std::string& run_dir, bool replay) {
  ClosedLoop loop(scenario.config);  // throws std::invalid_argument on an inconsistent config
  RunWriter writer(run_dir, scenario);
  PythonRunObserver observer(writer);
  RunSummary summary;
  {
    py::gil_scoped_release release;
    summary = loop.Run(&observer);
    writer.Finish(summary);
  }
  if (observer.interrupted()) throw py::error_already_set();  // the KeyboardInterrupt PyErr_CheckSignals set
  if (writer.failed()) throw RunWriteError(writer.error());
  if (replay) {
    if (const std::string e = WriteReplay(run_dir); !e.empty()) {
      throw std::runtime_error(std::string("replay not written: ").append(e));
    }
  }
  return ToString(summary.outcome);
}

template <typename T>
void BindList(py::module_& m, const char* name) {
  py::bind_vector<std::vector<T>>(m, name);
  py::implicitly_convertible<py::list, std::vector<T>>();
}

}  // namespace

PYBIND11_MODULE(_caravan, m) {
  m.doc() = "Caravan: centralized MPC for teams of one-armed quadrupeds carrying one payload (C++ core).";

  // Errors: ScenarioError and RunWriteError keep their C++ messages; std::invalid_argument becomes
  // ValueError and std::runtime_error RuntimeError (pybind11's translation).
  py::register_exception<ScenarioError>(m, "ScenarioError", PyExc_ValueError);
  py::register_exception<RunWriteError>(m, "RunWriteError", PyExc_OSError);

  // ---- model ----
  py::class_<RobotDescription>(m, "RobotDescription", "One robot lumped into a single rigid body (SI units, body frame B).")
      .def(py::init<>())
      .def_readwrite("name", &RobotDescription::name)
      .def_readwrite("mass", &RobotDescription::mass, "m^i [kg]")
      .def_readwrite("inertia", &RobotDescription::inertia, "I^i (3, 3), body frame, about the CoM [kg m^2]")
      .def_property(
          "hip_B", [](const RobotDescription& r) { return Vec3x4Array(r.hip_B); },
          [](RobotDescription& r, const Array& a) { r.hip_B = Vec3x4FromArray(a, "hip_B (4 feet LF RF LH RH, xyz)"); },
          "(4, 3) hips relative to the CoM, body frame [m] (a copy: assign the whole array)")
      .def_readwrite("leg_reach", &RobotDescription::leg_reach, "l_f [m]")
      .def_readwrite("shoulder_B", &RobotDescription::shoulder_B, "(3,) arm base rel. CoM, body frame [m]")
      .def_readwrite("arm_reach", &RobotDescription::arm_reach, "l_h [m]")
      .def_readwrite("hand_offset_B", &RobotDescription::hand_offset_B, "(3,) default hand position, body frame [m]")
      .def_readwrite("nominal_height", &RobotDescription::nominal_height, "[m]")
      .def_readwrite("leg_torque_limit", &RobotDescription::leg_torque_limit, "(3,) [N m]")
      .def_readwrite("hand_torque_limit", &RobotDescription::hand_torque_limit, "[N m]")
      .def_readwrite("hip_offset", &RobotDescription::hip_offset)
      .def_readwrite("thigh_length", &RobotDescription::thigh_length)
      .def_readwrite("calf_length", &RobotDescription::calf_length)
      .def_readwrite("body_size", &RobotDescription::body_size);
  BindList<RobotDescription>(m, "RobotList");

  m.def("robot_preset_names", &RobotPresetNames, "Names of the shipped robot presets (data/presets).");
  m.def(
      "load_robot_preset",
      [](const std::string& name) {
        std::string error;
        auto robot = LoadRobotPreset(name, &error);
        if (!robot) throw py::value_error(error);
        return *robot;
      },
      py::arg("name"), "A shipped preset (e.g. 'laikago') as a RobotDescription; ValueError naming the problem.");

  py::class_<HandAttachment>(m, "HandAttachment", "Pose of a robot's hand in the payload frame B0.")
      .def(py::init([](const Vec3& p_B0, const Array& q_B0) {
             HandAttachment h;
             h.p_B0 = p_B0;
             h.q_B0 = QuatFromArray(q_B0, "q_B0 (w, x, y, z)");
             return h;
           }),
           py::arg("p_B0") = Vec3(Vec3::Zero()), py::arg("q_B0") = Array(py::ssize_t{4}, std::array<double, 4>{1, 0, 0, 0}.data()))
      .def_readwrite("p_B0", &HandAttachment::p_B0, "(3,) position in B0 [m]")
      .def_property(
          "q_B0", [](const HandAttachment& h) { return QuatArray(h.q_B0); },
          [](HandAttachment& h, const Array& q) { h.q_B0 = QuatFromArray(q, "q_B0 (w, x, y, z)"); },
          "(4,) orientation in B0 as (w, x, y, z)");
  BindList<HandAttachment>(m, "HandList");

  py::class_<PayloadDescription>(m, "PayloadDescription")
      .def(py::init<>())
      .def_readwrite("mass", &PayloadDescription::mass, "m^0 [kg]")
      .def_readwrite("inertia", &PayloadDescription::inertia, "I^0 (3, 3), body frame [kg m^2]")
      .def_readwrite("size", &PayloadDescription::size, "(3,) box extent [m]")
      .def_readwrite("handles", &PayloadDescription::handles, "one HandAttachment per robot, in robot order");

  py::class_<TeamDescription>(m, "TeamDescription")
      .def(py::init<>())
      .def_readwrite("payload", &TeamDescription::payload)
      .def_readwrite("robots", &TeamDescription::robots, "robots 1..R")
      .def_readwrite("gravity", &TeamDescription::gravity, "(3,) g, world [m/s^2]")
      .def_property_readonly("num_robots", &TeamDescription::num_robots)
      .def("validate", [](const TeamDescription& t) { return ValidateTeam(t); }, "'' when valid, else the problem");

  // ---- gaits ----
  py::class_<Gait>(m, "Gait", "A periodic contact pattern; phase_offset in the order LF RF LH RH.")
      .def(py::init<>())
      .def_readwrite("name", &Gait::name)
      .def_readwrite("period", &Gait::period, "[s]")
      .def_readwrite("duty_factor", &Gait::duty_factor)
      .def_readwrite("phase_offset", &Gait::phase_offset, "4 offsets in [0, 1) (a copy: assign the whole list)")
      .def("validate", &Gait::Validate)
      .def("in_stance", &Gait::InStance, py::arg("foot"), py::arg("phase"))
      .def_static("stand", &Gait::Stand)
      .def_static("trot", &Gait::Trot, py::arg("period") = 0.5, py::arg("duty") = 0.6)
      .def_static("pace", &Gait::Pace, py::arg("period") = 0.5, py::arg("duty") = 0.6)
      .def_static("bound", &Gait::Bound, py::arg("period") = 0.4, py::arg("duty") = 0.5)
      .def_static("crawl", &Gait::Crawl, py::arg("period") = 1.2, py::arg("duty") = 0.8)
      .def_static("pronk", &Gait::Pronk, py::arg("period") = 0.4, py::arg("duty") = 0.5)
      .def_static(
          "from_name",
          [](const std::string& name) {
            auto g = Gait::FromName(name);
            if (!g) {
              std::string message("unknown gait '");
              message.append(name).append("' (one of");
              for (const auto& n : Gait::BuiltinNames()) message.append(" ").append(n);
              message.append(")");
              throw py::value_error(message);
            }
            return *g;
          },
          py::arg("name"));

  py::class_<GaitSchedule>(m, "GaitSchedule", "One robot's gaits over time.")
      .def(py::init<Gait, double>(), py::arg("gait") = Gait::Stand(), py::arg("phase_shift") = 0.0)
      .def(
          "change_gait",
          [](GaitSchedule& s, double time, Gait gait, bool restart) {
            s.ChangeGait(time, std::move(gait), restart ? GaitPhase::kRestart : GaitPhase::kContinuous);
          },
          py::arg("time"), py::arg("gait"), py::arg("restart") = false)
      .def("gait_at", &GaitSchedule::GaitAt, py::arg("time"))
      .def("phase_at", &GaitSchedule::PhaseAt, py::arg("time"))
      .def("contacts_at", &GaitSchedule::ContactsAt, py::arg("time"), "4 stance flags LF RF LH RH")
      .def_property_readonly("phase_shift", &GaitSchedule::phase_shift);
  BindList<GaitSchedule>(m, "GaitScheduleList");

  // ---- terrain ----
  py::class_<Ditch>(m, "Ditch", "A forbidden strip of width d centred on a x + b y + c = 0 (11).")
      .def(py::init([](double a, double b, double c, double width) {
             Ditch d{a, b, c, width};
             d.Validate();
             return d;
           }),
           py::arg("a"), py::arg("b"), py::arg("c"), py::arg("width"))
      .def_readwrite("a", &Ditch::a)
      .def_readwrite("b", &Ditch::b)
      .def_readwrite("c", &Ditch::c)
      .def_readwrite("width", &Ditch::width);
  BindList<Ditch>(m, "DitchList");

  py::class_<ConvexRegion>(m, "ConvexRegion", "An allowed region {p : A p + b <= 0} (world).")
      .def(py::init([](const Array& a, const Array& b) {
             ConvexRegion r;
             r.faces = FacesFromArrays(a, b);
             r.Validate();
             return r;
           }),
           py::arg("A"), py::arg("b"))
      .def_property_readonly("A",
                             [](const ConvexRegion& r) {
                               Array a({static_cast<py::ssize_t>(r.faces.size()), py::ssize_t{3}});
                               auto v = a.mutable_unchecked<2>();
                               for (size_t i = 0; i < r.faces.size(); ++i) {
                                 for (int j = 0; j < 3; ++j) v(static_cast<py::ssize_t>(i), j) = r.faces[i].a[j];
                               }
                               return a;
                             })
      .def_property_readonly("b",
                             [](const ConvexRegion& r) {
                               Array b(static_cast<py::ssize_t>(r.faces.size()));
                               auto v = b.mutable_unchecked<1>();
                               for (size_t i = 0; i < r.faces.size(); ++i) v(static_cast<py::ssize_t>(i)) = r.faces[i].b;
                               return b;
                             })
      .def("contains", &ConvexRegion::Contains, py::arg("p"));
  BindList<ConvexRegion>(m, "RegionList");

  py::class_<Terrain>(m, "Terrain", "Height map, ditches and allowed regions. Heights in metres, world frame.")
      .def(py::init<>(), "Flat ground at z = 0.")
      .def_static(
          "flat",
          [](double height) {
            Terrain t;
            t.height = std::make_shared<FlatTerrain>(height);
            t.Validate();
            return t;
          },
          py::arg("height") = 0.0)
      .def_static(
          "ramp",
          [](double H, double kappa, double x_g, double base) {
            Terrain t;
            t.height = std::make_shared<RampTerrain>(H, kappa, x_g, base);
            return t;
          },
          py::arg("H"), py::arg("kappa"), py::arg("x_g"), py::arg("base") = 0.0, "The logistic ramp (17).")
      .def_static(
          "heightfield",
          [](const Vec2& origin, double spacing, const Array& heights) {
            if (heights.ndim() != 2) {
              throw py::value_error(std::string("heightfield: heights: expected shape (ny, nx), got ").append(ShapeText(heights)));
            }
            const auto ny = static_cast<int>(heights.shape(0));
            const auto nx = static_cast<int>(heights.shape(1));
            std::vector<double> h(heights.data(), heights.data() + heights.size());  // row-major: h[iy * nx + ix]
            Terrain t;
            t.height = std::make_shared<HeightFieldTerrain>(origin, spacing, nx, ny, std::move(h));
            return t;
          },
          py::arg("origin"), py::arg("spacing"), py::arg("heights"),
          "heights (ny, nx): heights[iy, ix] at origin + spacing (ix, iy)")
      .def_property_readonly("kind", [](const Terrain& t) { return t.height ? t.height->Kind() : std::string(); })
      .def("height", [](const Terrain& t, double x, double y) { return t.height->Height(x, y); }, py::arg("x"), py::arg("y"))
      .def_readwrite("ditches", &Terrain::ditches)
      .def_readwrite("allowed_regions", &Terrain::allowed_regions)
      .def("validate", &Terrain::Validate, "Raises ValueError naming the bad ditch or region.");

  // ---- settings ----
  py::class_<VelocityCommand>(m, "VelocityCommand", "Payload velocity in its heading frame.")
      .def(py::init([](double vx, double vy, double yaw_rate) { return VelocityCommand{vx, vy, yaw_rate}; }),
           py::arg("vx") = 0.0, py::arg("vy") = 0.0, py::arg("yaw_rate") = 0.0)
      .def_readwrite("vx", &VelocityCommand::vx, "[m/s]")
      .def_readwrite("vy", &VelocityCommand::vy, "[m/s]")
      .def_readwrite("yaw_rate", &VelocityCommand::yaw_rate, "[rad/s]");
  py::class_<CommandSegment>(m, "CommandSegment")
      .def(py::init([](double start_time, VelocityCommand c) { return CommandSegment{start_time, c}; }),
           py::arg("start_time"), py::arg("command"))
      .def_readwrite("start_time", &CommandSegment::start_time)
      .def_readwrite("command", &CommandSegment::command);
  BindList<CommandSegment>(m, "CommandSchedule");

  py::class_<CostWeights>(m, "CostWeights", "Weights of (12a)-(13b); vectors are diagonals.")
      .def(py::init<>())
      .def_readwrite("W_p", &CostWeights::W_p)
      .def_readwrite("w_q", &CostWeights::w_q)
      .def_readwrite("W_pdot", &CostWeights::W_pdot)
      .def_readwrite("W_omega", &CostWeights::W_omega)
      .def_readwrite("W_r", &CostWeights::W_r)
      .def_readwrite("W_f", &CostWeights::W_f)
      .def_readwrite("W_tau", &CostWeights::W_tau)
      .def_readwrite("w0", &CostWeights::w0)
      .def_readwrite("wN", &CostWeights::wN)
      .def_readwrite("w_squeeze", &CostWeights::w_squeeze);
  py::class_<ConstraintSwitches>(m, "ConstraintSwitches")
      .def(py::init<>())
      .def_readwrite("leg_reach", &ConstraintSwitches::leg_reach)
      .def_readwrite("arm_reach", &ConstraintSwitches::arm_reach)
      .def_readwrite("unilateral", &ConstraintSwitches::unilateral)
      .def_readwrite("friction", &ConstraintSwitches::friction)
      .def_readwrite("ditches", &ConstraintSwitches::ditches)
      .def_readwrite("regions", &ConstraintSwitches::regions)
      .def_readwrite("actuator", &ConstraintSwitches::actuator)
      .def_readwrite("arm_joints", &ConstraintSwitches::arm_joints);

  py::class_<OcpSettings>(m, "OcpSettings")
      .def(py::init<>())
      .def_readwrite("horizon", &OcpSettings::horizon, "N")
      .def_readwrite("dt", &OcpSettings::dt, "shooting interval [s]")
      .def_readwrite("mu", &OcpSettings::mu)
      .def_readwrite("weights", &OcpSettings::weights)
      .def_readwrite("constraints", &OcpSettings::constraints)
      .def_readwrite("reference_leash", &OcpSettings::reference_leash, "[m]")
      .def_readwrite("threads", &OcpSettings::threads, "threads evaluating the stages (1: none started)")
      .def_readwrite("ditch_margin", &OcpSettings::ditch_margin, "[m]")
      .def(
          "penalty",
          [](const OcpSettings& s, const std::string& family) {
            for (int f = 0; f < kNumPenaltyFamilies; ++f) {
              if (family == ToString(static_cast<PenaltyFamily>(f))) {
                const PenaltySettings& p = s.penalty[static_cast<PenaltyFamily>(f)];
                return std::make_pair(p.K, p.eps);
              }
            }
            throw py::value_error(std::string("unknown penalty family '").append(family).append("'"));
          },
          py::arg("family"), "(K, eps) of a family: leg_reach, arm_reach, unilateral, friction, ditch, region, actuator")
      .def(
          "set_penalty",
          [](OcpSettings& s, const std::string& family, double K, double eps) {
            for (int f = 0; f < kNumPenaltyFamilies; ++f) {
              if (family == ToString(static_cast<PenaltyFamily>(f))) {
                s.penalty[static_cast<PenaltyFamily>(f)] = PenaltySettings{K, eps};
                return;
              }
            }
            throw py::value_error(std::string("unknown penalty family '").append(family).append("'"));
          },
          py::arg("family"), py::arg("K"), py::arg("eps"))
      .def("validate", &OcpSettings::Validate);

  py::class_<SqpSettings>(m, "SqpSettings")
      .def(py::init<>())
      .def_readwrite("max_iterations", &SqpSettings::max_iterations, "per MPC step (1: real-time iteration)")
      .def_readwrite("max_iterations_first", &SqpSettings::max_iterations_first)
      .def_readwrite("step_tolerance", &SqpSettings::step_tolerance)
      .def_readwrite("constraint_tolerance", &SqpSettings::constraint_tolerance)
      .def_readwrite("qp_backend", &SqpSettings::qp_backend, "'riccati' or 'sparse_kkt'")
      .def_readwrite("rti_line_search", &SqpSettings::rti_line_search)
      .def_readwrite("first_line_search", &SqpSettings::first_line_search)
      .def_readwrite("max_extra_iterations", &SqpSettings::max_extra_iterations)
      .def_readwrite("active_set_refinements", &SqpSettings::active_set_refinements)
      .def_readwrite("proximal_retries", &SqpSettings::proximal_retries)
      .def_readwrite("proximal_weight", &SqpSettings::proximal_weight)
      .def("validate", &SqpSettings::Validate);

  py::class_<MpcSettings>(m, "MpcSettings")
      .def(py::init<>())
      .def_readwrite("ocp", &MpcSettings::ocp)
      .def_readwrite("sqp", &MpcSettings::sqp)
      .def_readwrite("reinit_position", &MpcSettings::reinit_position, "[m]")
      .def_readwrite("reinit_angle", &MpcSettings::reinit_angle, "[rad]")
      .def("validate", &MpcSettings::Validate);

  py::class_<Disturbance>(m, "Disturbance", "A scripted wrench on one body (0 the payload, i robot i), world frame.")
      .def(py::init([](int body, double start_time, double duration, const Vec3& force_W, const Vec3& torque_W) {
             return Disturbance{body, start_time, duration, force_W, torque_W};
           }),
           py::arg("body"), py::arg("start_time"), py::arg("duration"), py::arg("force_W") = Vec3(Vec3::Zero()),
           py::arg("torque_W") = Vec3(Vec3::Zero()))
      .def_readwrite("body", &Disturbance::body)
      .def_readwrite("start_time", &Disturbance::start_time, "[s]")
      .def_readwrite("duration", &Disturbance::duration, "[s]")
      .def_readwrite("force_W", &Disturbance::force_W, "(3,) [N]")
      .def_readwrite("torque_W", &Disturbance::torque_W, "(3,) [N m]");
  BindList<Disturbance>(m, "DisturbanceList");

  py::class_<SimulationConfig>(m, "SimulationConfig", "Everything a closed-loop run needs (a resolved scenario).")
      .def(py::init<>())
      .def_readwrite("team", &SimulationConfig::team)
      .def_readwrite("terrain", &SimulationConfig::terrain)
      .def_readwrite("gaits", &SimulationConfig::gaits, "one GaitSchedule per robot")
      .def_readwrite("commands", &SimulationConfig::commands)
      .def_readwrite("mpc", &SimulationConfig::mpc)
      .def_readwrite("mpc_rate", &SimulationConfig::mpc_rate, "[Hz]")
      .def_property(
          "plant_rate", [](const SimulationConfig& c) { return c.plant.rate; },
          [](SimulationConfig& c, double rate) { c.plant.rate = rate; }, "[Hz]")
      .def_readwrite("plant_model", &SimulationConfig::plant_model, "'srbd' or 'mujoco'")
      .def_readwrite("presets", &SimulationConfig::presets)
      .def_readwrite("disturbances", &SimulationConfig::disturbances)
      .def_readwrite("duration", &SimulationConfig::duration, "[s]")
      .def_readwrite("payload_initial_position", &SimulationConfig::payload_initial_position, "(3,) world [m]")
      .def_readwrite("payload_initial_yaw", &SimulationConfig::payload_initial_yaw, "[rad]")
      .def_readwrite("delay_by_solve_time", &SimulationConfig::delay_by_solve_time)
      .def("validate", &SimulationConfig::Validate, "'' when the pieces fit together, else the problem")
      .def(
          "initial_state",
          [](const SimulationConfig& c) {
            TeamState x;
            std::vector<std::array<Vec3, kNumFeet>> feet;
            TeamInput u;
            InitialTeamState(c, x, feet, u);
            return py::make_tuple(StateArray(x), FeetArray(feet));
          },
          "(x (R+1, 13), feet_W (R, 4, 3)): the team at rest in its nominal stance");

  py::class_<Scenario>(m, "Scenario")
      .def(py::init<>())
      .def_readwrite("name", &Scenario::name)
      .def_readwrite("description", &Scenario::description)
      .def_readwrite("source", &Scenario::source)
      .def_readwrite("config", &Scenario::config)
      .def_readwrite("presets", &Scenario::presets)
      .def_readwrite("warnings", &Scenario::warnings)
      .def("to_json", [](const Scenario& s) { return ScenarioToJson(s); }, "config.json's text");
  m.def("load_scenario", &LoadScenarioFile, py::arg("path"), "Reads and validates a scenario file; raises ScenarioError.");
  m.def("load_scenario_text", &LoadScenarioText, py::arg("text"), py::arg("source") = "<text>",
        "The same from YAML (or JSON) text; `source` names it in messages.");
  m.def("default_scenario", &DefaultScenario, "The built-in default (scenarios/push.yaml).");

  // ---- the controller ----
  py::class_<Mpc>(m, "Mpc", "The controller. step() takes numpy arrays and returns the plan as a dict of arrays.")
      .def(py::init([](TeamDescription team, Terrain terrain, std::vector<GaitSchedule> gaits, CommandSchedule commands,
                       MpcSettings settings) {
             return std::make_unique<Mpc>(std::move(team), std::move(terrain), std::move(gaits), std::move(commands),
                                          std::move(settings));
           }),
           py::arg("team"), py::arg("terrain"), py::arg("gaits"), py::arg("commands") = CommandSchedule{},
           py::arg("settings") = MpcSettings{})
      .def(py::init([](const SimulationConfig& c) {
             return std::make_unique<Mpc>(c.team, c.terrain, c.gaits, c.commands, c.mpc);
           }),
           py::arg("config"), "The controller of a closed-loop configuration (what ClosedLoop builds).")
      .def(
          "step",
          [](Mpc& mpc, double time, const Array& x, const Array& feet) {
            const int robots = mpc.team().num_robots();
            const TeamState measured = StateFromArray(x, robots + 1);
            const auto feet_W = FeetFromArray(feet, robots);
            return PlanToDict(mpc.Step(time, measured, feet_W));
          },
          py::arg("time"), py::arg("x"), py::arg("feet_W"),
          "One control step. x (R+1, 13): rows payload, robot 1..R, columns p (world) [m], q (w, x, y, z) body to "
          "world, v (world) [m/s], w (body) [rad/s]; feet_W (R, 4, 3) measured feet, world [m]. Returns the plan "
          "(see the package docstring); stats() says how the step went. A wrongly shaped array raises ValueError; "
          "non-finite values are a status (stats()['status'] == 'invalid_input'), as in C++.")
      .def("plan", [](const Mpc& mpc) { return PlanToDict(mpc.plan()); }, "The last plan (a copy).")
      .def("stats", [](const Mpc& mpc) { return StatsToDict(mpc.stats()); }, "How the last step went.")
      .def("reset", &Mpc::Reset)
      .def("set_command", &Mpc::SetCommand, py::arg("command"))
      .def("change_gait", &Mpc::ChangeGait, py::arg("robot"), py::arg("gait"), py::arg("time"))
      .def("set_terrain", &Mpc::SetTerrain, py::arg("terrain"))
      .def("set_payload", &Mpc::SetPayload, py::arg("mass"), py::arg("com_B"))
      .def(
          "set_external_forces",
          [](Mpc& mpc, const Array& f) {
            const int bodies = mpc.team().num_robots() + 1;
            RequireShape(f, {bodies, 3}, "external forces (bodies = payload and robots, xyz world [N])");
            auto a = f.unchecked<2>();
            std::vector<Vec3> forces(static_cast<size_t>(bodies));
            for (int b = 0; b < bodies; ++b) forces[static_cast<size_t>(b)] = Vec3(a(b, 0), a(b, 1), a(b, 2));
            mpc.SetExternalForces(forces);
          },
          py::arg("force_W"),
          "Known external forces (R+1, 3) on each body's CoM, world [N], from the next step() on "
          "(Mpc::SetExternalForces)")
      .def_property_readonly("external_forces",
                             [](const Mpc& mpc) {
                               const std::vector<Vec3>& f = mpc.external_forces();
                               Array out({static_cast<py::ssize_t>(f.size()), py::ssize_t{3}});
                               auto a = out.mutable_unchecked<2>();
                               for (size_t b = 0; b < f.size(); ++b) {
                                 for (int j = 0; j < 3; ++j) a(static_cast<py::ssize_t>(b), j) = f[b][j];
                               }
                               return out;
                             })
      .def_property_readonly("payload_mass", &Mpc::payload_mass)
      .def_property_readonly("payload_com", [](const Mpc& mpc) { return Vec3(mpc.payload_com()); })
      .def_property_readonly("num_robots", [](const Mpc& mpc) { return mpc.team().num_robots(); })
      .def_property_readonly("horizon", [](const Mpc& mpc) { return mpc.settings().ocp.horizon; });

  m.def("_run", &RunScenario, py::arg("scenario"), py::arg("run_dir"), py::arg("replay") = true,
        "The closed loop into the existing folder run_dir; returns the outcome. Use caravan.run().");
}
