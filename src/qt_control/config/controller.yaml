# Defaults of the controller node (qt_control).
#
# linear_feedback: the law (5.3) u_n = u_0 - K_L (x - x_ref). The thesis's Table 5.1 gains
# (phi/theta 0.8, 0.1; psi 0.6, 0.2; x, y 0.17, 0.13; z 0.3, 0.1) act on Fl-AIR's normalized
# inputs and are not usable in SI units. These are SI gains for our plant with the same
# structure (a proportional and a derivative gain per axis), chosen as second-order loops:
# attitude omega_n = 8 rad/s (zeta 0.75), yaw 3 rad/s (zeta 1), altitude 2 rad/s (zeta 0.8),
# horizontal 1.5 rad/s (zeta 0.8), so that each outer loop is at least 4x slower than its inner
# loop and the motors' 30-40 ms lag. tests/test_linear_feedback.py checks that the closed loop
# of the hover linearization is stable with them for every vehicle.
/**:
  ros__parameters:
    vehicle: ardrone2
    law: linear_feedback       # may be changed in flight (not to or from ibvs): the new law
                               # starts from the state at the next step (a scheduled change:
                               # at the step stamped t)
    control_rate: 500.0        # [Hz]
    lockstep: true             # wait for the reference stamped t_k
    reference_period_steps: 1  # [steps] the reference comes every this many steps
    input_timeout: 10.0        # [s] wall time to wait for a missing input (lockstep)
    use_supervisor: false      # obey supervisor/state (an observer in the graph; ch5_* scenarios)
    emergency_law: thrust_direction  # law in the supervisor's yaw-rate mode (spinning vehicle):
                               # thrust_direction (qt_control/thrust_direction.py) or nominal
    linear_feedback:
      xy: [2.25, 2.4]          # [1/s^2, 1/s] horizontal position
      z: [4.0, 3.2]            # [1/s^2, 1/s] altitude
      roll_pitch: [64.0, 12.0] # [1/s^2, 1/s] attitude
      yaw: [9.0, 6.0]          # [1/s^2, 1/s] heading
      feed_forward: false      # true: add the reference's acceleration and jerk through the
                               # same chain (beyond (5.3), which has none)
    #
    # The chapter 3-4 laws. Each section is the law's gains dataclass (the node parameters
    # <law>.<field>, see declare_gains in qt_control/nodes/controller.py); the values equal the
    # dataclass defaults (tests/test_law_presets.py checks it, so the two cannot drift), and the
    # module docstring of each law gives the derivation of every change. z and yaw of the
    # chapter 3 Euler laws (LB, NLB, NS): Table 3.1 gives none; they are the z and yaw gains of
    # linear_feedback above (qt_control.classical.ClassicalGains), so that the laws compare on
    # the same vertical and heading loops: z'' = -4 e_z - 3.2 e_z', psi'' = -9 e_psi - 6 e_psi'.
    #
    # LB, (3.24)-(3.38) with the four signs of (3.36)/(3.38) corrected (ERRATA); Table 3.1
    # simulation column k = (1, 1.2, 0.8, 0.1). Changed: k4 0.1 -> 1.0. The closed-loop poles of
    # each chain are -k_i: the table's -0.1 is a 10 s mode (19 s with our plant's linear drag),
    # which makes LB by far the slowest law, against the thesis's own Figure 3.1 / Table 3.3.
    linear_backstepping:
      x: [1.0, 1.2, 0.8, 1.0]    # [1/s] (k1, k2, k3, k4) of the (x, theta) chain, (3.36)
      y: [1.0, 1.2, 0.8, 1.0]    # [1/s] (y, phi) chain, (3.38); the thesis flies x-z only
      z: [4.0, 3.2]              # [1/s^2, 1/s] r1 of (3.1), not in Table 3.1
      yaw: [9.0, 6.0]            # [1/s^2, 1/s] yaw torque below (3.6), not in Table 3.1
    # NLB, (3.7)-(3.12) corrected (ERRATA); Table 3.1 "k_bar1..k_bar4" = 0.04, 0.035, 0.4, 0.1,
    # kept but read as the Lyapunov weights k1..k4 of (3.7): as the coefficients of (3.8) they
    # violate (3.9) and the loop is unstable (poles 0.23 +- 0.39i); as weights, (3.12) gives
    # k_bar = (11.23, 14.46, 10.80, 11.23) and the poles -1 +- 1.05i, -1 +- 2.03i.
    nonlinear_backstepping:
      x: [0.04, 0.035, 0.4, 0.1] # [1] (k1..k4) of (3.7) for the (x, theta) chain, (3.11)/(3.12)
      y: [0.04, 0.035, 0.4, 0.1] # [1] (y, phi) chain, (3.8)/(3.9)
      z: [4.0, 3.2]              # [1/s^2, 1/s] not in Table 3.1
      yaw: [9.0, 6.0]            # [1/s^2, 1/s] not in Table 3.1
    # NS, (3.14)-(3.23) corrected (ERRATA); Table 3.1 bounds (a, b, c, d) = (0.15, 0.22, 0.1,
    # 0.3) violate the ordering a >= 2b, c >= 2d the derivation needs. Kept: the outer bound
    # d = 0.3 (it sets the cruise, |e_v| <= g d = 2.9 m/s). Changed: each inner bound to the
    # smallest the ordering allows, c = 0.6, b = 1.2, a = 2.4 [rad/s^2] (|tau_y| <= J_y a =
    # 7.2e-3 N m, 1.4 % of the rotors' authority). Fitting the table's a = 0.15 instead would
    # cap the cruise at 0.18 m/s (22 s per 4 m set-point).
    nested_saturation:
      x: [2.4, 1.2, 0.6, 0.3]    # [rad/s^2] (e, f, g, h) of the (x, theta) chain, (3.23)
      y: [2.4, 1.2, 0.6, 0.3]    # [rad/s^2] (a, b, c, d) of the (y, phi) chain, (3.22)
      z: [4.0, 3.2]              # [1/s^2, 1/s] not in Table 3.1
      yaw: [9.0, 6.0]            # [1/s^2, 1/s] not in Table 3.1
    # HSC, (3.39)-(3.76) corrected (ERRATA); Table 3.1 simulation column, its ambiguous rows
    # read as sigma_1x = 0.5, sigma_1z = 0.1, sigma_2x = 0.5, sigma_2z = 0.35, k_1x = 5,
    # k_1z = 0.9, k_2x = 3, k_2z = 0.55. x: kept (y takes the x values). z changed: sigma
    # (0.1, 0.35) -> (1.0, 1.0) m/s^2 and k (0.9, 0.55) -> (2.0, 1.0): the table's give 0.45 m/s^2
    # of vertical authority and omega_n 0.3 rad/s, zeta 0.41 (30 s to settle after take-off);
    # now omega_n 1.4 rad/s, zeta 0.71. Added (not in Table 3.1): the design bounds
    # theta_bar_d = phi_bar_d = 10 deg, |xi_d''| <= 0.3 m/s^2, u1_max = 80 % of the rotors'
    # thrust (theta_d then stays within atan(1.3/7.51) = 9.8 deg), and the attitude gains of
    # (3.75) (roll/pitch poles -6, -10 rad/s; yaw -2, -4.5).
    hyperbolic:
      sigma1: [0.5, 0.5, 1.0]         # [m/s^2] sigma_bar_1 of (3.48), (x, y, z)
      sigma2: [0.5, 0.5, 1.0]         # [m/s^2] sigma_bar_2 of (3.48)
      k1: [5.0, 5.0, 2.0]             # [1/m] K1 of (3.48)
      k2: [3.0, 3.0, 1.0]             # [s/m] K2 of (3.48)
      attitude_k1: [60.0, 60.0, 9.0]  # [1/s^2] K1 of (3.75), (roll, pitch, yaw); added
      attitude_k2: [16.0, 16.0, 6.5]  # [1/s] K2 of (3.75); added
      max_pitch: 0.17453292519943295  # [rad] theta_bar_d = 10 deg; added
      max_roll: 0.17453292519943295   # [rad] phi_bar_d = 10 deg; added
      max_reference_acceleration: 0.3 # [m/s^2] clamp of xi_d'' per axis; added
      thrust_fraction: 0.8            # [1] u1_max / total rotor thrust; added
      angle_acceleration_feedforward: true  # J eta_d'' of ERRATA (3.75)
    # Quaternion backstepping, (3.80)-(3.98) corrected (ERRATA); Table 3.5 (AR.Drone 2.0 in
    # Fl-AIR). Kept: alpha1 = 0.1, alpha2 = 0.8 (omega_n 1.06 rad/s, zeta 0.94) and K1 ("L1") =
    # 30, 30, 10. Changed: K2 0.2 -> (0.022, 0.030, 0.040) N m s/rad: the table's value acts on
    # Fl-AIR's normalized torque; in SI units it is 90 1/s of damping on the roll inertia, 3x the
    # motors' 30 ms lag. Now roll/pitch poles about -12.5 +- 10j, yaw omega_n 10 rad/s. Added
    # (safety, inactive in the thesis's flights): tilt of mu <= 40 deg, U_z >= 2 m/s^2.
    quaternion_backstepping:
      alpha1: [0.1, 0.1, 0.1]         # [1] alpha_i1 of (3.80), Table 3.5
      alpha2: [0.8, 0.8, 0.8]         # [1] alpha_i2 of (3.80), Table 3.5
      k1: [30.0, 30.0, 10.0]          # [1/s] K1 of (3.92), Table 3.5 "L1"
      k2: [0.022, 0.03, 0.04]         # [N m s/rad] K2 of (3.97); Table 3.5: 0.2 (normalized)
      tuned_inertia: [2.2376e-3, 2.9852e-3, 4.8037e-3]  # [kg m^2] K2 and (3.97)'s 1/2 are
                                      # for this inertia (ardrone2); others scale by J / it
      max_tilt: 0.6981317007977318    # [rad] 40 deg, limit on the tilt of mu; added
      min_vertical_acceleration: 2.0  # [m/s^2] floor of U_z (ERRATA (2.56)-(2.59)); added
      rate_feed_forward: false        # true: track q_d's rate from the reference's jerk;
                                      # beyond the thesis (which regulates), added
    # Finite time with sliding modes, (3.101)-(3.122) corrected (ERRATA); Table 3.6 (t_bar =
    # 5 s). Kept: t_bar = 5 s, attitude kp (theta 50, phi 100, psi 100), alpha = 3, c = 0.0002.
    # Changed: attitude kd (2.5, 4, 4) -> (10, 14, 14) (the table's give zeta 0.18-0.2 with our
    # 30-40 ms motors); x, y kp/kd (0.8, 0.2) -> (4.0, 3.0) (the table's omega_n 0.9 rad/s,
    # zeta 0.11 leave the vehicle 0.65 m from the target at t_bar, oscillating; now 7 cm at
    # t_bar, 6 mm at t_bar + 1 s); z (1.7, 0.7) -> (4.0, 3.2) (zeta 0.27 -> 0.8). Not in the
    # thesis: t* = t_bar / 2; the generator's alpha = max(10 m/s^3, 2 sup|mu'''|) (the thesis:
    # "sufficiently large"; ERRATA's alpha > sup|mu'''| is not enough); tanh in place of sign
    # (widths 0.5), as the thesis did in flight; T_z >= 2 m/s^2; a 0.1 m target move restarts x_c.
    finite_time:
      convergence_time: 5.0           # [s] t_bar, Table 3.6
      trajectory_alpha: 10.0          # [m/s^3] floor of alpha in (3.103); added
      trajectory_alpha_factor: 2.0    # [1] alpha >= factor sup|mu'''| (> 1); added
      trajectory_smoothing: 0.5       # tanh width in (3.103), 0: sign; added
      position_kp: [4.0, 4.0, 4.0]    # [1/s^2] (x, y, z); Table 3.6: 0.8, 0.8, 1.7
      position_kd: [3.0, 3.0, 3.2]    # [1/s]; Table 3.6: 0.2, 0.2, 0.7
      attitude_kp: [100.0, 50.0, 100.0]  # [1/s^2] (phi, theta, psi), Table 3.6
      attitude_kd: [14.0, 10.0, 14.0] # [1/s]; Table 3.6: 4, 2.5, 4
      attitude_alpha: [3.0, 3.0, 3.0] # [rad/s^2] alpha of (3.120)-(3.122), Table 3.6
      sign_smoothing: 0.5             # [rad/s] tanh width in (3.120), 0: sign; added
      chi_amplitude: 0.0002           # [rad] c of (3.116), Table 3.6
      chi_time: 2.5                   # [s] t* of (3.115) = t_bar / 2; not in the thesis
      internal_trajectory: true       # generate x_c toward the reference (the target)
      retarget_distance: 0.1          # [m] target move that restarts x_c; added
      min_vertical_acceleration: 2.0  # [m/s^2] floor of T_z; added
    # IBVS, (4.29) with the ERRATA fix; Table 4.2 alpha1 = 0.8, alpha2 = 0.1, swapped to the
    # Table 3.5 values of the law (3.80) that (4.29) is built on, for a 30 deg tilt and a lost
    # target expected from the printed ones that the graph does not show (qt_control/ibvs.py,
    # --preset thesis in docs/SCENARIOS.md). The attitude gains (a nested dataclass, no
    # parameters) are the quaternion_backstepping defaults. Added: attitude_compensation (the
    # level form of the ERRATA fix is unstable on our plant, see qt_control/ibvs.py),
    # track_timeout.
    ibvs:
      alpha1: [0.1, 0.1, 0.1]         # [1] Table 4.2's alpha2 (Table 3.5's alpha1)
      alpha2: [0.8, 0.8, 0.8]         # [1] Table 4.2's alpha1 (Table 3.5's alpha2)
      track_timeout: 0.5              # [s] an older track counts as not detected; added
      attitude_compensation: true     # de-rotate the pixel ray with the full R(q); added
    # se3: the geometric SE(3) law of Lee, Leok and McClamroch (CDC 2010), the baseline of
    # RotorPy, MRS and PX4; not a law of the thesis (qt_control/geometric.py). Gains are
    # closed-loop natural frequencies and damping ratios, turned into gains with the vehicle's
    # mass and inertia, so the preset flies any vehicle file with the same poles.
    se3:
      position_frequency: [2.5, 2.5, 3.0]  # [rad/s] x, y, z
      position_damping: [0.8, 0.8, 1.0]    # [1]
      attitude_frequency: [8.0, 8.0, 4.0]  # [rad/s] roll, pitch, yaw
      attitude_damping: [0.8, 0.8, 0.8]    # [1]
      max_tilt: 0.6981317007977318         # [rad] 40 deg, safety limit (added)
      min_vertical_acceleration: 2.0       # [m/s^2] safety floor of F_z / m (added)
