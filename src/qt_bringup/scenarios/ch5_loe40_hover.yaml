# Section 5.2.3 of the thesis: hover at z_d = 1.5 m, then rotor M1 (front left) loses 40 % of
# its effectiveness at t = 4.5 s. With the UDE observer the vehicle holds; with the plain
# linear state feedback (5.3) (--set observer.enabled=false) the thesis reports the altitude
# falling (to 0.2 m in its flights) and the attitude degrading. 40 % stays below the
# supervisor's epsilon_m (0.45 for the ardrone2), so it stays in the safe mode S_M.
description: hover at 1.5 m, 40% loss of effectiveness on M1 at 4.5 s, UDE observer (section 5.2.3)
duration: 10.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 1.5, 0.0]
sensors:                      # motion capture and IMU with their default noise (qt_sim/sensors.py)
  mocap: {}
  imu: {}
events:
  - {t: 4.5, kind: rotor_loss, rotor: 1, value: 0.4}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  max_altitude_loss: {below: 0.3,
                      source: "section 5.2.3, Figs. 5.10-5.13: stable, a small degradation in altitude (ours: 0.3 m; without the UDE it sinks to 0.2 m, Fig. 5.14)"}
  fault_named: {rotor: 1, by: 0.5, loe: 0.4, loe_tolerance: 0.1, source: "Fig. 5.13 (ours: 0.5 s, 0.1)"}
