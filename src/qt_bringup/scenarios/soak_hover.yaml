# A long flight for the soak test (tests/test_soak.py, opt-in): 30 min of hover at 1 m in
# turbulence and an intermittent blower, with two rotor faults below epsilon_m, the UDE
# observer and the fault observer in the loop, recorded. It checks that nothing grows or
# breaks over time (node memory, lockstep, the bag), not a thesis outcome.
description: 30 min hover in wind with two rotor faults and the UDE observer (soak)
duration: 1800.0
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
  - {kind: blower, source: [-1.0, 0.0, 1.0], direction: [1.0, 0.0, 0.0],
     speed_at_vehicle: 6.0, at_distance: 1.0, on_time: 3.0, off_time: 7.0, start: 10.0}
  - {kind: turbulence, intensity: [0.6, 0.6, 0.2], length_scale: 3.0}
events:
  - {t: 600.0, kind: rotor_loss, rotor: 1, value: 0.2}
  - {t: 1200.0, kind: rotor_loss, rotor: 3, value: 0.3, ramp_duration: 5.0}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
