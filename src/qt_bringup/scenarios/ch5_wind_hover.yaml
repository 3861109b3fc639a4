# Section 5.2.1 of the thesis: hover at z_d = 1 m while fans blow on the vehicle; the UDE
# observer compensates. Run it again with --set observer.enabled=false to compare.
description: hover at 1 m in wind gusts with the UDE observer (section 5.2.1)
duration: 20.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 1.0, 0.0]
sensors:
  mocap: {}
  imu: {}
wind:
  - {kind: constant, velocity: [0.0, 0.0, 0.0]}
  - {kind: blower, source: [-1.0, 0.0, 1.0], direction: [1.0, 0.0, 0.0],
     speed_at_vehicle: 6.0, at_distance: 1.0, on_time: 3.0, off_time: 2.0, start: 5.0}
  - {kind: turbulence, intensity: [0.6, 0.6, 0.2], length_scale: 3.0}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback}
  observer: {enabled: true, tilt_input: reference, supervise: false}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  rmse: {after: 5.0, below: 0.2,
         source: "section 5.2.1, Figs. 5.2-5.5: it remains in a small neighbourhood of the set-point (ours: 0.2 m)"}
