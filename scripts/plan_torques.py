#!/usr/bin/env python3
"""What a run's wrenches ask of the joints: per robot, the largest hip-abduction torque its stance
ground forces need (the moment of each foot's force about its hip's x axis, from trajectory.csv and
the hips in config.json) and the largest hand torque, over a time window.

    scripts/plan_torques.py RUN_DIR [T_FROM T_TO]

On a single-rigid-body run these are the plan's forces (the plant applies them as given), so this
says whether the articulated robot could have produced them: Laikago's hips give 20 N m, the Z1
arm's wrist 30 N m (URDF efforts). Standard library only.
"""
import csv
import json
import math
import sys


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def rotation(row, prefix):
    w, x, y, z = (float(row[f"{prefix}.q.{k}"]) for k in "wxyz")
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def vec(row, name):
    return [float(row[f"{name}.{k}"]) for k in "xyz"]


def main():
    if len(sys.argv) not in (2, 4):
        sys.exit(__doc__)
    run = sys.argv[1]
    t_from, t_to = (float(sys.argv[2]), float(sys.argv[3])) if len(sys.argv) == 4 else (-math.inf, math.inf)
    with open(f"{run}/config.json") as f:
        robots = json.load(f)["robots"]
    with open(f"{run}/trajectory.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if t_from <= float(r["t"]) <= t_to]
    for i, robot in enumerate(robots, start=1):
        p = f"robot{i}"
        hip_max = hand_max = 0.0
        over = samples = 0
        for r in rows:
            R = rotation(r, p)
            com = vec(r, f"{p}.p")
            x_axis = [R[0][0], R[1][0], R[2][0]]
            for foot, name in enumerate(["LF", "RF", "LH", "RH"]):
                if float(r[f"{p}.{name}.contact"]) < 0.5:
                    continue
                hip = [com[k] + dot(R[k], robot["hips"][foot]) for k in range(3)]
                lever = [a - b for a, b in zip(vec(r, f"{p}.{name}.p"), hip)]
                tau = abs(dot(cross(lever, vec(r, f"{p}.{name}.f")), x_axis))
                hip_max = max(hip_max, tau)
                samples += 1
                over += tau > 20.0
            hand_max = max(hand_max, math.sqrt(dot(vec(r, f"{p}.hand.tau"), vec(r, f"{p}.hand.tau"))))
        share = 100.0 * over / samples if samples else 0.0
        print(f"{p}: hip-abduction torque max {hip_max:.1f} N m ({share:.0f}% of stance samples over 20 N m), "
              f"hand torque max {hand_max:.1f} N m")


if __name__ == "__main__":
    main()
