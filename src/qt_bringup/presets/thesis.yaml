# Preset `thesis`: the gains of the thesis's tables as printed, where this stack's defaults
# changed them (the defaults and why each changed: src/qt_control/config/controller.yaml and
# the law modules; what each of these flies: docs/SCENARIOS.md, "The thesis's tables as
# printed"). Every other parameter keeps its default; a scenario's own values and --set win.
#
#   ./qt run ch3_setpoints_lb --preset thesis          # or `preset: thesis` in a scenario
#   ros2 run qt_control controller --ros-args --params-file <share>/qt_bringup/presets/thesis.yaml
#
# A ROS parameter file: each section names the node it is for (under any namespace).
# NLB keeps Table 3.1's values in the defaults (read as the weights of (3.7), ERRATA), and the
# UDE takes Table 5.1's T as printed: neither appears here.
/**/controller:
  ros__parameters:
    # Table 5.1 (linear feedback (5.3)), on Fl-AIR's normalized inputs: the numbers as printed
    linear_feedback:
      xy: [0.17, 0.13]
      z: [0.3, 0.1]
      roll_pitch: [0.8, 0.1]
      yaw: [0.6, 0.2]
    # Table 3.1, LB simulation column: k4 = 0.1
    linear_backstepping:
      x: [1.0, 1.2, 0.8, 0.1]
      y: [1.0, 1.2, 0.8, 0.1]
    # Table 3.1, NS bounds (a, b, c, d) = (0.15, 0.22, 0.1, 0.3) on both chains; they violate
    # the ordering a >= 2b >= 4c >= 8d of (3.15)-(3.19), and the law refuses them
    nested_saturation:
      x: [0.15, 0.22, 0.1, 0.3]
      y: [0.15, 0.22, 0.1, 0.3]
    # Table 3.1, HSC simulation column: z sigma_1z = 0.1, sigma_2z = 0.35, k_1z = 0.9, k_2z = 0.55
    hyperbolic:
      sigma1: [0.5, 0.5, 0.1]
      sigma2: [0.5, 0.5, 0.35]
      k1: [5.0, 5.0, 0.9]
      k2: [3.0, 3.0, 0.55]
    # Table 3.5: K2 = 0.2 (on Fl-AIR's normalized torque), read here in N m s/rad
    quaternion_backstepping:
      k2: [0.2, 0.2, 0.2]
    # Table 3.6: x, y, z kp (0.8, 0.8, 1.7), kd (0.2, 0.2, 0.7); attitude kd (phi, theta, psi)
    # (4, 2.5, 4)
    finite_time:
      position_kp: [0.8, 0.8, 1.7]
      position_kd: [0.2, 0.2, 0.7]
      attitude_kd: [4.0, 2.5, 4.0]
    # Table 4.2: alpha1 = 0.8, alpha2 = 0.1 (the defaults swap them, ERRATA)
    ibvs:
      alpha1: [0.8, 0.8, 0.8]
      alpha2: [0.1, 0.1, 0.1]
/**/replanner:
  ros__parameters:
    preset: table_4_1      # Table 4.1's weights, Q = 0.1, R = 0.0002 (the default raises R)
