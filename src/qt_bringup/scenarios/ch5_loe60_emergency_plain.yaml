# The failure side of ch5_loe60_emergency (section 5.3.1, Figs. 5.20-5.21): the same 60 % LoE
# on M1 at 4.5 s with the plain linear state feedback (5.3): the observer's compensation is off
# and its supervisor stays in S_M (supervise: false), so the controller and the allocator fly
# the plain law. The thesis: "the vehicle crashes". This file expects the crash: it states the
# criterion ch5_loe60_emergency meets (no crash) and expects it to fail.
description: "ch5_loe60_emergency with the plain linear feedback, the thesis's crash (section 5.3)"
duration: 12.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 2.0]   # airborne start, rotors spinning at hover
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 2.0, 0.0]
sensors:
  mocap: {}
  imu: {}
events:
  - {t: 4.5, kind: rotor_loss, rotor: 1, value: 0.6}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: false, tilt_input: reference, supervise: false}
  allocator: {mode: wrench_qp, use_observer: true}
success:
  no_crash: {expect: fail, source: "section 5.3.1, Fig. 5.20: with u_n the vehicle crashes"}
