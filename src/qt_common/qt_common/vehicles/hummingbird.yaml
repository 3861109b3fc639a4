# AscTec Hummingbird as parametrized in RotorS (ethz-asl/rotors_simulator, hummingbird.xacro).
# RotorS models it in "+" configuration; this stack flies it in X with the same arm length.
name: hummingbird
mass: 0.716                 # [kg] 0.68 body + 4 x 0.009 rotors (RotorS)
inertia: [0.007, 0.007, 0.012]  # [kg m^2] RotorS body inertia
arm_length: 0.17            # [m] RotorS
thrust_coefficient: 8.54858e-6  # [N/(rad/s)^2] RotorS motor_constant
drag_torque_coefficient: 1.36777e-7  # [N m/(rad/s)^2] RotorS moment_constant 0.016 m x k_T
max_rotor_speed: 838.0      # [rad/s] RotorS max_rot_velocity
min_rotor_speed: 0.0        # [rad/s]
motor_time_constant_up: 0.0125  # [s] RotorS time_constant_up
motor_time_constant_down: 0.025 # [s] RotorS time_constant_down
linear_drag: [0.05, 0.05, 0.08] # [N/(m/s)] not in RotorS (it models rotor drag instead); assumed
quadratic_drag: 0.0         # [N/(m/s)^2] airframe drag 1/2 rho C_D A, isotropic;
                            # 0.0: not in RotorS
rotational_drag: [0.0, 0.0, 2.75e-3]  # [N m s/rad] yaw-rate damping: the value M. W. Mueller and
                            # R. D'Andrea identified for their 0.5 kg quadrocopter ("Stability and
                            # control of a quadrocopter despite the complete loss of one, two, or
                            # three propellers", ICRA 2014); not measured on this vehicle. Roll and
                            # pitch damping are neglected (small next to the attitude loops).
