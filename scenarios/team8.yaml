# Eight robots, a one-second horizon, in delay mode: two of each of the Laikago, A1 and Aliengo and two
# more Laikagos carry a 6.4 m beam at 0.3 m/s. Every plan is applied only once its solve time has passed
# (modelled as 30 ms per SQP iteration, what one iteration of this team takes on the project's 2-core VM),
# so each solve plans from the state predicted at the end of the expected solve time (compensate), and
# the first solve is a single SQP iteration with the full step from the cold start (about 30 ms instead
# of the 0.45 s of a converged one, or 83 ms with the line search, during which the robots would have to
# stand); no extra iterations, each of which would add 30 ms of delay. README "Delay mode".
name: team8
description: Eight robots (Laikago, A1, Aliengo) carry a 6.4 m beam at 0.3 m/s with N = 30 in delay mode.
duration: 11.0
plant_rate: 1000
mpc:
  rate: 30
  horizon: 30
  dt: 0.0333333333333333
  delay_by_solve_time: true
  solve_time: {source: model, fixed_ms: 1.0, per_iteration_ms: 30.0, compensate: true}
  sqp: {max_iterations_first: 1, first_line_search: false, max_extra_iterations: 0}
payload: {mass: 32.0, inertia: [3.2, 110.0, 3.2], size: [6.4, 0.15, 0.15], initial_position: [0.0, 0.0]}
robots:
  - {preset: laikago, handle: [2.8, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
  - {preset: a1, handle: [2.0, 0.0, 0.0], hand_offset: [0.248, 0.0, 0.347], gait: trot}
  - {preset: aliengo, handle: [1.2, 0.0, 0.0], hand_offset: [0.306, 0.0, 0.231], gait: trot}
  - {preset: laikago, handle: [0.4, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
  - {preset: laikago, handle: [-0.4, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
  - {preset: a1, handle: [-1.2, 0.0, 0.0], hand_offset: [0.248, 0.0, 0.347], gait: trot}
  - {preset: aliengo, handle: [-2.0, 0.0, 0.0], hand_offset: [0.306, 0.0, 0.231], gait: trot}
  - {preset: laikago, handle: [-2.8, 0.0, 0.0], hand_offset: [0.293, 0.0, 0.195], gait: trot}
commands:
  - {at: 0.0, vx: 0.3}
