"""The ``relay`` node: passes messages on and does nothing else, for the benchmarks' floor.

It runs with the same message types, topics and QoS as the real node whose ``role`` it
plays, so that a chain of relays costs what the graph would cost if our nodes computed
nothing: "graph / floor" is the price of our own code. ``message_path``:

- ``codec``: the nodes' path, light messages through the CDR codecs of
  :mod:`qt_common.wire`, in :func:`qt_common.lockstep.spin_lean`;
- ``typed``: rclpy's typed messages in the loop as it was before the codecs
  (:func:`qt_bringup.frozen_loop.frozen_spin_lean`), a yardstick that later changes of the
  nodes' path do not move.

Roles:

- ``plant``: waits for a START ``sim/events`` (unless ``autostart``), then publishes ``odom``
  stamped t_0; on each ``motors/command`` stamped t_k it publishes ``odom`` stamped t_{k+1},
  until ``steps`` commands were answered; then it publishes a ``sim/status`` with
  ``finished`` true and stops. ``sim/status`` also goes out every ``status_period_steps``
  steps, as the real plant's does.
- ``reference``: ``odom`` -> ``reference`` (TrajectorySetpoint), same stamp.
- ``controller``: ``odom`` and ``reference`` of the same stamp, paired by
  :class:`qt_common.lockstep.LockstepSync` -> ``control/nominal`` (ControlEffort).
- ``allocator``: ``control/nominal`` -> ``motors/command`` (MotorCommand), same header.
- ``echo``: ``ping`` -> ``pong`` (std_msgs/Header, passed back unchanged), for round trips.
"""
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Header

from qt_common import qos, wire
from qt_common.conventions import BODY_FRAME, WORLD_FRAME, ns_to_stamp
from qt_common.lockstep import LockstepSync, StampedInput, step_period_ns
from qt_common.node_main import main_for
from qt_common.params import declare
from qt_bringup.frozen_loop import frozen_spin_lean
from qt_msgs.msg import ControlEffort, MotorCommand, SimEvent, SimStatus, TrajectorySetpoint

ROLES = ('plant', 'reference', 'controller', 'allocator', 'echo')


class Relay(Node):
    """One stage of a message-passing chain; see the module docstring for the roles."""

    def __init__(self):
        super().__init__('relay')
        self.role = declare(self, 'role', 'plant', 'which node of the graph this relay stands for',
                            choices=ROLES)
        self.path = declare(self, 'message_path', 'codec', 'codec: light messages in the '
                            "nodes' loop; typed: typed messages in the frozen loop",
                            choices=wire.MESSAGE_PATHS)
        if self.path == 'typed':
            self.spin_loop = frozen_spin_lean
        getattr(self, f'_setup_{self.role}')()
        self.get_logger().info(f'relay as {self.role}')

    def publisher_of(self, msg_class, topic, profile):
        return wire.Publisher(self, msg_class, topic, profile, path=self.path)

    def subscribe(self, msg_class, topic, callback, profile):
        wire.create_subscription(self, msg_class, topic, callback, profile, path=self.path)

    # -- plant -------------------------------------------------------------------------

    def _setup_plant(self):
        self.steps = declare(self, 'steps', 2500, 'motor commands answered before finishing',
                             'steps', 1, 10**9)
        self.step_ns = step_period_ns(declare(self, 'control_rate', 500.0,
                                              'rate the stamps advance at', 'Hz', 10.0, 2000.0))
        self.status_period = declare(self, 'status_period_steps', 10,
                                     'sim/status is published every this many steps', 'steps',
                                     1, 10**9)
        autostart = declare(self, 'autostart', False,
                            'start at once (false: wait for a START sim/event)')
        self.step = 0
        self.running = False
        self.finished = False
        self.odom_pub = self.publisher_of(Odometry, 'odom', qos.LOCKSTEP)
        self.odom_msg = self.odom_pub.new()
        self.odom_msg.header.frame_id = WORLD_FRAME
        self.odom_msg.child_frame_id = BODY_FRAME
        self.status_pub = self.publisher_of(SimStatus, 'sim/status', qos.LATCHED)
        self.subscribe(MotorCommand, 'motors/command', self.on_command, qos.LOCKSTEP)
        self.create_subscription(SimEvent, 'sim/events', self.on_event, qos.LATCHED)
        if autostart:
            self.start()

    def start(self):
        if self.running or self.finished:
            return
        self.running = True
        self.publish_status()
        self.publish_odom()

    def on_event(self, msg):
        if msg.kind == SimEvent.START:
            self.start()

    def on_command(self, msg):
        if not self.running:
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp != self.step * self.step_ns:
            return  # a duplicate or a late answer, as the real plant ignores them
        self.step += 1
        if self.step >= self.steps:
            self.running = False
            self.finished = True
            self.publish_status()
            self.get_logger().info(f'{self.step} steps done; the relay plant stops')
            return
        if self.step % self.status_period == 0:
            self.publish_status()
        self.publish_odom()

    def publish_odom(self):
        ns_to_stamp(self.step * self.step_ns, self.odom_msg.header.stamp)
        self.odom_pub.publish(self.odom_msg)

    def publish_status(self):
        msg = self.status_pub.new()
        ns_to_stamp(self.step * self.step_ns, msg.header.stamp)
        msg.header.frame_id = WORLD_FRAME
        msg.step = self.step
        msg.period_steps = self.status_period
        msg.running = self.running
        msg.finished = self.finished
        self.status_pub.publish(msg)

    # -- reference ---------------------------------------------------------------------

    def _setup_reference(self):
        self.publisher = self.publisher_of(TrajectorySetpoint, 'reference', qos.LOCKSTEP)
        self.subscribe(Odometry, 'odom', self.on_odom_reference, qos.LOCKSTEP)

    def on_odom_reference(self, odom):
        msg = self.publisher.new()
        msg.header.stamp = odom.header.stamp
        msg.header.frame_id = WORLD_FRAME
        self.publisher.publish(msg)

    # -- controller --------------------------------------------------------------------

    def _setup_controller(self):
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        self.sync = LockstepSync(step_period_ns(control_rate), {'reference': StampedInput(1)})
        self.publisher = self.publisher_of(ControlEffort, 'control/nominal', qos.LIVELY)
        self.subscribe(Odometry, 'odom', self.on_odom_controller, qos.LOCKSTEP)
        self.subscribe(TrajectorySetpoint, 'reference', self.on_reference, qos.LOCKSTEP)

    def on_odom_controller(self, msg):
        self.sync.push_trigger(msg)
        self.pass_on()

    def on_reference(self, msg):
        self.sync.push('reference', msg)
        self.pass_on()

    def pass_on(self):
        item = self.sync.next_step()
        while item is not None:
            msg = self.publisher.new()
            ns_to_stamp(item[0], msg.header.stamp)
            msg.header.frame_id = BODY_FRAME
            msg.valid = True
            self.publisher.publish(msg)
            item = self.sync.next_step()

    # -- allocator ---------------------------------------------------------------------

    def _setup_allocator(self):
        self.publisher = self.publisher_of(MotorCommand, 'motors/command', qos.LOCKSTEP)
        self.subscribe(ControlEffort, 'control/nominal', self.on_effort, qos.LIVELY)

    def on_effort(self, effort):
        msg = self.publisher.new()
        msg.header = effort.header
        self.publisher.publish(msg)

    # -- echo --------------------------------------------------------------------------

    def _setup_echo(self):
        self.publisher = self.create_publisher(Header, 'pong', qos.LOCKSTEP)
        self.create_subscription(Header, 'ping', self.publisher.publish, qos.LOCKSTEP)


main = main_for(Relay)
