# Aliengo (Unitree) with a Unitree Z1 arm on its back. Paths are relative to the data directory.
name: aliengo
urdf: robots/aliengo.urdf
# Nominal joint angles [rad], the same on all four legs (hip mirrored on the right legs).
# calf = -2 thigh puts each foot under its thigh joint; thigh 0.67 gives a lumped CoM height of
# about 0.42 m over the foot centres.
stance: {hip: 0.0, thigh: 0.67, calf: -1.34}
# l_f = margin * (thigh + calf length) = 0.9 * 0.5 m.
leg_reach_margin: 0.9
arm:
  urdf: robots/z1_arm.urdf
  # Arm root frame (link00) on top of the trunk's collision box, trunk frame [m].
  mount_xyz: [0.12, 0.0, 0.056]
  # Folded forward (see laikago.yaml): lumped at this pose, flange = default hand position.
  joints: {joint1: 0.0, joint2: 1.1, joint3: -0.3, joint4: -0.8, joint5: 0.0, joint6: 0.0}
  shoulder_joint: joint2
  hand_link: link06
  hand_point: [0.051, 0.0, 0.0]
  reach: 0.4  # the paper's l_h (see laikago.yaml)
# Mass and inertia are the lumped URDF + arm values; body_size is the trunk's collision box.
