#!/usr/bin/env python3
"""Static joint loads of a preset's arm at its nominal pose (README, "Actuator limits").

  scripts/arm_loads.py [PRESET] [HAND_FORCE_N]     (default: laikago, 78.48 N = half of a 16 kg beam)

Reads the preset (data/presets/PRESET.yaml: arm URDF, nominal joint angles, hand link and point) and the
arm URDF (joint origins and axes, link masses and centres of mass), computes the forward kinematics at
the nominal pose, and prints for every revolute joint the moment about its axis of (a) a vertical hand
force of HAND_FORCE_N newtons carried by the hand (a payload's weight share) and (b) the weight of the
arm's links beyond that joint, against the joint's URDF effort.
"""
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

DATA = Path(__file__).resolve().parent.parent / "data"
G = 9.81


def rot_rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def rot_axis(a, q):
    x, y, z = a
    c, s, v = math.cos(q), math.sin(q), 1.0 - math.cos(q)
    return [[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v]]


def mat(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def app(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def vec(text, default="0 0 0"):
    return [float(x) for x in (text or default).split()]


def main():
    preset_name = sys.argv[1] if len(sys.argv) > 1 else "laikago"
    hand_force = float(sys.argv[2]) if len(sys.argv) > 2 else 16.0 * G / 2.0
    preset = yaml.safe_load((DATA / "presets" / f"{preset_name}.yaml").read_text())
    arm = preset["arm"]
    q_nominal = arm.get("joints", {})
    root = ET.parse(DATA / arm["urdf"]).getroot()
    joints = {j.find("child").get("link"): j for j in root.findall("joint")}
    inertial = {}
    for link in root.findall("link"):
        m = link.find("inertial/mass")
        if m is not None:
            inertial[link.get("name")] = (float(m.get("value")), vec(link.find("inertial/origin").get("xyz")))
    # The chain from the hand link up to the root, then forward kinematics from the root down.
    chain = [arm["hand_link"]]
    while chain[-1] in joints:
        chain.append(joints[chain[-1]].find("parent").get("link"))
    chain.reverse()
    R, p = [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0]
    frames, revolute = {chain[0]: (R, p)}, []
    for link in chain[1:]:
        j = joints[link]
        o = j.find("origin")
        p = add(p, app(R, vec(o.get("xyz") if o is not None else None)))
        R = mat(R, rot_rpy(*vec(o.get("rpy") if o is not None else None)))
        if j.get("type") == "revolute":
            axis = vec(j.find("axis").get("xyz"), "1 0 0")
            revolute.append((j.get("name"), p, app(R, axis), float(j.find("limit").get("effort")), chain.index(link)))
            R = mat(R, rot_axis(axis, q_nominal.get(j.get("name"), 0.0)))
        frames[link] = (R, p)
    Rh, ph = frames[arm["hand_link"]]
    hand = add(ph, app(Rh, arm.get("hand_point", [0.0, 0.0, 0.0])))
    down = [0.0, 0.0, -1.0]
    print(f"{preset_name}: {arm['urdf']} at {q_nominal}; hand force {hand_force:.2f} N downwards")
    for name, o, a, effort, index in revolute:
        load = abs(dot(a, cross(sub(hand, o), [hand_force * d for d in down])))
        own = 0.0
        for link in chain[index:]:
            if link in inertial:
                m, c = inertial[link]
                Rl, pl = frames[link]
                own += dot(a, cross(sub(add(pl, app(Rl, c)), o), [m * G * d for d in down]))
        total = abs(dot(a, cross(sub(hand, o), [hand_force * d for d in down])) + own)
        print(f"  {name:8s} axis {tuple(round(x, 3) for x in a)}: hand force {load:5.1f} N m, with the arm's own"
              f" weight {total:5.1f} N m, effort {effort:.0f} N m ({100 * total / effort:.0f} %)")


if __name__ == "__main__":
    main()
