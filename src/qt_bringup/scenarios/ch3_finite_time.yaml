# Section 3.3.3 of the thesis, numerical results: the vehicle hovers at (-3, -3, 1) m and must
# reach a static flying target at (1, 1, 1) m in the finite time t_bar = 5 s, with the finite
# time sliding-mode law (3.101)-(3.122), corrected (ERRATA). The law takes the target as its
# reference position and generates x_c(t), y_c(t) itself ((3.103)/(3.106), restarted if the
# target moves by more than 0.1 m); z_c = z_T = 1 m. The plant publishes the target on
# target/odom. 7 s: t_bar + 2 s, to see that the vehicle is there by t_bar + 1 s and stays.
# Gains: Table 3.6, adapted in qt_control/config/controller.yaml (t_bar is
# finite_time.convergence_time).
description: finite-time law from (-3, -3, 1) to a flying target at (1, 1, 1) in 5 s (section 3.3.3)
duration: 7.0             # [s] simulated
seed: 1
vehicle: ardrone2
initial_state:
  position: [-3.0, -3.0, 1.0] # [m] z > 0: hovering (rotors spun up)
  yaw: 0.0                    # [rad]
setpoints:                    # t [s], x, y, z [m], yaw [rad]: the target's position
  - [0.0, 1.0, 1.0, 1.0, 0.0]
target:
  kind: flying
  position: [1.0, 1.0, 1.0]   # [m] static (assumption 2 of section 3.3.3)
events: []
nodes:
  plant: {}
  reference: {}
  controller: {law: finite_time}
  allocator: {mode: clip}
success:
  no_crash: true
  max_position_error: {after: 6.0, below: 0.2,
                       source: "section 3.3.3, Figs. 3.20-3.23: the target reached at t_bar = 5 s (ours: 0.2 m from t_bar + 1 s)"}
