# Section 5.4.2 of the thesis, scenario 2: track the helix x = t, y = a sin t, z = a cos t from
# xi_r(0) = (-1, 1, 2) m while rotor M1 loses 40 % of its effectiveness at 28 s and M2 20 % at
# 44 s; linear state feedback (5.3) + UDE compensation + rotor-fault supervisor, allocated with
# the bounded QP (5.16)-(5.22). Compare with --set allocator.mode=clip (or inverse).
# Helix: the thesis gives the form only. omega = 1 rad/s as printed (sin t); a = 0.5 m (not
# given); along x 0.1 m/s instead of the printed 1 m/s (x = t would cross 27 m of the room
# between the two faults). Take-off from rest below the start point, hold there, helix from 8 s.
# Control at 250 Hz (the thesis's flights run at lower rates than our 500 Hz default) to keep
# the run short; the laws stay well behaved at that rate.
description: helix from (-1, 1, 2) m, LoE 40% on M1 at 28 s and 20% on M2 at 44 s (5.4.2)
duration: 55.0
seed: 1
vehicle: ardrone2
control_rate: 250.0
initial_state:
  position: [-1.0, 1.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, -1.0, 1.0, 2.0, 0.0]
path:
  {kind: helix, origin: [-1.0, 1.0, 2.0], radius: 0.5, omega: 1.0, speed: 0.1, yaw: 0.0,
   start: 8.0}
sensors:
  mocap: {}
  imu: {}
events:
  - {t: 28.0, kind: rotor_loss, rotor: 1, value: 0.4}
  - {t: 44.0, kind: rotor_loss, rotor: 2, value: 0.2}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: thesis_qp, use_observer: true}
success:
  no_crash: true
  max_position_error: {after: 28.0, below: 0.35,
                       source: "section 5.4.2, Figs. 5.47-5.49: u_R* tracks through both faults (ours: 0.35 m)"}
