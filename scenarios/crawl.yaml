# Carrying the beam with a crawl (walk): one leg at a time, three always on the ground, 0.3 m/s.
name: crawl
description: Two Laikagos carry a beam forward at 0.3 m/s with a crawl.
duration: 11.0
plant_rate: 1000
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  # A quick crawl: at 0.3 m/s a slower cycle leaves each foot in stance too long for the legs' reach.
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: {gait: crawl, period: 0.8, duty: 0.75}}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: {gait: crawl, period: 0.8, duty: 0.75}}
commands:
  - {at: 0.0, vx: 0.3}
