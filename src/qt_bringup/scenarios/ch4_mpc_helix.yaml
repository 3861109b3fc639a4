# Section 4.1.1 of the thesis: the MPC replanner (section 4.1, FLIGHT preset) plans the
# references of the linear state feedback (5.3) along an ascending then descending helical path,
# with wind and manual pushes, the UDE observer (section 5) compensating. The vehicle takes off
# from the ground below the hold position xi_0 = (1.5, 0, 0.5) m and holds it; the path starts
# at 19 s, when the first fan is switched on ("a first fan was turned on once the reference
# trajectory started"); the climb ends near 36 s ("descending ... around t = 36 s"). The thesis
# gives neither the helix's radius, period and heights nor the fans' speed and direction: the
# helix is a 1.5 m circle about the z axis through the hold point (0.6 m/s along it, one turn in
# 15.7 s) climbing 0.5 -> 2.0 m in 17 s and descending to 0.5 m in 24 s; each fan is a 3 m/s
# wind (0.3 N of drag, constant from then on). Pushes: 0.25 N s (0.6 m/s) at 23 and 34 s.
# Run it again with --set observer.enabled=false to compare.
# control_rate 200 Hz (not 500) keeps this 61 s run short in the test suite (two runs): the
# attitude loop (linear_feedback's roll/pitch gains 64, 12: 8 rad/s, damping 0.75) and the
# observer are far slower; the FLIGHT preset replans every 20 steps (0.1 s), as at 500 Hz. The
# figures of docs/SCENARIOS.md are within 1 % of those of the same run at 250 Hz (63 s).
description: MPC along a rising then falling helix in wind and pushes, UDE observer (section 4.1.1)
duration: 61.0
seed: 1
vehicle: ardrone2
control_rate: 200.0
initial_state:
  position: [1.5, 0.0, 0.0]   # [m] on the ground below the hold position
  yaw: 0.0
setpoints:                    # required by the loader; unused (the replanner makes the reference)
  - [0.0, 1.5, 0.0, 0.5, 0.0]
path:                         # hold at its first point, (1.5, 0, 0.5), until it starts
  {kind: vertical_helix, center: [0.0, 0.0], radius: 1.5, omega: 0.4,
   heights: [[0.0, 0.5], [17.0, 2.0], [41.0, 0.5]], start: 19.0}
sensors:                      # motion capture and IMU with their default noise (qt_sim/sensors.py)
  mocap: {}
  imu: {}
events:
  - {t: 19.0, kind: wind, vector: [3.0, 0.0, 0.0]}    # [m/s] first fan, as the path starts
  - {t: 23.0, kind: push, vector: [0.0, 0.25, 0.0]}   # [N s] manual push while ascending
  - {t: 34.0, kind: push, vector: [-0.25, 0.0, 0.0]}  # [N s] second push, near the top
  - {t: 48.0, kind: wind, vector: [0.0, 3.0, 0.0]}    # [m/s] second fan, descending
  - {t: 57.0, kind: wind, vector: [-2.0, -2.0, 0.0]}  # [m/s] third fan
nodes:
  plant: {}
  replanner: {}
  controller: {law: linear_feedback}
  observer: {enabled: true, tilt_input: reference, supervise: false}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  rmse: {after: 19.0, below: 0.45,
         source: "section 4.1.1, Figs. 4.2-4.4: wind and pushes compensated (ours: 0.45 m from the reference it was given)"}
