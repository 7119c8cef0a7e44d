# Ditch crossing (paper §IV-B, Fig. 1 top): 12 random ditches along the y axis, up to 32 cm wide,
# between x = 1.6 m and 10.1 m. The team changes gait twice on the way; no stance foot may ever be
# inside a ditch.
name: ditches
description: Two Laikagos carry a beam across 12 random ditches (up to 32 cm), trot - crawl - trot.
duration: 32.0
plant_rate: 1000
mpc:
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  # A stiffer penalty with a 2 cm blend: the optimum stays clear of the ditch edges (with Table I's
  # K = 42, eps = 1e-4 the footholds land a few millimetres inside); the same for every family.
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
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
# Every check ends the run. Per 0.1 s the friction cone cuts at most 0.001 x the team's weight
# (budget 0.05; 0.065 with the paper's pyramid (10), 0.22 before the globalization).
failures:
  fatal: [grip_lost, leg_overextension, foot_in_ditch, foot_outside_regions, fallen, non_finite, grasp_torn,
          swing_force_dropped, friction_cutoff]
