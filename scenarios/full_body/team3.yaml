# Full-body plant (issue 9): Laikago (trot), A1 (quick trot) and Aliengo (crawl), articulated in MuJoCo,
# carry the beam at 0.3 m/s for 10 s, each arm posed by inverse kinematics onto its handle.
name: fb_team3
description: Articulated Laikago, A1 and Aliengo in MuJoCo carry a beam at 0.3 m/s with three gaits.
duration: 10.0
plant_rate: 1000
plant: mujoco
velocity_error_from: 2.0
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
  - {preset: a1, handle: [0.0, 0.0, 0.0], hand_offset: [0.248, 0.0, 0.347],
     gait: {gait: trot, period: 0.4, duty: 0.6}}
  - {preset: aliengo, handle: [-1.2, 0.0, 0.0], hand_offset: [0.306, 0.0, 0.231],
     gait: {gait: crawl, period: 0.8, duty: 0.75}}
commands:
  - {at: 0.0, vx: 0.3}
