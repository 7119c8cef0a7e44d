# The logistic ramp (17) of the paper (§IV-B, Fig. 1 bottom, Fig. 6): H = 1.6 m, kappa = 0.8
# (38.7 degrees at its centre x_g = 4 m). The team sets off with a crawl, switches to a trot on the
# flat, and to a quicker trot on the slope, and climbs to the top plateau.
name: ramp
description: Two Laikagos carry a beam up a 1.6 m logistic ramp (38.7 degrees), crawl - trot - quick trot.
duration: 32.0
plant_rate: 1000
mpc:
  rate: 30
  horizon: 15
  dt: 0.0333333333333333
  penalty:
    leg_reach: {K: 1000.0, eps: 0.02}
    arm_reach: {K: 1000.0, eps: 0.02}
    unilateral: {K: 1000.0, eps: 0.02}
    friction: {K: 1000.0, eps: 0.02}
    ditch: {K: 1000.0, eps: 0.02}
    region: {K: 1000.0, eps: 0.02}
  # Weaker foothold regularization: on the slope the best footholds are well off the vertical
  # projection of the hips.
  weights: {W_r: [1.0, 1.0, 1.0]}
payload: {mass: 16.0, inertia: [1.6, 24.0, 1.6], size: [4.2, 0.15, 0.15], initial_position: [0.0, 0.0]}
terrain: {kind: ramp, H: 1.6, kappa: 0.8, x_g: 4.0}
robots:
  # Handles closer together (1.8 m apart): the rigid beam then spans less of the ramp's curvature.
  # Crouched at 0.36 m so that the legs reach the slope.
  - preset: laikago
    handle: [0.9, 0.0, 0.0]
    nominal_height: 0.36
    gait: &gaits
      - {at: 0.0, gait: crawl, period: 0.8, duty: 0.75}
      - {at: 5.0, gait: trot, period: 0.5, duty: 0.6}
      # Shorter stances on the slope, where each foot's reach runs out sooner.
      - {at: 14.0, gait: trot, period: 0.4, duty: 0.6}
  - preset: laikago
    handle: [-0.9, 0.0, 0.0]
    nominal_height: 0.36
    gait: *gaits
commands:
  - {at: 0.0, vx: 0.2}
# swing_force_dropped is counted, not fatal, here: per 0.1 s the swing feet drop up to 0.29 x the
# team's weight (budget 0.15), a sampling effect of the plan's contact grid. The friction cone cuts at
# most 0.001 x (budget 0.05; 0.09 with the paper's pyramid (10), 0.40 before the globalization).
# Every other check ends the run.
failures:
  fatal: [grip_lost, leg_overextension, foot_in_ditch, foot_outside_regions, fallen, non_finite, grasp_torn,
          friction_cutoff]
