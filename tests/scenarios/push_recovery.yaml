# Push recovery (issue 10): scenarios/push.yaml shortened, with the push at the gait phase where it is
# hardest for the nominal footholds (t = 1.45 s, the same phase as 3.45 s in the shipped push) and a
# little stronger than the paper's (174 N): without capture-point footholds robot 1 loses its grip
# (tests/io/push_recovery_test.cpp runs it both ways).
name: push_recovery
duration: 2.85
plant_rate: 1000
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
  capture_point: {gain: 1.0, max_shift: 0.25}
payload:
  mass: 16.0
  inertia: [1.6, 24.0, 1.6]
  size: [4.2, 0.15, 0.15]
  initial_position: [0.0, 0.0]
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], nominal_height: 0.40, gait: trot}
commands:
  - {at: 0.0, vx: 0.0, vy: 0.0, yaw_rate: 0.0}
disturbances:
  - {body: robot1, at: 1.45, duration: 0.8, force: [0.0, 174.0, 0.0]}
