# Section 4.3.2 of the thesis, Fig. 4.24: the DrEAM navigation task. The vehicle hovers at the
# start point S at z_t = 1 m; the operator carries the virtual drone S -> C -> A keeping its
# heading pointed at a target, and the real drone flies the mapped virtual drone: operator
# (scripted, virtual frame) -> teleop ((4.40) scene bounds, (4.38) and the heading mapped
# with q_r<-v of (4.37); the phantom of (4.39), corrected, back to the operator) -> controller
# (the quaternion law of (4.33)-(4.36): (3.80)-(3.97) on the mapped reference, at DrEAM's
# 100 Hz) -> allocator. The thesis gives neither the points nor the target: S (-1, -1, 1),
# C (0, 0.5, 1), A (1, -1, 1) and the target (0, -2.5, 1) are ours. In the virtual frame
# (y up: a real (x, y, z) is the virtual (y, z, x)) the script is S_v (-1, 1, -1),
# C_v (0.5, 1, 0), A_v (-1, 1, 1), target_v (-2.5, 1, 0): S until 3 s, C at 8 s, held until
# 10 s, A at 15 s, held to the end. The scene (4.40) is the virtual box x_v, z_v in [-2, 2],
# y_v in [0, 2.5]: the real x, y in [-2, 2], z in [0, 2.5].
description: DrEAM task of Fig. 4.24, S -> C -> A heading on a target, scripted operator (section 4.3)
duration: 18.0            # [s] simulated
seed: 1
vehicle: ardrone2
initial_state:
  position: [-1.0, -1.0, 1.0]   # [m] S, hovering
  yaw: -0.982793723247329       # [rad] the bearing of the target from S, atan2(-1.5, 1)
setpoints: []                   # no reference node: teleop publishes the reference
events: []
nodes:
  plant: {}
  operator:
    waypoints: [0.0, -1.0, 1.0, -1.0,    # t [s], x_v, y_v, z_v [m]: S
                3.0, -1.0, 1.0, -1.0,
                8.0, 0.5, 1.0, 0.0,      # C
                10.0, 0.5, 1.0, 0.0,
                15.0, -1.0, 1.0, 1.0,    # A
                18.0, -1.0, 1.0, 1.0]
    target: [-2.5, 1.0, 0.0]             # virtual: the real (0, -2.5, 1)
    period_steps: 5                      # 100 Hz, as DrEAM sent
  teleop:
    scene: [-2.0, 0.0, -2.0, 2.0, 2.5, 2.0]
  controller: {law: quaternion_backstepping, reference_period_steps: 5}
  allocator: {mode: clip}
success:
  no_crash: true
  waypoints: {points: [[-1.0, -1.0, 1.0], [0.0, 0.5, 1.0], [1.0, -1.0, 1.0]], tolerance: 0.15,
              source: "section 4.3.2, Fig. 4.24: S -> C -> A (ours: 0.15 m, issue 20)"}
  heading: {toward: [0.0, -2.5], within: 10.0, moving_above: 0.1,
            source: "section 4.3.2: the heading pointing to the target all the time (ours: 10 deg; Table 4.3's DrEAM mean yaw error is 0.140 rad, 8 deg)"}
  inside: {box: [-2.0, -2.0, 0.0, 2.0, 2.0, 2.5],
           source: "(4.40): the scene's bounds, mapped into the real frame"}
