# Full-body plant (issue 9, the stretch goal): scenarios/ditches.yaml on articulated Laikagos in MuJoCo,
# the ditches cut 0.6 m deep into the ground. The plan keeps stance feet 5 cm beyond every ditch edge
# (mpc.ditch_margin): a real foot lands a few centimetres off its target and its sphere rolls in stance.
name: fb_ditches
description: Articulated Laikagos in MuJoCo carry a beam across 12 random ditches, trot - crawl - trot.
plant: mujoco
duration: 32.0
plant_rate: 1000
mpc:
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  ditch_margin: 0.05
  # A stiffer penalty with a 2 cm blend: the optimum stays clear of the ditch edges (with Table I's
  # K = 42, eps = 1e-4 the footholds land a few millimetres inside); the same for every family.
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
payload: {mass: 16.0, inertia: [0.06, 23.55, 23.55], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
ditches: {random: {count: 12, max_width: 0.32, min_width: 0.16, x_range: [1.6, 10.1], min_gap: 0.35, seed: 7}}
robots:
  # Crouched (0.38 m instead of 0.455 m): the legs reach far enough forward and back to step over
  # the widest ditches.
  - preset: laikago
    handle: [1.2, 0.0, 0.0]
    nominal_height: 0.38
    gait: &gaits
      - {at: 0.0, gait: trot, period: 0.5, duty: 0.6}
      - {at: 10.0, gait: crawl, period: 0.8, duty: 0.75}
      - {at: 20.0, gait: trot, period: 0.5, duty: 0.6}
  - preset: laikago
    handle: [-1.2, 0.0, 0.0]
    nominal_height: 0.38
    gait: *gaits
commands:
  - {at: 0.0, vx: 0.4}
  - {at: 9.5, vx: 0.25}   # slower for the crawl
  - {at: 20.0, vx: 0.4}
