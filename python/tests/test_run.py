"""Scenarios and the closed loop from Python, against the command-line tool."""
import os
import signal
import subprocess
import threading

import numpy as np
import pytest

import caravan
from conftest import scenario_path, tool


def test_scenario_error_has_the_cli_message(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nrobots:\n  - {preset: laikago, handle: [0.0, 0.0, 0.0]}\nmpc: {horizon: -3}\n")
    with pytest.raises(caravan.ScenarioError) as error:
        caravan.load_scenario(str(bad))
    assert isinstance(error.value, ValueError)
    message = str(error.value)
    assert message.startswith(str(bad) + ":4:") and "horizon" in message
    cli = subprocess.run([tool("CARAVAN_CLI"), "run", str(bad), "--out", str(tmp_path / "run")],
                         capture_output=True, text=True)
    assert cli.returncode == 2
    assert "caravan: " + message in cli.stderr.splitlines()


def test_scenario_round_trips_through_json():
    scenario = caravan.load_scenario(scenario_path("scenarios/push.yaml"))
    again = caravan.load_scenario_text(scenario.to_json(), "config.json")
    assert again.to_json() == scenario.to_json()
    assert again.config.team.num_robots == 2 and again.config.disturbances[0].force_W[1] == 164.0


def test_run_gives_the_cli_run_folder_as_arrays(tmp_path):
    path = scenario_path("tests/scenarios/short_push.yaml")
    scenario = caravan.load_scenario(path)
    scenario.config.duration = 0.5
    (tmp_path / "short.yaml").write_text(scenario.to_json())  # the same shortened scenario for the CLI
    data = caravan.run(scenario, str(tmp_path / "py"), replay=False)
    cli_dir = tmp_path / "cli"
    subprocess.run([tool("CARAVAN_CLI"), "run", str(tmp_path / "short.yaml"), "--out", str(cli_dir)],
                   check=True, capture_output=True)
    cli = caravan.read_run(str(cli_dir))

    assert data.summary["outcome"] == "completed"
    rows = data.summary["rows"]["trajectory"]
    assert rows == round(0.5 * scenario.config.plant_rate) + 1
    assert len(data.trajectory["t"]) == rows and len(data.mpc["t"]) == data.summary["rows"]["mpc"]
    with open(os.path.join(data.dir, "trajectory.csv")) as f:
        assert list(data.trajectory) == f.readline().strip().split(",")
    # The run is deterministic: the same files as `caravan run` writes, column by column.
    assert list(data.trajectory) == list(cli.trajectory) and list(data.mpc) == list(cli.mpc)
    for name, column in data.trajectory.items():
        assert np.array_equal(column, cli.trajectory[name], equal_nan=True), name
    for name, column in data.mpc.items():
        if name.startswith("time."):
            continue  # measured solve times differ from run to run
        if column.dtype.kind == "f":
            assert np.array_equal(column, cli.mpc[name], equal_nan=True), name
        else:
            assert list(column) == list(cli.mpc[name]), name
    # The push acts on robot 1 along y from 0.5 s: its disturbance column says so.
    push = data.trajectory["robot1.disturbance.f.y"]
    assert push[data.trajectory["t"] < 0.5].max() == 0.0 and push.max() == 40.0

    with pytest.raises(FileExistsError):
        caravan.run(scenario, str(tmp_path / "py"))


def test_run_refuses_an_inconsistent_config(tmp_path):
    scenario = caravan.load_scenario(scenario_path("tests/scenarios/short_push.yaml"))
    scenario.config.gaits = [scenario.config.gaits[0]]  # one schedule for two robots
    with pytest.raises(ValueError, match="gait"):
        caravan.run(scenario, str(tmp_path / "run"))


def test_run_stops_on_keyboard_interrupt(tmp_path):
    scenario = caravan.load_scenario(scenario_path("scenarios/push.yaml"))
    scenario.config.duration = 120.0  # half a minute of wall time: the interrupt ends it first
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            caravan.run(scenario, str(tmp_path / "run"), replay=False)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    data = caravan.read_run(str(tmp_path / "run"))
    assert data.summary["outcome"] == "interrupted"
    assert 0 < len(data.trajectory["t"]) < 120.0 * scenario.config.plant_rate
