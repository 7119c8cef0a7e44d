# A1 (Unitree) with a Unitree Z1 arm on its back. Paths are relative to the data directory.
name: a1
urdf: robots/a1.urdf
# Nominal joint angles [rad], the same on all four legs (hip mirrored on the right legs).
# calf = -2 thigh puts each foot under its thigh joint; thigh 0.9 gives a lumped CoM height of
# about 0.30 m over the foot centres.
stance: {hip: 0.0, thigh: 0.9, calf: -1.8}
# l_f = margin * (thigh + calf length) = 0.9 * 0.4 m.
leg_reach_margin: 0.9
arm:
  urdf: robots/z1_arm.urdf
  # Arm root frame (link00) on top of the trunk's collision box, trunk frame [m].
  mount_xyz: [0.05, 0.0, 0.057]
  # Folded forward (see laikago.yaml): lumped at this pose, flange = default hand position.
  joints: {joint1: 0.0, joint2: 1.1, joint3: -0.3, joint4: -0.8, joint5: 0.0, joint6: 0.0}
  shoulder_joint: joint2
  hand_link: link06
  hand_point: [0.051, 0.0, 0.0]
  reach: 0.4  # the paper's l_h (see laikago.yaml)
# Mass and inertia are the lumped URDF + arm values; body_size is the trunk's collision box.
