# Section 5.2.2 of the thesis ("Variable mass"): hover at z_d = 1.5 m, then a 100 g mass is put
# on a rotor. The text says the rear right rotor, Figure 5.8 says M2 (front-right in the
# thesis's own mixer (5.2)); we follow the figure: the mass sits over M2. Run it again with
# --set observer.enabled=false for the plain linear state feedback (5.3).
description: hover at 1.5 m, 100 g added over rotor M2 at 4.5 s, UDE observer (section 5.2.2)
duration: 10.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:
  - [0.0, 0.0, 0.0, 1.5, 0.0]
sensors:
  mocap: {}
  imu: {}
events:                       # [kg] at the body offset of M2 (ardrone2 arm 0.1785 m at -45 deg)
  - {t: 4.5, kind: mass_change, value: 0.1, vector: [0.1262, -0.1262, 0.0]}
nodes:
  plant: {}
  reference: {}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: clip, use_observer: true}
success:
  no_crash: true
  max_altitude_loss: {below: 0.3,
                      source: "section 5.2.2, Figs. 5.6-5.9: barely degraded, the payload unperceived (ours: 0.3 m)"}
