# Section 5.3 of the thesis ("A critical rotor fault (emergency mode)", Figures 5.20-5.22):
# hover at (0, 0, 2), rotor M1 loses 60 % of its effectiveness at t = 4.5 s. The fault is above
# epsilon_m, so the supervisor switches to the emergency mode E_M: yaw given up, yaw rate
# controlled at psi_dot_d = 10 rad/s, the altitude recovered, then the landing (no safe zone).
# In E_M the controller flies the override with the thrust-direction form of (5.3)
# (qt_control/thrust_direction.py) and wrench_qp gives up yaw: the vehicle spins at about
# 9 rad/s and lands at 0.5 m/s. With the plain linear state feedback it crashes, as the
# thesis's vehicle does:
#   --set observer.enabled=false --set observer.supervise=false
description: hover at 2 m, 60% LoE on M1 at 4.5 s, emergency mode and landing (section 5.3)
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
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: wrench_qp, use_observer: true}
success:
  no_crash: true
  modes: {sequence: [EMERGENCY, LANDING, LANDED], within: [0.5, 1.5, 6.0],
          source: "section 5.3.1, Figs. 5.20-5.22: E_M, the altitude recovered, a safe landing (ours: the time limits)"}
  touchdown: {max_speed: 1.0, max_tilt: 30.0, source: "ours: 'landing in a safe way'"}
