# A long run to interrupt (CLI SIGINT test): two Laikagos trotting in place for a minute.
name: long_trot
duration: 60.0
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], gait: trot}
  - {preset: laikago, handle: [-1.2, 0.0, 0.0], gait: trot}
