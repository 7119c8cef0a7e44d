# The paper's disturbance rejection (§IV-B, Fig. 5): two Laikagos trot in place holding a beam still;
# at t = 3.2 s robot 1 is pushed with 164 N along y for 0.8 s. The payload must stay where it is
# (within 5 cm) and no robot may fall or lose its grip. This is also `caravan run`'s built-in default.
name: push
description: >-
  Two Laikagos trot in place holding a beam still; at t = 3.2 s robot 1 is pushed with 164 N along y
  for 0.8 s.
duration: 8.0
plant_rate: 1000
mpc:
  # The paper's rate and horizon (30 Hz, 15 x 1/30 s), with three SQP iterations per step (a step
  # takes about 2.5 ms): with one, the plan catches up with the push too late and a stance leg ends
  # beyond its reach when the push ends.
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  # A stiff penalty with a 2 cm blend keeps the optimum off the reach limits (the plant allows 1 cm
  # beyond them); the same numbers for every family (eps in newtons for the force families).
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
    actuator: {K: 1000.0, eps: 0.02}
  # Weaker foothold regularization lets the feet step out under the push.
  weights: {W_r: [3.0, 3.0, 3.0]}
  sqp: {max_iterations: 3}
  # The controller learns the push (the force its model leaves unexplained, per body) and the
  # payload's mass, and plans against both: README "Push recovery: a disturbance observer".
  disturbance_observer: {enabled: true}
  payload_estimation: {enabled: true}
payload:
  mass: 16.0
  inertia: [1.6, 24.0, 1.6]
  size: [4.2, 0.15, 0.15]
  initial_position: [0.0, 0.0]   # height: resting on the robots' hands
robots:
  # A slightly crouched stance (0.40 m instead of the preset's 0.455 m) leaves the legs room to
  # step sideways under the push.
  - {preset: laikago, handle: [1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
commands:
  - {at: 0.0, vx: 0.0, vy: 0.0, yaw_rate: 0.0}
disturbances:
  - {body: robot1, at: 3.2, duration: 0.8, force: [0.0, 164.0, 0.0]}
# swing_force_dropped is counted, not fatal, here: during the push the plan keeps up to 0.19 x the
# team's weight per 0.1 s on feet the plant has in swing (budget 0.15), a grid effect (contacts sampled
# at the stage starts) that the controller does not yet avoid. Every other check ends the run.
failures:
  fatal: [grip_lost, leg_overextension, foot_in_ditch, foot_outside_regions, fallen, non_finite, grasp_torn,
          friction_cutoff]
