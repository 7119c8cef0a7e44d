# Full-body plant (issue 9): the paper's push on articulated Laikagos in MuJoCo: both trot in place
# holding the beam; at t = 3.2 s robot 1 is pushed with 164 N along y for 0.8 s.
name: fb_push
description: The paper's 164 N push on articulated Laikagos in MuJoCo.
duration: 8.0
plant_rate: 1000
plant: mujoco
mpc:
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
    actuator: {K: 1000.0, eps: 0.02}
  weights: {W_r: [3.0, 3.0, 3.0]}
  sqp: {max_iterations: 3}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
commands:
  - {at: 0.0, vx: 0.0, vy: 0.0, yaw_rate: 0.0}
disturbances:
  - {body: robot1, at: 3.2, duration: 0.8, force: [0.0, 164.0, 0.0]}
