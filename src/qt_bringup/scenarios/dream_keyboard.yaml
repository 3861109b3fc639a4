# DrEAM at the keyboard (section 4.3; ours): the graph of ch4_dream_task without its scripted
# operator. Run it on the wall clock and put yourself in the operator's place:
#   ./qt run dream_keyboard --realtime        (one terminal)
#   ./qt teleop --start -1 -1 1 --heading -56.3   (another: the virtual drone starts at S)
# Until the first pose comes, the controller holds the vehicle where it hovers (S); then it
# flies the virtual drone the keys move (teleop: (4.40) bounds, (4.38) mapping), and the
# screen shows the phantom, the real drone mapped back into the virtual frame.
description: DrEAM at the keyboard, hover at S until ./qt teleop moves the virtual drone (with --realtime)
duration: 300.0           # [s] as long as you fly; --set plant.duration=... to change it
seed: 1
vehicle: ardrone2
initial_state:
  position: [-1.0, -1.0, 1.0]   # [m] S of ch4_dream_task, hovering
  yaw: -0.982793723247329       # [rad] facing its target
setpoints: []                   # no reference node: teleop publishes the reference
events: []
nodes:
  plant: {}
  teleop:
    scene: [-2.0, 0.0, -2.0, 2.0, 2.5, 2.0]
  controller: {law: quaternion_backstepping}
  allocator: {mode: clip}
success:
  no_crash: true
  inside: {box: [-2.0, -2.0, 0.0, 2.0, 2.0, 2.5],
           source: "(4.40): the scene's bounds, mapped into the real frame"}
