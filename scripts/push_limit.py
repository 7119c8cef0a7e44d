#!/usr/bin/env python3
"""The largest sideways push a team can resist without moving (README, "Push recovery").

  scripts/push_limit.py RUN_FOLDER [T [ROBOT_MASS]]   (T: the state's time, default 3.0 s)

ROBOT_MASS [kg] replaces every robot's mass from config.json (the controller's): on `plant: mujoco` the
articulated Laikago with its Z1 weighs 29.9 kg against the controller's 25.2 kg (README).

Reads the bodies' CoMs, the feet and their contact flags at time T from RUN_FOLDER/trajectory.csv and the
masses from RUN_FOLDER/config.json, and solves a linear program: the largest force P along +y through
one robot's CoM for which ground forces exist at the stance feet, inside the friction cone (64 faces
inscribed in it) or the MPC's inner octagon, with the whole team (robots and payload, the hands being
internal forces) in static equilibrium of forces and moments. Printed per pushed robot, per friction
coefficient, with the stance feet of time T (the hands unlimited), and with the same feet when each robot must balance on its own feet and its hand's wrench with every stance foot's moment
about its hip-abduction axis within hip_torque_limit and each hand-torque axis within
hand_torque_limit (config.json).
"""
import csv
import json
import math
import sys

import numpy as np
from scipy.optimize import linprog

G = 9.81


def push_limit(coms, masses, feet, pushed, mu, faces):
    """Max P (N) along +y at coms[pushed]; feet: list of positions (z = ground)."""
    n = len(feet)
    nv = 3 * n + 1  # foot forces, then P
    A_eq, b_eq = [], []
    gravity = np.zeros(3)
    moment_g = np.zeros(3)
    for c, m in zip(coms, masses):
        w = np.array([0.0, 0.0, -m * G])
        gravity += w
        moment_g += np.cross(c, w)
    e_y = np.array([0.0, 1.0, 0.0])
    for axis in range(3):  # sum f + gravity + P e_y = 0
        row = np.zeros(nv)
        for i in range(n):
            row[3 * i + axis] = 1.0
        row[-1] = e_y[axis]
        A_eq.append(row)
        b_eq.append(-gravity[axis])
    for axis in range(3):  # sum p x f + moments of gravity + c_pushed x P e_y = 0
        row = np.zeros(nv)
        for i, p in enumerate(feet):
            for k in range(3):
                unit = np.zeros(3)
                unit[k] = 1.0
                row[3 * i + k] = np.cross(p, unit)[axis]
        row[-1] = np.cross(coms[pushed], e_y)[axis]
        A_eq.append(row)
        b_eq.append(-moment_g[axis])
    A_ub, b_ub = [], []
    c_face = mu * math.cos(math.pi / faces)  # faces inscribed in the cone
    for i in range(n):
        for j in range(faces):
            a = 2.0 * math.pi * j / faces
            row = np.zeros(nv)
            row[3 * i] = math.cos(a)
            row[3 * i + 1] = math.sin(a)
            row[3 * i + 2] = -c_face
            A_ub.append(row)
            b_ub.append(0.0)
    cost = np.zeros(nv)
    cost[-1] = -1.0
    bounds = [(None, None), (None, None), (0.0, None)] * n + [(0.0, None)]
    res = linprog(cost, A_ub=np.array(A_ub), b_ub=b_ub, A_eq=np.array(A_eq), b_eq=b_eq, bounds=bounds, method="highs")
    return res.x[-1] if res.status == 0 else float("nan")


def push_limit_with_limits(coms, masses, feet, hips, hands, pushed, mu, faces, hip_limit, hand_limit):
    """As push_limit, with each robot in equilibrium on its own (its feet, its hand's wrench) and the
    payload held by the hands: every stance foot's moment about its hip's abduction axis (x, through
    the hip) within hip_limit and each axis of each hand torque within hand_limit (the box of
    mpc.constraints.actuator). feet[i], hips[i]: robot i's stance feet and their hips; hands[i]: its
    hand point. Bodies are level (standing), so body axes are world axes."""
    R = len(feet)
    nf = [len(f) for f in feet]
    offs = np.cumsum([0] + [3 * n + 6 for n in nf])  # per robot: its foot forces, then f_h, tau_h (on the robot)
    nv = offs[-1] + 1
    A_eq, b_eq, A_ub, b_ub = [], [], [], []
    e_y = np.array([0.0, 1.0, 0.0])

    def unit(k):
        u = np.zeros(3)
        u[k] = 1.0
        return u

    payload_f = [np.zeros(nv) for _ in range(3)]
    payload_m = [np.zeros(nv) for _ in range(3)]
    for i in range(R):
        c = coms[i + 1]
        w = np.array([0.0, 0.0, -masses[i + 1] * G])
        fh = offs[i] + 3 * nf[i]
        for axis in range(3):
            rf = np.zeros(nv)
            rm = np.zeros(nv)
            for j, p in enumerate(feet[i]):
                for k in range(3):
                    rf[offs[i] + 3 * j + k] = unit(k)[axis]
                    rm[offs[i] + 3 * j + k] = np.cross(p - c, unit(k))[axis]
            for k in range(3):
                rf[fh + k] = unit(k)[axis]
                rm[fh + k] = np.cross(hands[i] - c, unit(k))[axis]
                rm[fh + 3 + k] = unit(k)[axis]
                # the payload gets -f_h at the hand and -tau_h
                payload_f[axis][fh + k] = -unit(k)[axis]
                payload_m[axis][fh + k] = -np.cross(hands[i] - coms[0], unit(k))[axis]
                payload_m[axis][fh + 3 + k] = -unit(k)[axis]
            if pushed == i + 1:
                rf[-1] = e_y[axis]
            A_eq += [rf, rm]
            b_eq += [-w[axis], 0.0]
        for j, (p, h) in enumerate(zip(feet[i], hips[i])):
            row = np.zeros(nv)
            for k in range(3):
                row[offs[i] + 3 * j + k] = np.cross(p - h, unit(k))[0]
            A_ub += [row, -row]
            b_ub += [hip_limit, hip_limit]
            for q in range(faces):
                a = 2.0 * math.pi * q / faces
                row = np.zeros(nv)
                row[offs[i] + 3 * j] = math.cos(a)
                row[offs[i] + 3 * j + 1] = math.sin(a)
                row[offs[i] + 3 * j + 2] = -mu * math.cos(math.pi / faces)
                A_ub.append(row)
                b_ub.append(0.0)
        for k in range(3):
            row = np.zeros(nv)
            row[fh + 3 + k] = 1.0
            A_ub += [row, -row]
            b_ub += [hand_limit, hand_limit]
    w0 = np.array([0.0, 0.0, -masses[0] * G])
    for axis in range(3):
        A_eq += [payload_f[axis], payload_m[axis]]
        b_eq += [-w0[axis], 0.0]
    cost = np.zeros(nv)
    cost[-1] = -1.0
    bounds = []
    for i in range(R):
        bounds += [(None, None), (None, None), (0.0, None)] * nf[i] + [(None, None)] * 6
    bounds.append((0.0, None))
    res = linprog(cost, A_ub=np.array(A_ub), b_ub=b_ub, A_eq=np.array(A_eq), b_eq=b_eq, bounds=bounds, method="highs")
    return res.x[-1] if res.status == 0 else float("nan")


def main():
    run = sys.argv[1]
    t = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    config = json.load(open(f"{run}/config.json"))
    rows = list(csv.DictReader(open(f"{run}/trajectory.csv")))
    row = min(rows, key=lambda x: abs(float(x["t"]) - t))
    robots = config["robots"]
    masses = [config["payload"]["mass"]] + [r["mass"] for r in robots]
    if len(sys.argv) > 3:
        masses = [masses[0]] + [float(sys.argv[3])] * len(robots)
    bodies = ["payload"] + [f"robot{i + 1}" for i in range(len(robots))]
    coms = [np.array([float(row[f"{b}.p.{c}"]) for c in "xyz"]) for b in bodies]
    names = ["LF", "RF", "LH", "RH"]
    stance, robot_feet, robot_hips, hands = [], [], [], []
    for i, r in enumerate(robots):
        robot_feet.append([])
        robot_hips.append([])
        hands.append(coms[i + 1] + np.array(r["hand_offset"]))
        for f, name in enumerate(names):
            p = np.array([float(row[f"robot{i + 1}.{name}.p.{c}"]) for c in "xyz"])
            if row[f"robot{i + 1}.{name}.contact"] == "1":
                stance.append(p)
                robot_feet[i].append(p)
                robot_hips[i].append(coms[i + 1] + np.array(r["hips"][f]))
    print(f"{run} at t = {row['t']} s: team weight {sum(masses) * G:.1f} N, {len(stance)} stance feet")
    for pushed in range(1, len(bodies)):
        for mu in (0.4, 0.5, 0.6):
            cone = push_limit(coms, masses, stance, pushed, mu, 64)
            octagon = push_limit(coms, masses, stance, pushed, mu, 8)
            limited = push_limit_with_limits(coms, masses, robot_feet, robot_hips, hands, pushed, mu, 64,
                                             robots[0].get("hip_torque_limit") or 1e9,
                                             robots[0].get("hand_torque_limit") or 1e9)
            print(f"  push on {bodies[pushed]}, mu {mu}: {cone:6.1f} N (cone), {octagon:6.1f} N (the MPC's octagon),"
                  f" {limited:6.1f} N within the hip-abduction and"
                  f" hand-torque limits; mu x weight {mu * sum(masses) * G:6.1f} N")


if __name__ == "__main__":
    main()
