# A heterogeneous team of three (paper §IV-B, video): Laikago, A1 and Aliengo, each with its own
# gait, carry the beam at 0.3 m/s. The hands meet the beam at a common height of 0.65 m: each
# robot's hand_offset z is 0.65 m minus its nominal height.
name: team3
description: Laikago (trot), A1 (quick trot) and Aliengo (crawl) carry a beam at 0.3 m/s.
duration: 11.0
plant_rate: 1000
mpc: {rate: 30, horizon: 15, dt: 0.0333333333333333}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [1.2, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
  - {preset: a1, handle: [0.0, 0.0, 0.0], hand_offset: [0.248, 0.0, 0.347],
     gait: {gait: trot, period: 0.4, duty: 0.6}}
  - {preset: aliengo, handle: [-1.2, 0.0, 0.0], hand_offset: [0.306, 0.0, 0.231],
     gait: {gait: crawl, period: 0.8, duty: 0.75}}
commands:
  - {at: 0.0, vx: 0.3}
