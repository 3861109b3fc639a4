# The geofence of thesis (4.40) (section 4.3, DrEAM: the virtual drone bounded in a box): the
# reference clamps a set-point outside the box to its edge, and the supervisor lands the
# vehicle when a push carries it out of the box by more than the margin (without a fault:
# yaw is kept). The box and the push are ours; the thesis flew a room-sized box.
description: hover in a (4.40) geofence; a set-point outside is clamped, a push out of it lands the vehicle
duration: 9.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 1.0, 0.0]
  - [3.0, 3.0, 0.0, 1.0, 0.0]   # 1.5 m beyond the box: flown at its edge, x = 1.5
geofence: {box: [-1.0, -1.0, 0.0, 1.5, 1.0, 2.5], margin: 0.3}
events:
  - {t: 5.0, kind: push, vector: [0.8, 0.0, 0.0]}   # [N s] out through the fence at x = 1.5
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  modes: {sequence: [LANDING, LANDED], source: "(4.40): outside the box by more than the margin, land (ours)"}
  touchdown: {max_speed: 1.0, max_tilt: 30.0, source: "ours"}
