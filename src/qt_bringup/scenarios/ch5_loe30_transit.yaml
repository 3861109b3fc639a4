# Section 5.3.1 of the thesis ("Rotor fault in a non hover position", Figures 5.16-5.19): from
# (-2, 0, 0) to (3, 0, 2) while rotor M1 loses 30 % of its effectiveness at t = 6.5 s, with the
# UDE observer and the rotor-fault observer (5.13)-(5.15). 30 % stays below epsilon_m, so the
# supervisor stays in the safe mode S_M. The thesis does not say how its reference moved; here
# the MPC replanner of section 4.1 plans it, a straight line from the start to the goal (a
# 5 m set-point step would tilt the vehicle by 70 deg).
# --set observer.enabled=false gives the plain linear state feedback u_n.
description: fly from (-2, 0, 0) to (3, 0, 2), 30% LoE on M1 at 6.5 s, UDE observer (section 5.3.1)
duration: 14.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [-2.0, 0.0, 0.0]
  yaw: 0.0
setpoints:                    # required by the loader; unused (the replanner makes the reference)
  - [0.0, 3.0, 0.0, 2.0, 0.0]
sensors:
  mocap: {}
  imu: {}
events:
  - {t: 6.5, kind: rotor_loss, rotor: 1, value: 0.3}
nodes:
  plant: {}
  replanner: {initial_goal: [3.0, 0.0, 2.0]}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  reach: {position: [3.0, 0.0, 2.0], by: 12.0, tolerance: 0.1,
          source: "section 5.3.1, Figs. 5.16-5.19: recovered and converges to the goal (ours: 0.1 m from 12 s)"}
  fault_named: {rotor: 1, by: 0.5, loe: 0.3, loe_tolerance: 0.1, source: "Fig. 5.18 (ours: 0.5 s, 0.1)"}
