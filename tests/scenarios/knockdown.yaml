# A run that must fail: robot 2 is shoved with 3 kN sideways at t = 0.3 s.
name: knockdown
duration: 2.0
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: trot}
disturbances:
  - {body: robot2, at: 0.3, duration: 0.5, force: [0.0, 3000.0, 0.0]}
