# Carrying the beam with a pronk: all four legs together, 0.3 m/s.
name: pronk
description: Two Laikagos carry a beam forward at 0.3 m/s, pronking.
duration: 11.0
plant_rate: 1000
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  # Short flights (a third of a 0.4 s cycle) while the hands hold the beam up. Stance and flight each
  # last a whole number of MPC intervals (8 and 4 of 1/30 s): when all four feet switch together, a
  # switch inside an interval leaves the plan and the plant disagreeing on contact for up to 33 ms.
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: {gait: pronk, period: 0.4, duty: 0.6666666666666666}}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: {gait: pronk, period: 0.4, duty: 0.6666666666666666}}
commands:
  - {at: 0.0, vx: 0.3}
