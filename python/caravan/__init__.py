"""Caravan from Python: scenarios, the controller (Mpc) and the closed loop.

Arrays are numpy float64 in SI units. The layouts (the same as trajectory.csv's columns):

- A team state x has shape (R+1, 13): row 0 the payload, row i robot i; columns
  p (world, 3) [m], q (w, x, y, z: body to world, 4), v (world, 3) [m/s], w (body frame, 3) [rad/s].
- Feet have shape (R, 4, 3): robot, foot (LF, RF, LH, RH), world xyz [m].
- Mpc.step(time, x, feet_W) returns the plan as a dict over stages k = 0..N at t0 + k dt:
    t0, dt                 floats [s]
    x                      (N+1, R+1, 13)  planned states, as above (payload row: its CoM)
    u                      (N, R, 30)      inputs per robot: per foot f (0..3) columns 6f..6f+2 the
                                           ground force f_f [N], 6f+3..6f+5 the foot relative to the
                                           CoM r_f [m] (both world); 24..26 the hand force f_h [N],
                                           27..29 the hand torque tau_h [N m] acting on the robot (world)
    contacts               (N+1, R, 4)     bool, stance flags s_{k,f}
    feet_W                 (N+1, R, 4, 3)  stance foothold (or the next one) [m], world
    next_touchdown_valid   (R, 4)          bool: a touchdown lies in the horizon
    next_touchdown_time    (R, 4)          [s] (nan when not valid)
    next_touchdown_p_W     (R, 4, 3)       [m] world (nan when not valid)
    payload_reference      (N+1, 13)       the payload reference x^0*
  and Mpc.stats() a dict (status, iterations, cost, max_violation per kind, ...).
- run(scenario, out_dir) runs the closed loop like `caravan run` and returns read_run(out_dir):
  trajectory and mpc as dicts of column name -> array (the CSV headers, e.g. "payload.p.y",
  "robot1.hand.f.x"), summary and config as dicts (summary.json, config.json).

C++ errors keep their messages: ScenarioError (a ValueError) for scenario files, ValueError for
std::invalid_argument (bad teams, gaits, terrains, settings), RunWriteError (an OSError) when the
run folder cannot be written, RuntimeError otherwise.
"""
import csv
import json
import os

import numpy as np

from . import _caravan
from ._caravan import *  # noqa: F401,F403
from ._caravan import _run

__all__ = [name for name in dir(_caravan) if not name.startswith("_")] + ["run", "read_run", "RunData"]


class RunData:
    """A run folder's contents: trajectory and mpc (column -> array), summary, config (dicts)."""

    def __init__(self, run_dir):
        self.dir = run_dir
        self.trajectory = _read_csv(os.path.join(run_dir, "trajectory.csv"))
        self.mpc = _read_csv(os.path.join(run_dir, "mpc.csv"))
        with open(os.path.join(run_dir, "summary.json")) as f:
            self.summary = json.load(f)
        with open(os.path.join(run_dir, "config.json")) as f:
            self.config = json.load(f)

    def __repr__(self):
        return "RunData(%r: %d plant rows, %d MPC rows, outcome %s)" % (
            self.dir, len(self.trajectory.get("t", [])), len(self.mpc.get("t", [])),
            self.summary.get("outcome"))


def _read_csv(path):
    """Column name -> array: float64 where every entry is a number (nan for 'nan'), else str."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    columns = {}
    for j, name in enumerate(header):
        values = [row[j] if j < len(row) else "" for row in body]
        try:
            columns[name] = np.array([float(v) for v in values], dtype=np.float64)
        except ValueError:
            columns[name] = np.array(values, dtype=str)
    return columns


def read_run(run_dir):
    """Reads a run folder written by `caravan run` or run()."""
    return RunData(run_dir)


def run(scenario, out_dir, overwrite=False, replay=True):
    """Runs the scenario (a Scenario, or a path to a scenario file) in closed loop into out_dir
    (created; an existing run folder is replaced only with overwrite=True) and returns its RunData.
    A run that fails a check still returns: see data.summary["outcome"]."""
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(os.fspath(scenario))  # noqa: F405
    os.makedirs(out_dir, exist_ok=True)
    if os.listdir(out_dir) and not overwrite:
        raise FileExistsError("the run folder %s is not empty; pass overwrite=True to replace its run files"
                              % out_dir)
    _run(scenario, out_dir, replay)
    return read_run(out_dir)
