"""The ``reference`` node: publishes the scenario's set-points, then its path, on ``reference``.

It publishes every ``period_steps`` control steps, stamped t_k, the set-point in force at t_k
(zero velocity, acceleration and jerk) or, once the optional ``path`` (YAML text of
qt_planner.paths.path_from_config: circle, helix, vertical_helix) has started, the path's
position, velocity, acceleration, jerk, yaw and yaw rate at t_k. Nothing at or after ``duration``
(the plant's; 0: no end).

In lockstep the references are a function of time alone, so they are published ahead of the
plant: on each ``sim/status`` of step k (it comes every ``period_steps`` of the status) up to
step k + 2 status periods. The controller then has its reference before its odometry, and
this node is woken tens of times a second instead of at every step. In real-time mode (a real
vehicle) it is triggered by ``odom`` stamped t_k and publishes the reference of t_k.
"""
import yaml
from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import MAX_STAMP_NS, WORLD_FRAME, ns_to_stamp, stamp_to_ns
from qt_common.geofence import ClampedSetpoints, Geofence, excursion_message
from qt_common.lockstep import step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare
from qt_msgs.msg import SimStatus, TrajectorySetpoint
from qt_planner.paths import PathPoint, path_from_config
from qt_planner.setpoints import SetpointSequence

ZERO = (0.0, 0.0, 0.0)
LEAD_STATUS_PERIODS = 2  # lockstep: references this many status periods ahead of the plant
# [steps] a longer status period is taken as this one: the lead then fills the lockstep QoS
# depth (1000) and no more
MAX_STATUS_PERIOD = 500


class ReferencePublisher(Node):
    """Publishes a :class:`SetpointSequence` (then a path) at the control steps."""

    def __init__(self):
        super().__init__('reference')
        values = declare(self, 'setpoints', [0.0, 0.0, 0.0, 1.0, 0.0],
                         'set-points as a flat list t, x, y, z, yaw, t, ...', 's, m, rad',
                         -1e6, 1e6)
        try:
            self.sequence = SetpointSequence.from_flat(values)
        except ValueError as error:
            raise ParameterError(f"reference: parameter 'setpoints' is invalid: {error}")
        text = declare(self, 'path', '', 'path after the set-points (YAML, qt_planner.paths); '
                       "'' for none")
        try:
            self.path = path_from_config(yaml.safe_load(text)) if text.strip() else None
        except (ValueError, yaml.YAMLError) as error:
            raise ParameterError(f"reference: parameter 'path' is invalid: {error}")
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        self.period = declare(self, 'period_steps', 1,
                              'publish every this many control steps', 'steps', 1, 10000)
        lockstep = declare(self, 'lockstep', True, 'publish ahead of the plant, paced by '
                           'sim/status (false: on each odom, for a real vehicle)')
        duration = declare(self, 'duration', 0.0, "the plant's duration: nothing is published "
                           'for t at or after it (0: no end)', 's', 0.0, 1e6)
        fence = declare(self, 'geofence', [], 'box x1, y1, z1, x2, y2, z2 of (4.40) every '
                        "set-point is clamped into; [] for none", 'm')
        try:
            fence = Geofence.from_flat([float(v) for v in fence])
        except (TypeError, ValueError) as error:
            raise ParameterError(f"reference: parameter 'geofence' is invalid: {error}")
        self.clamped = ClampedSetpoints(fence) if fence is not None else None
        self.step_ns = step_period_ns(control_rate)
        self.end_step = round(duration * 1e9 / self.step_ns) if duration > 0 else None
        self.next_step = 0  # lockstep: the first step not published yet
        self.refused_statuses = 0
        self.last_stamp = None
        self.publisher = wire.Publisher(self, TrajectorySetpoint, 'reference', qos.LIVELY)
        if lockstep:
            wire.create_subscription(self, SimStatus, 'sim/status', self.on_status, qos.LATCHED)
        else:
            wire.create_subscription(self, Odometry, 'odom', self.on_odom, qos.LOCKSTEP)

    def on_status(self, status):
        """Publish every reference from the plant's step up to two status periods after it
        (none twice; a status that jumps ahead does not make this node publish the steps it
        skipped)."""
        lead = LEAD_STATUS_PERIODS * min(max(1, status.period_steps), MAX_STATUS_PERIOD)
        last = status.step + lead
        if self.end_step is not None:
            last = min(last, self.end_step - 1)
        if last * self.step_ns >= MAX_STAMP_NS:
            self.refused_statuses += 1
            self.get_logger().error(f'refused sim/status of step {status.step}: its time does '
                                    f'not fit a stamp ({self.refused_statuses} refused)',
                                    throttle_duration_sec=1.0)
            return
        for step in range(max(self.next_step, status.step), last + 1):
            if step % self.period == 0:
                self.publish(step * self.step_ns)
        self.next_step = max(self.next_step, last + 1)

    def on_odom(self, odom):
        stamp = stamp_to_ns(odom.header.stamp)
        if stamp == self.last_stamp or round(stamp / self.step_ns) % self.period:
            return
        if self.end_step is not None and stamp >= self.end_step * self.step_ns:
            return
        self.last_stamp = stamp
        self.publish(stamp)

    def point(self, t):
        """The :class:`PathPoint` in force at ``t`` [s]: the path once started, else a set-point."""
        if self.path is not None and t >= self.path.start:
            return self.path.at(t)
        position, yaw = self.sequence.at(t)
        return PathPoint(position, ZERO, ZERO, yaw, 0.0)

    def publish(self, stamp):
        """Publish the reference of t = ``stamp`` [ns]."""
        point = self.point(stamp / 1e9)
        position = point.position
        if self.clamped is not None:
            position, change = self.clamped.clamp(position)
            message = excursion_message(change, stamp, point.position, position)
            if message:
                self.get_logger().warn(message)
        msg = self.publisher.new()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = WORLD_FRAME
        msg.position.x, msg.position.y, msg.position.z = position
        msg.velocity.x, msg.velocity.y, msg.velocity.z = point.velocity
        msg.acceleration.x, msg.acceleration.y, msg.acceleration.z = point.acceleration
        msg.jerk.x, msg.jerk.y, msg.jerk.z = point.jerk
        msg.yaw = point.yaw
        msg.yaw_rate = point.yaw_rate
        self.publisher.publish(msg)


main = main_for(ReferencePublisher)
