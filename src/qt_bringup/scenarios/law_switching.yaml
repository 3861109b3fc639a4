# Mid-air law switching (ours, not the thesis's): a 1 m circle at 0.5 m/s (omega 0.5 rad/s,
# constant heading), flown by linear feedback (5.3), then from 6 s by quaternion backstepping
# (section 3.2), then from 12 s by nested saturation (section 3.1.2). The changes are
# set_parameter events: the controller switches at the step stamped t, the new law started
# from the vehicle's state and the last desired attitude. The vehicle starts hovering on the
# circle's first point; each law flies 6 s, so its last 2 s give its steady error on the
# circle and its first 2 s the switch's transient.
description: linear feedback -> quaternion backstepping -> nested saturation on a circle, switched in flight
duration: 18.0            # [s] simulated
seed: 1
vehicle: ardrone2
initial_state:
  position: [1.0, 0.0, 1.2]   # [m] the circle's first point; z > 0: hovering
  yaw: 0.0
setpoints:                    # t [s], x, y, z [m], yaw [rad]; the path takes over at once
  - [0.0, 1.0, 0.0, 1.2, 0.0]
path:
  {kind: circle, center: [0.0, 0.0, 1.2], radius: 1.0, omega: 0.5, yaw: 0.0, start: 0.0}
events:
  - {t: 6.0, kind: set_parameter, node: controller, name: law, value: quaternion_backstepping}
  - {t: 12.0, kind: set_parameter, node: controller, name: law, value: nested_saturation}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback}
  allocator: {mode: clip}
success:
  no_crash: true
  law_switches: {count: 2, window: 2.0, margin: 0.05,
                 source: "ours: issue 20 item 3 (within 5 cm of the larger steady error of the two laws)"}
