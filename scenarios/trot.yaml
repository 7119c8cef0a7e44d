# Carrying the beam with a trot (paper §IV-B, gaits): two Laikagos walk forward at 0.4 m/s.
name: trot
description: Two Laikagos carry a beam forward at 0.4 m/s with a trot.
duration: 11.0
plant_rate: 1000
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: {gait: trot, period: 0.5, duty: 0.6}}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: {gait: trot, period: 0.5, duty: 0.6}}
commands:
  - {at: 0.0, vx: 0.4}
