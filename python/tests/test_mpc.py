"""The controller from Python: plans against the C++ reference, layouts, steering, bad input."""
import json
import subprocess

import numpy as np
import pytest

import caravan
from conftest import scenario_path, tool

PLAN_ARRAYS = ["x", "u", "contacts", "feet_W", "next_touchdown_valid", "next_touchdown_time",
               "next_touchdown_p_W", "payload_reference"]


def as_array(nested):
    """JSON lists (null for NaN) as a float array."""
    return np.array(nested, dtype=object).astype(np.float64)


def max_difference(a, b):
    """Largest |a - b| over the entries, NaN entries required in the same places."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    finite = ~np.isnan(a)
    return float(np.max(np.abs(a[finite] - b[finite]))) if finite.any() else 0.0


def reference(tmp_path, scenario):
    out = tmp_path / "reference.json"
    subprocess.run([tool("CARAVAN_PLAN_REFERENCE"), scenario_path(scenario), str(out)], check=True)
    return json.loads(out.read_text())["steps"]


def replay(scenario, steps, steer=True):
    """Makes the reference's calls through the bindings; returns the plans and stats."""
    mpc = caravan.Mpc(caravan.load_scenario(scenario_path(scenario)).config)
    plans, stats = [], []
    for step in steps:
        if steer and step.get("set_command") is not None:
            mpc.set_command(caravan.VelocityCommand(*step["set_command"]))
        if steer and step.get("change_gait") is not None:
            change = step["change_gait"]
            mpc.change_gait(change["robot"], caravan.Gait.from_name(change["gait"]), change["time"])
        plans.append(mpc.step(step["time"], np.array(step["x"]), np.array(step["feet_W"])))
        stats.append(mpc.stats())
    return plans, stats


@pytest.mark.parametrize("scenario", ["scenarios/push.yaml", "scenarios/team3.yaml"])
def test_plan_matches_cpp_reference(tmp_path, scenario):
    steps = reference(tmp_path, scenario)
    plans, stats = replay(scenario, steps)
    for step, plan, stat in zip(steps, plans, stats):
        assert stat["status"] == step["status"] and stat["iterations"] == step["iterations"]
        assert plan["t0"] == step["plan"]["t0"] and plan["dt"] == step["plan"]["dt"]
        for key in PLAN_ARRAYS:
            expected = as_array(step["plan"][key])
            assert plan[key].shape == expected.shape, key
            assert max_difference(plan[key], expected) <= 1e-12, key

    # The comparison can tell plans apart: without the steering calls (command and gait change before
    # the last step) the last plan is far from the reference's.
    unsteered, _ = replay(scenario, steps, steer=False)
    last = steps[-1]["plan"]
    assert max_difference(unsteered[-1]["x"], as_array(last["x"])) > 1e-6
    assert max_difference(unsteered[-1]["contacts"], as_array(last["contacts"])) > 0.5


def test_plan_shapes_and_contacts_follow_the_gaits():
    config = caravan.load_scenario(scenario_path("scenarios/push.yaml")).config
    mpc = caravan.Mpc(config)
    x, feet = config.initial_state()
    R, N = config.team.num_robots, config.mpc.ocp.horizon
    assert x.shape == (R + 1, 13) and feet.shape == (R, 4, 3)
    assert np.allclose(np.linalg.norm(x[:, 3:7], axis=1), 1.0)
    plan = mpc.step(0.0, x, feet)
    assert plan["x"].shape == (N + 1, R + 1, 13)
    assert plan["u"].shape == (N, R, 30)
    assert plan["feet_W"].shape == (N + 1, R, 4, 3)
    assert plan["payload_reference"].shape == (N + 1, 13)
    assert plan["contacts"].dtype == bool
    for k in range(N + 1):
        for r in range(R):
            expected = config.gaits[r].contacts_at(plan["t0"] + k * plan["dt"])
            assert list(plan["contacts"][k, r]) == list(expected)
    # Stage 0 is the measurement, and the payload's weight is carried: the hands push it up
    # (the payload receives -f_h) with about m^0 g between them.
    assert np.allclose(plan["x"][0], x)
    lift = -plan["u"][0, :, 26].sum()
    weight = config.team.payload.mass * 9.81
    assert abs(lift - weight) < 0.1 * weight


def test_bad_arrays_raise_or_return_a_status():
    config = caravan.load_scenario(scenario_path("scenarios/push.yaml")).config
    mpc = caravan.Mpc(config)
    x, feet = config.initial_state()
    with pytest.raises(ValueError, match=r"expected shape \(3, 13\), got \(2, 13\)"):
        mpc.step(0.0, x[:2], feet)
    with pytest.raises(ValueError, match=r"expected shape \(2, 4, 3\), got \(2, 4\)"):
        mpc.step(0.0, x, feet[:, :, 0])
    bad = x.copy()
    bad[1, 0] = np.nan
    mpc.step(0.0, bad, feet)
    assert mpc.stats()["status"] == "invalid_input" and mpc.stats()["used_previous_plan"]
    # The rejected call changed nothing: the next one is the first accepted step.
    mpc.step(0.0, x, feet)
    assert mpc.stats()["status"] in ("converged", "max_iterations")


def test_setters_raise_value_error_with_the_cpp_message():
    config = caravan.load_scenario(scenario_path("scenarios/push.yaml")).config
    mpc = caravan.Mpc(config)
    with pytest.raises(ValueError, match="ChangeGait: robot 5 does not exist"):
        mpc.change_gait(5, caravan.Gait.trot(), 1.0)
    with pytest.raises(ValueError, match="SetPayload: the payload mass must be positive"):
        mpc.set_payload(-1.0, np.zeros(3))
    with pytest.raises(ValueError, match="width"):
        caravan.Ditch(1.0, 0.0, 0.0, -0.1)
    with pytest.raises(ValueError, match="unknown gait 'gallop'"):
        caravan.Gait.from_name("gallop")
    mpc.set_terrain(caravan.Terrain.flat(0.0))
    mpc.set_payload(20.0, np.array([0.1, 0.0, 0.0]))
    x, feet = config.initial_state()
    mpc.step(0.0, x, feet)
    assert mpc.payload_mass == 20.0 and np.allclose(mpc.payload_com, [0.1, 0.0, 0.0])


def test_invalid_team_message_is_the_validators():
    team = caravan.load_scenario(scenario_path("scenarios/push.yaml")).config.team
    team.robots[0].mass = -2.0  # the list refers to the config's robots: this changes the team
    problem = team.validate()
    assert "mass" in problem
    schedules = [caravan.GaitSchedule(caravan.Gait.stand()) for _ in range(team.num_robots)]
    with pytest.raises(ValueError) as error:
        caravan.Mpc(team, caravan.Terrain(), schedules)
    assert str(error.value) == problem


def test_team_terrain_gaits_and_settings_built_in_code():
    laikago = caravan.load_robot_preset("laikago")
    team = caravan.TeamDescription()
    team.robots = [laikago, laikago]
    team.payload.handles = [caravan.HandAttachment([1.2, 0.0, 0.0]), caravan.HandAttachment([-1.2, 0.0, 0.0])]
    terrain = caravan.Terrain.flat(0.0)
    terrain.ditches = [caravan.Ditch(1.0, 0.0, -3.0, 0.2)]
    settings = caravan.MpcSettings()
    settings.ocp.horizon = 10
    settings.sqp.max_iterations = 2
    with pytest.raises(AttributeError):
        settings.horizon = 10  # a misspelt or misplaced setting is refused, not silently added
    config = caravan.SimulationConfig()
    config.team = team
    config.terrain = terrain
    config.gaits = [caravan.GaitSchedule(caravan.Gait.trot()), caravan.GaitSchedule(caravan.Gait.trot(), 0.5)]
    config.mpc = settings
    config.mpc.ocp.set_penalty("friction", 500.0, 0.01)
    assert config.mpc.ocp.penalty("friction") == (500.0, 0.01)
    assert config.validate() == ""
    x, feet = config.initial_state()
    mpc = caravan.Mpc(config)
    plan = mpc.step(0.0, x, feet)
    assert plan["x"].shape == (11, 3, 13)
    assert mpc.stats()["succeeded"], mpc.stats()
    # The second robot's gait is half a cycle behind the first's: opposite diagonals in stance.
    assert not np.array_equal(plan["contacts"][:, 0], plan["contacts"][:, 1])


def test_external_forces_reach_the_plan_and_bad_shapes_are_refused():
    # A push the controller is told of (Mpc::SetExternalForces) is planned against from the next
    # step: the stance forces at stage 0 change; zeros give the plan of a controller never told.
    config = caravan.load_scenario(scenario_path("scenarios/push.yaml")).config
    x, feet = config.initial_state()
    told, untold, zeros = caravan.Mpc(config), caravan.Mpc(config), caravan.Mpc(config)
    push = np.zeros((3, 3))
    push[1, 1] = 120.0
    told.set_external_forces(push)
    zeros.set_external_forces(np.zeros((3, 3)))
    a, b, c = told.step(0.0, x, feet), untold.step(0.0, x, feet), zeros.step(0.0, x, feet)
    assert np.array_equal(told.external_forces, push)
    assert np.array_equal(b["u"], c["u"])
    assert np.max(np.abs(a["u"][0] - b["u"][0])) > 1.0
    with pytest.raises(ValueError, match=r"expected shape \(3, 3\), got \(2, 3\)"):
        told.set_external_forces(np.zeros((2, 3)))
    bad = push.copy()
    bad[2, 0] = np.inf
    with pytest.raises(ValueError, match="SetExternalForces: the force on body 2"):
        told.set_external_forces(bad)
