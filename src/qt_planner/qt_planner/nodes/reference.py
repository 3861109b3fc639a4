"""The ``reference`` node: publishes the scenario's set-points, then its path, on ``reference``.

Triggered by ``odom`` stamped t_k, it publishes every ``period_steps`` steps, stamped t_k, the
set-point in force at t_k (zero velocity, acceleration and jerk) or, once the optional
``path`` (YAML text of qt_planner.paths.path_from_config: circle, helix, vertical_helix) has
started, the path's position, velocity, acceleration, yaw and yaw rate at t_k.
"""
import yaml
from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import WORLD_FRAME, stamp_to_ns
from qt_common.lockstep import step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare
from qt_msgs.msg import TrajectorySetpoint
from qt_planner.paths import PathPoint, path_from_config
from qt_planner.setpoints import SetpointSequence

ZERO = (0.0, 0.0, 0.0)


class ReferencePublisher(Node):
    """Publishes a :class:`SetpointSequence` at the control steps."""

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
        self.step_ns = step_period_ns(control_rate)
        self.last_stamp = None
        self.publisher = wire.Publisher(self, TrajectorySetpoint, 'reference', qos.LOCKSTEP)
        wire.create_subscription(self, Odometry, 'odom', self.on_odom, qos.LOCKSTEP)

    def on_odom(self, odom):
        stamp = stamp_to_ns(odom.header.stamp)
        if stamp == self.last_stamp or round(stamp / self.step_ns) % self.period:
            return
        self.last_stamp = stamp
        self.publisher.publish(self.setpoint(odom.header.stamp, stamp / 1e9))

    def point(self, t):
        """The :class:`PathPoint` in force at ``t`` [s]: the path once started, else a set-point."""
        if self.path is not None and t >= self.path.start:
            return self.path.at(t)
        position, yaw = self.sequence.at(t)
        return PathPoint(position, ZERO, ZERO, yaw, 0.0)

    def setpoint(self, stamp, t):
        point = self.point(t)
        msg = self.publisher.new()
        msg.header.stamp = stamp
        msg.header.frame_id = WORLD_FRAME
        msg.position.x, msg.position.y, msg.position.z = point.position
        msg.velocity.x, msg.velocity.y, msg.velocity.z = point.velocity
        msg.acceleration.x, msg.acceleration.y, msg.acceleration.z = point.acceleration
        msg.yaw = point.yaw
        msg.yaw_rate = point.yaw_rate
        return msg


main = main_for(ReferencePublisher)
