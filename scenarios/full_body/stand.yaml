# Full-body plant (issue 9): two Laikagos in MuJoCo stand holding the beam for 5 s; each robot tracks
# the plan with its whole-body controller at 1 kHz. The payload must not drift (< 1 cm) and no joint
# may saturate.
name: fb_stand
description: Two articulated Laikagos in MuJoCo stand holding a beam for 5 s.
duration: 5.0
plant_rate: 1000
plant: mujoco
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
# The solid box's inertia: the paper's diag(1.6, 24, 1.6) is no rigid body's (1.6 + 1.6 < 24).
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: stand}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: stand}
