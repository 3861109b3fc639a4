# Section 3.2.1 of the thesis: the quaternion backstepping law (3.80)-(3.97), corrected (ERRATA),
# tracks the circle xi_d = (a cos t, a sin t, 1.2 m) with a = 1 m, omega = 1 rad/s and psi_d
# along the path (the vehicle's front points along the trajectory), q_d = q_t (x) q_z (2.60).
# The thesis starts hovering at (0, 0, 1.2), 1 m from the circle's first point; here the
# vehicle starts hovering on that point, heading along the path, so that the run shows the
# tracking and not a 1 m jump (from the centre the 40 deg tilt limit of U costs 0.67 m of
# altitude). 11 s are 1.75 laps and 1.75 full yaw turns: more than one turn, and 4.7 s of
# tracking after the first lap. Gains: Table 3.5, adapted in qt_control/config/controller.yaml.
description: quaternion backstepping on a 1 m circle at 1.2 m, heading along it (section 3.2.1)
duration: 11.0            # [s] simulated
seed: 1
vehicle: ardrone2
initial_state:
  position: [1.0, 0.0, 1.2]   # [m] the circle's first point (a, 0, 1.2); z > 0: hovering
  yaw: 1.5707963267948966     # [rad] pi/2, the tangent there
setpoints:                    # t [s], x, y, z [m], yaw [rad]; the path takes over at once
  - [0.0, 1.0, 0.0, 1.2, 1.5707963267948966]
path:                         # a = 1 m, omega = 1 rad/s, psi_d = t + pi/2 (unwrapped)
  {kind: circle, center: [0.0, 0.0, 1.2], radius: 1.0, omega: 1.0, yaw: tangent, start: 0.0}
events: []
nodes:
  plant: {}
  reference: {}
  controller: {law: quaternion_backstepping}
  allocator: {mode: clip}
success:
  no_crash: true
  rmse: {after: 6.3, below: 0.15,
         source: "section 3.2.1, Figs. 3.14-3.15: x and y well tracked, a small error in z (ours: 0.15 m after the first lap)"}
