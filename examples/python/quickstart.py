"""Quick start (docs/api.md): the C++ quick start's team from Python, one control step, then the closed
loop as `caravan run` does it.   PYTHONPATH=build/python /usr/bin/python3 examples/python/quickstart.py [RUN_DIR]"""
import sys

import caravan

config = caravan.SimulationConfig()  # Table I defaults, flat ground at z = 0
config.team.robots = [caravan.load_robot_preset("laikago")] * 2  # ValueError naming a bad preset
config.team.payload.handles = [caravan.HandAttachment([x, 0.0, 0.0]) for x in (1.2, -1.2)]  # in B0 [m]
config.gaits = [caravan.GaitSchedule(caravan.Gait.trot(), shift) for shift in (0.0, 0.5)]
robot = config.team.robots[0]  # the beam where the robots stand at their nominal height (flat ground)
config.payload_initial_position = [0.0, 0.0, robot.nominal_height + robot.hand_offset_B[2]]
walk = caravan.VelocityCommand(vx=0.2)  # heading frame: vx, vy [m/s], yaw_rate [rad/s]
config.commands = [caravan.CommandSegment(0.5, walk)]  # from t = 0.5 s on
config.duration = 3.0  # [s]

mpc = caravan.Mpc(config)  # the controller ClosedLoop builds; ValueError on an invalid team
x, feet_W = config.initial_state()  # (R+1, 13): payload, robots; (R, 4, 3): LF RF LH RH, world [m]
plan = mpc.step(0.0, x, feet_W)  # a dict of arrays over the horizon, stage 0 at t0
stance = plan["contacts"][0]  # (R, 4) stance flags at stage 0
ground = plan["u"][0, :, 2:24:6][stance].sum()  # stance feet's vertical forces f_f.z [N]
weight = -config.team.gravity[2] * (config.team.payload.mass + sum(r.mass for r in config.team.robots))
print("step 0: %s, %d iterations; the ground carries %.1f N of %.1f N" % (
    mpc.stats()["status"], mpc.stats()["iterations"], ground, weight))

scenario = caravan.Scenario()
scenario.name, scenario.config = "quickstart", config
run = caravan.run(scenario, sys.argv[1] if len(sys.argv) > 1 else "runs/quickstart", overwrite=True)
moved = run.trajectory["payload.p.x"][-1] - run.trajectory["payload.p.x"][0]
asked = walk.vx * (config.duration - 0.5)
print("closed loop: %s; payload moved %.3f m (asked %.3f m); median solve %.2f ms" % (
    run.summary["outcome"], moved, asked, run.summary["solve_time_ms"]["median"]))
sys.exit(0 if run.summary["outcome"] == "completed" and abs(moved - asked) < 0.25 * asked
         and abs(ground - weight) < 0.1 * weight else 1)
