# AscTec Hummingbird as RotorPy 3.0.0 parametrizes it (rotorpy/vehicles/hummingbird_params.py),
# for the peer comparison (`./qt bench peer_circle`, docs/SCENARIOS.md "Peer comparison"). Not
# the RotorS Hummingbird of hummingbird.yaml (0.716 kg). Both X frames number the rotors alike
# (front-left first, directions +1, -1, +1, -1).
name: rotorpy_hummingbird
mass: 0.500                 # [kg] RotorPy mass
inertia: [3.65e-3, 3.68e-3, 7.03e-3]  # [kg m^2] RotorPy Ixx, Iyy, Izz (no products)
arm_length: 0.17            # [m] RotorPy d
thrust_coefficient: 5.57e-6 # [N/(rad/s)^2] RotorPy k_eta
drag_torque_coefficient: 1.36e-7  # [N m/(rad/s)^2] RotorPy k_m
max_rotor_speed: 1500.0     # [rad/s] RotorPy rotor_speed_max
min_rotor_speed: 0.0        # [rad/s] RotorPy rotor_speed_min
motor_time_constant_up: 0.005   # [s] RotorPy tau_m (one lag both ways)
motor_time_constant_down: 0.005 # [s]
linear_drag: [0.0, 0.0, 0.0]    # [N/(m/s)] RotorPy's rotor drag k_d, k_z are switched off on
                            # its side of the comparison (this plant has no rotor drag model)
quadratic_drag: 0.005       # [N/(m/s)^2] RotorPy's parasitic drag c_Dx = c_Dy (c_Dz, 1e-2 there,
                            # is set to the same on its side: this drag is isotropic)
rotational_drag: [0.0, 0.0, 0.0]  # [N m s/rad] none in RotorPy
