# Section 5.3 of the thesis, experimental scenario 3 ("searching for a safe zone for landing",
# Figures 5.30-5.32): hover at (0, 0, 2), rotor M1 loses 50 % of its effectiveness at 4.5 s.
# The supervisor enters the emergency mode (yaw rate psi_dot_d = 10 rad/s), recovers the
# altitude, flies to the safe zone (2, 0, 2) and lands there.
# The plain linear state feedback: --set observer.enabled=false --set observer.supervise=false
description: hover at 2 m, 50% LoE on M1 at 4.5 s, fly to the safe zone (2, 0, 2) and land (section 5.3)
duration: 15.0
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
  - {t: 4.5, kind: rotor_loss, rotor: 1, value: 0.5}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference, safe_zone: [2.0, 0.0, 2.0]}
  allocator: {mode: wrench_qp, use_observer: true}
success:
  no_crash: true
  modes: {sequence: [EMERGENCY, SAFE_ZONE, LANDING, LANDED], within: [1.0, 1.5, 6.0, 6.0],
          source: "flight E-3, Figs. 5.30-5.33: E_M, the safe set-point (2, 0, 2), then the landing (ours: the time limits)"}
  reach: {position: [2.0, 0.0, 0.0], by: 14.9, tolerance: 0.2, source: "ours: landed in the safe zone"}
  touchdown: {max_speed: 1.0, max_tilt: 30.0, source: "ours"}
