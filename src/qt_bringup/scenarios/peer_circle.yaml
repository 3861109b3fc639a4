# The peer comparison's task (`./qt bench peer_circle`, docs/SCENARIOS.md "Peer comparison"): the
# circle RotorPy's examples fly, 1 m radius at 0.2 Hz (1.257 m/s), constant heading, on RotorPy's
# Hummingbird (rotorpy_hummingbird.yaml), true state fed back (no sensor model), starting at rest
# on the circle's first point with the rotors at hover speed. Errors from 5 s to 20 s. Not a
# thesis experiment: the threshold is ours, RotorPy's SE3 on the same task (2.2 cm) with room.
description: peer task, RotorPy's 1 m circle at 0.2 Hz on its Hummingbird (not in the thesis)
duration: 20.0            # [s] simulated
seed: 1
vehicle: rotorpy_hummingbird
initial_state:
  position: [1.0, 0.0, 1.0]   # [m] the circle's first point; z > 0: hovering
  yaw: 0.0
setpoints:
  - [0.0, 1.0, 0.0, 1.0, 0.0]
path:                         # omega = 2 pi 0.2 rad/s, heading held at 0
  {kind: circle, center: [0.0, 0.0, 1.0], radius: 1.0, omega: 1.2566370614359172, yaw: 0.0, start: 0.0}
events: []
nodes:
  plant: {}
  reference: {}
  controller: {law: se3}
  allocator: {mode: clip}
success:
  no_crash: true
  rmse: {after: 5.0, below: 0.03,
         source: "ours: RotorPy 3.0.0's SE3 on the same task, 2.2 cm (docs/SCENARIOS.md, Peer comparison)"}
