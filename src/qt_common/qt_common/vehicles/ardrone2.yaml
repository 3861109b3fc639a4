# Parrot AR.Drone 2.0 (indoor hull), the vehicle of the thesis. X configuration, motors numbered
# as in conventions.py. Each value gives its unit and where it comes from.
name: ardrone2
mass: 0.420                 # [kg] thesis Table 4.2 (Table 3.6 gives 0.432 kg)
inertia: [2.2376e-3, 2.9852e-3, 4.8037e-3]  # [kg m^2] Ixx, Iyy, Izz: Q. Li, "Grey-box system
                            # identification of a quadrotor UAV", MSc thesis, TU Delft 2014
arm_length: 0.1785          # [m] centre of mass to rotor axis, same source
thrust_coefficient: 8.4e-6  # [N/(rad/s)^2] k_T: chosen with max_rotor_speed so that the thrust-to-
                            # weight ratio is about 2, as the thesis's fault thresholds assume
                            # (one rotor at LoE 50% is the limit of four-axis hover)
drag_torque_coefficient: 1.4e-7  # [N m/(rad/s)^2] k_Q: c_tf = k_Q/k_T = 0.0167 m, a typical value
                            # for small propellers (not measured on the AR.Drone)
max_rotor_speed: 495.0      # [rad/s] propeller speed at full command (about 4 700 rpm)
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
