# Section 5.4.1 of the thesis, scenario 1: hover at (0, 0, 1) m while a leaf blower (Bosch AVS 1,
# 60 km/h, 1.5 m from the vehicle) blows along +y, intermittently; linear state feedback (5.3)
# plus the UDE compensation, u_R = u_n + u_zeta, allocated under the motor bounds.
# Compare the allocation modes with --set allocator.mode=thesis_qp | wrench_qp | clip.
# Blower timing: the thesis gives none; 4 s bursts every 10 s as qt_sim.wind.leaf_blower()
# (the motor-saturation intervals of its Fig. 5.46), from 6 s, after the take-off has settled:
# bursts over 6-10 s and 16-20 s. Control at 250 Hz (the thesis's flights run at lower rates
# than our 500 Hz default) to keep the three-mode comparison short.
description: hover at 1 m, intermittent 60 km/h leaf blower at 1.5 m, bounded allocation (5.4.1)
duration: 20.0
seed: 1
vehicle: ardrone2
control_rate: 250.0
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 1.0, 0.0]
sensors:
  mocap: {}
  imu: {}
wind:
  - {kind: blower, source: [0.0, -1.5, 1.0], direction: [0.0, 1.0, 0.0],
     speed_at_vehicle: 16.7, at_distance: 1.5, on_time: 4.0, off_time: 6.0, start: 6.0}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: thesis_qp, use_observer: true}
success:
  no_crash: true
