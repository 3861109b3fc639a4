# The MPC replanner of section 4.1 (FLIGHT preset) following a moving target: a ground target
# at 1 m/s on a straight line (qt_sim's kinematic flying target at z = 0, published on
# target/odom), the vehicle 1.5 m above it (target_offset). The planner's desired trajectory is
# the line toward the target's constant-velocity prediction, then the prediction itself; the
# line's speed is 2 m/s so that it catches up with a 1 m/s target. The vehicle takes off from
# the ground 3.6 m from the target's start.
# control_rate 250 Hz keeps the test short (the attitude loop, 8 rad/s, is far slower); the
# plant publishes target/odom at 50 Hz (every 5 steps), which the replanner waits for
# (target_period_steps 5) and which divides its replanning period (25 steps, 0.1 s).
description: MPC replanner following a ground target at 1 m/s on a line, 1.5 m above it
duration: 18.0
seed: 1
vehicle: ardrone2
control_rate: 250.0
initial_state:
  position: [0.0, 0.0, 0.0]   # [m] on the ground
  yaw: 0.0
setpoints:                    # required by the loader; unused (the replanner makes the reference)
  - [0.0, 0.0, 0.0, 1.5, 0.0]
sensors:
  mocap: {}
  imu: {}
target:                       # p(t) = start + velocity t, 1 m/s
  {kind: flying, start: [-3.0, -2.0, 0.0], velocity: [0.8, 0.6, 0.0]}
events: []
nodes:
  plant: {target_rate: 50.0}
  replanner: {follow_target: true, target_offset: [0.0, 0.0, 1.5], speed: 2.0,
              target_period_steps: 5}
  controller: {law: linear_feedback}
  allocator: {mode: clip}
success:
  no_crash: true
