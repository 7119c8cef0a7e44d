# Laikago (Unitree) with a Unitree Z1 arm on its back: the robot of the paper's experiments
# (Table I, "Laikago with arm"). Paths are relative to the data directory.
name: laikago
urdf: robots/laikago.urdf
# Nominal joint angles [rad], the same on all four legs (hip mirrored on the right legs).
# calf = -2 thigh puts each foot under its thigh joint; thigh 0.6 gives a lumped CoM height of
# about 0.45 m over the foot centres.
stance: {hip: 0.0, thigh: 0.6, calf: -1.2}
# l_f = margin * (thigh + calf length) = 0.9 * 0.5 m.
leg_reach_margin: 0.9
arm:
  urdf: robots/z1_arm.urdf
  # Arm root frame (link00, its base) on top of the trunk's collision box, trunk frame [m].
  mount_xyz: [0.10, 0.0, 0.1105]
  # Folded forward: upper arm up and back, forearm forward and down, flange level. The arm's
  # links are lumped at this pose and its flange is the default hand position.
  joints: {joint1: 0.0, joint2: 1.1, joint3: -0.3, joint4: -0.8, joint5: 0.0, joint6: 0.0}
  shoulder_joint: joint2        # centre of the reach sphere (8b)
  hand_link: link06
  hand_point: [0.051, 0.0, 0.0]  # flange face, in hand_link [m]
  # l_h: the paper's 0.4 m. The Z1 stretches to about 0.75 m from shoulder to flange; 0.4 keeps
  # the hand in the arm's strong, dexterous region around the folded pose.
  reach: 0.4
# body_size defaults to the trunk's collision box in the URDF.
# The paper's Table I values replace the lumped URDF + arm mass and inertia (29.9 kg; about
# [[0.96, 0, -0.17], [0, 1.63, 0], [-0.17, 0, 1.11]] kg m^2 with the arm raised). They are close to
# the Laikago alone at this stance (25.4 kg, about diag(0.44, 1.03, 1.02)). Hips (relative to the
# lumped CoM, arm included) and the leg reach still come from the URDF.
overrides:
  mass: 25.2
  inertia: [0.4, 1.0, 1.0]
