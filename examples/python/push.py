#!/usr/bin/env python3
"""The paper's Fig. 5 from Python: run the push (scenarios/push.yaml) and plot the hand forces on
the payload (x and y) and every body's y position against time, with the push shaded.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/push.py [--duration 5] [--png fig5.png]
"""
import argparse
import os

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

import caravan  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default=os.path.join(here, "..", "..", "scenarios", "push.yaml"))
parser.add_argument("--duration", type=float, help="simulated time [s] (default: the scenario's, 8 s)")
parser.add_argument("--out", default="runs/push-python", help="run folder (replaced)")
parser.add_argument("--png", default="push_fig5.png")
args = parser.parse_args()

scenario = caravan.load_scenario(args.scenario)
if args.duration:
    scenario.config.duration = args.duration
run = caravan.run(scenario, args.out, overwrite=True, replay=False)
print("%s: %s, payload moved at most %.3f m" % (scenario.name, run.summary["outcome"],
                                               run.summary["payload_tracking"]["max_displacement_m"]))

tr, t = run.trajectory, run.trajectory["t"]
robots = scenario.config.team.num_robots
colors = ["tab:orange", "tab:blue", "tab:red", "tab:purple"]  # the paper's: pushed robot orange
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
for axis, ax in zip("xy", axes[:2]):
    for i in range(1, robots + 1):  # the payload receives -f_h (robot<i>.hand.f acts on the robot)
        ax.plot(t, -tr["robot%d.hand.f.%s" % (i, axis)], color=colors[i - 1], label="robot %d" % i)
    ax.set_ylabel("$f_{h,%s}$ on payload [N]" % axis)
axes[2].plot(t, tr["payload.p.y"], color="tab:green", label="payload")
for i in range(1, robots + 1):
    axes[2].plot(t, tr["robot%d.p.y" % i], color=colors[i - 1], label="robot %d" % i)
axes[2].set_ylabel("y [m]")
axes[2].set_xlabel("t [s]")
for d in scenario.config.disturbances:
    for ax in axes:
        ax.axvspan(d.start_time, d.start_time + d.duration, color="0.85", zorder=0)
for ax in axes:
    ax.grid(True, alpha=0.3)
axes[2].legend(loc="upper right", ncol=robots + 1, fontsize="small")
fig.suptitle("Fig. 5: %s (push shaded)" % scenario.name)
fig.tight_layout()
fig.savefig(args.png, dpi=120)
print("figure: %s" % args.png)
raise SystemExit(0 if run.summary["outcome"] == "completed" else 1)
