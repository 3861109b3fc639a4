"""``./qt teleop``: a DrEAM operator at the keyboard (section 4.3), for a real-time graph.

Keys move the virtual drone (qt_planner.dream.KeyboardOperator; named in the real frame):
w/s forward/back in x, a/d in y, r/f up/down, q/e turn left/right, x (or Ctrl-C) to quit.
Its pose goes out on ``operator/pose`` (geometry_msgs/PoseStamped, virtual frame) at
``--rate`` Hz, stamped on the graph's clock (the latest ``/clock``, which the simulated plant
publishes; the wall clock without one, as on a real vehicle), for the ``teleop`` node of a run
started with ``--realtime``; the screen shows the virtual drone, the phantom (``operator/phantom``, the real
drone as the teleop node maps it back) and the scene's bounds (4.40), both in real-frame terms.
The graph is found as the other tools find it (``--domain``, ``ROS_DOMAIN_ID``, the only run).
"""
import math
import os
import select
import sys
import termios
import time
import tty

from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock

from qt_bringup.live import Graph, graph_domain
from qt_common import qos
from qt_common.conventions import quaternion_from_ros
from qt_common.geofence import Geofence
from qt_common.state import fill_pose_stamped
from qt_planner.dream import KeyboardOperator, Teleoperation
from qt_planner.nodes.operator import VIRTUAL_FRAME
from qt_planner.nodes.teleop import SCENE

QUIT = 'x'  # Ctrl-C stays a signal in cbreak mode: `qt` exits 130, the terminal restored
HELP = 'keys: w/s x+-  a/d y+-  r/f z+-  q/e turn  x quit'


def screen(keys, phantom):
    """The lines shown: the virtual drone, the phantom and the scene, in the real frame."""
    teleoperation = keys.teleoperation
    real, heading, _ = teleoperation.setpoint(*keys.pose())
    box = teleoperation.real_box()
    lines = [f'virtual drone  x {real[0]:+6.2f}  y {real[1]:+6.2f}  z {real[2]:+6.2f} m  '
             f'heading {math.degrees(heading):+7.1f} deg']
    if phantom is None:
        lines.append('phantom        (no operator/phantom yet: is a teleop node running?)')
    else:
        shown, yaw = teleoperation.map(*phantom)  # virtual frame: back into the real one
        lines.append(f'phantom        x {shown[0]:+6.2f}  y {shown[1]:+6.2f}  '
                     f'z {shown[2]:+6.2f} m  heading {math.degrees(yaw):+7.1f} deg')
    lines.append(f'scene (4.40)   x [{box.low[0]:g}, {box.high[0]:g}]  y [{box.low[1]:g}, '
                 f'{box.high[1]:g}]  z [{box.low[2]:g}, {box.high[2]:g}] m')
    lines.append(HELP)
    return lines


def teleop(args):
    """The ``./qt teleop`` command; returns its exit status."""
    teleoperation = Teleoperation(Geofence.from_flat(args.scene or SCENE))
    keys = KeyboardOperator(teleoperation, args.start, math.radians(args.heading), args.step,
                            math.radians(args.turn))
    phantom, clock = [], []

    def on_clock(msg):
        clock[:] = [msg.clock.sec * 1_000_000_000 + msg.clock.nanosec]

    def on_phantom(msg):
        p = msg.pose.position
        phantom[:] = [((p.x, p.y, p.z), quaternion_from_ros(msg.pose.orientation))]
    interactive = os.isatty(sys.stdin.fileno())
    saved = termios.tcgetattr(sys.stdin) if interactive else None
    with Graph(graph_domain(args.domain)) as graph:
        publisher = graph.node.create_publisher(PoseStamped, 'operator/pose', qos.LOCKSTEP)
        graph.node.create_subscription(PoseStamped, 'operator/phantom', on_phantom,
                                       qos.LOCKSTEP)
        graph.node.create_subscription(Clock, '/clock', on_clock, qos.CLOCK)
        try:
            if interactive:
                tty.setcbreak(sys.stdin.fileno())
            period, next_pose, next_screen = 1.0 / args.rate, 0.0, 0.0
            while True:
                ready, _, _ = select.select([sys.stdin], [], [], 0.005)
                if ready:
                    key = os.read(sys.stdin.fileno(), 1).decode(errors='replace').lower()
                    if key == QUIT or key == '':
                        return 0
                    keys.press(key)
                now = time.monotonic()
                if now >= next_pose:
                    next_pose = now + period
                    publish(publisher, keys, clock[0] if clock else time.time_ns())
                graph.executor.spin_once(timeout_sec=0.0)
                if now >= next_screen:
                    next_screen = now + 0.1
                    lines = screen(keys, phantom[0] if phantom else None)
                    sys.stdout.write('\x1b[H\x1b[J' + '\r\n'.join(lines) + '\r\n')
                    sys.stdout.flush()
        finally:
            if saved is not None:
                termios.tcsetattr(sys.stdin, termios.TCSADRAIN, saved)


def publish(publisher, keys, stamp):
    """The virtual drone's pose on operator/pose, stamped ``stamp`` [ns]."""
    position, attitude = keys.pose()
    publisher.publish(fill_pose_stamped(PoseStamped(), stamp, VIRTUAL_FRAME, position, attitude))

