# One second of the full-body trot (scenarios/full_body/trot.yaml) for the command-line tests.
name: fb_short_trot
duration: 1.0
plant_rate: 1000
plant: mujoco
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: trot}
commands:
  - {at: 0.0, vx: 0.3}
