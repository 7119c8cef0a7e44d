# A short run for the writer, determinism and CLI tests: two Laikagos trot forward for 2 s; robot 1
# is pushed sideways and the payload twisted a little on the way (so both get disturbance columns).
name: short_push
duration: 2.0
plant_rate: 1000
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: trot}
commands:
  - {at: 0.0, vx: 0.2}
disturbances:
  - {body: robot1, at: 0.5, duration: 0.3, force: [0.0, 40.0, 0.0]}
  - {body: payload, at: 1.0, duration: 0.2, torque: [0.0, 0.0, 3.0]}
