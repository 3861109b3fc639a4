# Parrot AR.Drone 2.0 (indoor hull) with the thrust margin the thesis's chapter-5 results point
# to: hover at h = 0.60 of each rotor's full thrust. It differs from ardrone2 (whose T/W is 2)
# only in the top rotor speed. Not the default yet: docs/ERRATA.md ("Vehicle") tables which of the
# thesis's outcomes hold on it and which of its own figures contradict h = 0.60.
name: ardrone2_h60
mass: 0.420                 # [kg] thesis Table 4.2 (Table 3.6 gives 0.432 kg)
inertia: [2.2376e-3, 2.9852e-3, 4.8037e-3]  # [kg m^2] Ixx, Iyy, Izz: Q. Li, "Grey-box system
                            # identification of a quadrotor UAV", MSc thesis, TU Delft 2014
arm_length: 0.1785          # [m] centre of mass to rotor axis, same source
thrust_coefficient: 8.4e-6  # [N/(rad/s)^2] k_T (not measured; with max_rotor_speed it sets the
                            # thrust margin, below)
drag_torque_coefficient: 1.4e-7  # [N m/(rad/s)^2] k_Q: c_tf = k_Q/k_T = 0.0167 m, a typical value
                            # for small propellers (not measured on the AR.Drone)
max_rotor_speed: 452.0      # [rad/s] propeller speed at full command (about 4 320 rpm), chosen
                            # so that the vehicle hovers at h = 0.60 of each rotor's maximum thrust
                            # (k_T w_max^2 = 1.716 N, thrust-to-weight 1.67, hover command 0.600 in
                            # thrust, sqrt(0.6) = 0.77 in speed). The thesis's evidence (docs/
                            # ERRATA.md, "Vehicle"): at hover its section 5.4 example allocates
                            # u_R = (0.80, 0.05, 0.05, 0.05) to motor commands 0.75-0.95; at 50-60%
                            # LoE on M1 the other motors saturate (Figs. 5.22, 5.33, 5.36); beyond
                            # 70% no motor has capacity left; clip crashes the helix after 40% LoE
                            # (section 5.4.2). With one rotor at LoE, four-axis hover needs
                            # LoE <= 1 - h = 0.40, hover spinning (yaw given up) LoE <= 2 (1 - h)
                            # = 0.80.
min_rotor_speed: 0.0        # [rad/s]
motor_time_constant_up: 0.03    # [s] first-order lag of rotor speed, spinning up (assumed)
motor_time_constant_down: 0.04  # [s] spinning down (assumed; drag-braked, so slower)
linear_drag: [0.10, 0.10, 0.15] # [N/(m/s)] body-frame linear aerodynamic drag (assumed)
quadratic_drag: 0.0         # [N/(m/s)^2] airframe drag 1/2 rho C_D A, isotropic;
                            # 0.0: not identified for this vehicle. A bluff-body estimate
                            # (C_D A = 0.01-0.02 m^2 for the hull, k = 0.006-0.012) makes the 60 km/h jet of
                            # ch5_gust_qp stronger than the vehicle (docs/SCENARIOS.md)
rotational_drag: [0.0, 0.0, 2.75e-3]  # [N m s/rad] yaw-rate damping: the value M. W. Mueller and
                            # R. D'Andrea identified for their 0.5 kg quadrocopter ("Stability and
                            # control of a quadrocopter despite the complete loss of one, two, or
                            # three propellers", ICRA 2014); not measured on this vehicle. Roll and
                            # pitch damping are neglected (small next to the attitude loops).
