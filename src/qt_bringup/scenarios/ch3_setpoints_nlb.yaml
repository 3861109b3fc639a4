# Section 3.1.5 of the thesis with NLB, nonlinear backstepping (3.7)-(3.12), corrected (ERRATA).
# The vehicle hovers at x(0) = -2 m, z(0) = 1 m and moves along x through the set-points
# x_r1 = 2, x_r2 = 4, x_r3 = 5 m while z_d stays 1 m (the thesis flies a PVTOL in the x-z plane:
# y_d = 0, psi_d = 0). The thesis gives no timing; each set-point is held 8 s, as in
# tests/test_laws_euler.py. Gains: the law's preset in qt_control/config/controller.yaml
# (Table 3.1, adapted there). No sensor models: these are the thesis's numerical results, and
# the z-axis indices of Table 3.2 compare millimetre errors that motion-capture noise would
# swamp. Compare the four laws with ./qt report RUN_LB RUN_NLB RUN_NS RUN_HSC.
description: NLB from x = -2 to the set-points x = 2, 4, 5 m at z = 1 m (section 3.1.5)
duration: 24.0            # [s] simulated: three set-points of 8 s
seed: 1
vehicle: ardrone2
initial_state:
  position: [-2.0, 0.0, 1.0]  # [m] z > 0: starts hovering, rotors spun up
  yaw: 0.0                    # [rad]
setpoints:                    # t [s], x, y, z [m], yaw [rad]
  - [0.0, 2.0, 0.0, 1.0, 0.0]     # x_r1
  - [8.0, 4.0, 0.0, 1.0, 0.0]     # x_r2
  - [16.0, 5.0, 0.0, 1.0, 0.0]    # x_r3
events: []
nodes:
  plant: {}
  reference: {}
  controller: {law: nonlinear_backstepping}
  allocator: {mode: clip}
success:
  no_crash: true
  reach: {position: [5.0, 0.0, 1.0], by: 23.0, tolerance: 0.4,
          source: "section 3.1.5, Figs. 3.1-3.6: every law converges to each set-point (ours: 0.4 m, 7 s after the last 1 m step; measured LB 0.35, NS 0.33, NLB and HSC 0.01 m)"}
