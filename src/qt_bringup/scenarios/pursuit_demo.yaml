# The headline run (./qt demo): the whole chain of the thesis in one flight. The ground robot
# (AGV) drives its vector-field circles ((4.23)-(4.32)) about the origin at 0.5 m/s, one lap of
# 1.5 m and one of 1 m; the vehicle, taking off 1.5 m from it (outside the camera's view),
# flies to where the robot is expected (the documented prior: the replanner's initial_goal,
# the robot's start) and follows it from the downward camera only: the tracker (Shi-Tomasi +
# LK, 320 x 240 preset) gives target/track, the MPC replanner (section 4.1) estimates the robot
# on the floor and predicts it as a coordinated turn (qt_planner.target_estimate), and the
# controller flies the MPC's references with the linear state feedback (5.3) the MPC's model
# is built on. No node but the plant and the recorder reads target/odom. The UDE observer and
# the rotor-fault observer (chapter 5) run, the allocator is the thesis's QP. Disturbances:
# a 5 m/s gust along +x, a 30 % loss of effectiveness of rotor M1, then a 1.1 N s push.
# Why the MPC's references and not IBVS (4.29): the MPC plans ahead on a prediction, so the
# robot's velocity and turn are fed forward, and a lost robot is flown after along its
# prediction; IBVS acts on the image error of the last frame and has no place for either.
description: camera-only pursuit of the ground robot through gusts, a push and a 30% rotor fault
duration: 36.0
seed: 1
vehicle: ardrone2
initial_state:
  position: [0.0, 0.0, 0.0]
  yaw: 0.0
setpoints:                    # required by the loader; unused (the replanner makes the reference)
  - [0.0, 0.0, -1.5, 1.5, 0.0]
sensors:
  mocap: {}
  imu: {}
target:
  kind: agv
  start: [0.0, -1.5]
  speed: 0.5               # [m/s] along the circle
  circles:                 # the AGV stands still until 3 s
    - {center: [0.0, 0.0], radius: 1.5, from: 3.0}
    - {center: [0.0, 0.0], radius: 1.0, from: 22.0}
wind:
  - {kind: gust, velocity: [5.0, 0.0, 0.0], start: 8.0, duration: 3.0, rise_time: 0.3}
events:
  - {t: 14.0, kind: rotor_loss, rotor: 1, value: 0.3}
  - {t: 25.0, kind: push, vector: [0.8, 0.8, 0.0]}
nodes:
  plant: {camera.enabled: true, camera.rate: 30.0}
  tracker: {preset: recommended_320x240}
  replanner: {follow_target: true, target_source: track, target_offset: [0.0, 0.0, 1.4],
              target_period_steps: 17, initial_goal: [0.0, -1.5, 1.5]}
  controller: {law: linear_feedback, use_supervisor: true}
  observer: {enabled: true, tilt_input: reference}
  allocator: {mode: thesis_qp, use_observer: true}
success:
  no_crash: true
  target_detected: {at_least: 0.95, source: "ours (issue #18)"}
  target_distance: {rms_below: 0.15, fault_rms_below: 0.25, fault_window: 5.0,
                    source: "ours (issue #18)"}
  fault_named: {rotor: 1, by: 0.5, loe: 0.3, loe_tolerance: 0.1, source: "Fig. 5.18 (ours: 0.5 s, 0.1)"}
  motors_saturated: {value: true, after: 8.0, source: "ours: the gust and the push saturate (the QP at work)"}
