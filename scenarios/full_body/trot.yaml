# Full-body plant (issue 9): two articulated Laikagos in MuJoCo trot forward with the beam at 0.3 m/s
# for 10 s. After 2 s the payload's mean speed error must stay below 0.05 m/s and nobody may fall.
name: fb_trot
description: Two articulated Laikagos in MuJoCo trot a beam forward at 0.3 m/s.
duration: 10.0
plant_rate: 1000
plant: mujoco
velocity_error_from: 2.0
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: {gait: trot, period: 0.5, duty: 0.6}}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: {gait: trot, period: 0.5, duty: 0.6}}
commands:
  - {at: 0.0, vx: 0.3}
