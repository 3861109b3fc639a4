"""The ``operator`` node: a scripted DrEAM operator (section 4.3) for scenarios and tests.

It carries the virtual drone through the timed waypoints of ``waypoints`` (virtual frame,
qt_planner.dream.ScriptedOperator: smooth between waypoints, at rest at each) with its front
turned toward ``target``, and publishes its pose on ``operator/pose`` (geometry_msgs/
PoseStamped, frame ``virtual``) every ``period_steps`` control steps (100 Hz at 500 Hz, the
rate DrEAM sent at), stamped t_k of the ``odom`` that triggers it, so that in lockstep the
teleop node and the controller get it at the step it is stamped. A person takes its place
with ``./qt teleop`` (the keyboard) or a VR system publishing the same topic.
"""
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import stamp_to_ns
from qt_common.lockstep import step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_vector
from qt_common.state import fill_pose_stamped
from qt_planner.dream import Q_REAL_FROM_VIRTUAL, ScriptedOperator

VIRTUAL_FRAME = 'virtual'


class Operator(Node):
    """Publishes the scripted virtual drone's pose on the control steps of its period."""

    def __init__(self):
        super().__init__('operator')
        rows = declare(self, 'waypoints', [0.0, 0.0, 1.0, 0.0],
                       'virtual drone waypoints, a flat list t, x_v, y_v, z_v, t, ...', 's, m',
                       -1e6, 1e6)
        target = declare_vector(self, 'target', (0.0, 1.0, 1.0),
                                'the point the virtual drone faces (virtual frame)', 'm')
        mapping = declare_vector(self, 'q_real_from_virtual', Q_REAL_FROM_VIRTUAL,
                                 'q_r<-v of (4.37), w, x, y, z')
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        self.period = declare(self, 'period_steps', 5, 'publish every this many control steps',
                              'steps', 1, 10000)
        if len(rows) % 4:
            raise ParameterError(f"operator: parameter 'waypoints' has {len(rows)} numbers: "
                                 f'rows of t, x_v, y_v, z_v')
        try:
            self.script = ScriptedOperator([rows[i:i + 4] for i in range(0, len(rows), 4)],
                                           target, mapping)
        except ValueError as error:
            raise ParameterError(f'operator: {error}')
        self.step_ns = step_period_ns(control_rate)
        self.last_stamp = None
        self.publisher = wire.Publisher(self, PoseStamped, 'operator/pose', qos.LOCKSTEP)
        wire.create_subscription(self, Odometry, 'odom', self.on_odom, qos.LOCKSTEP)

    def on_odom(self, odom):
        stamp = stamp_to_ns(odom.header.stamp)
        if stamp == self.last_stamp or round(stamp / self.step_ns) % self.period:
            return
        self.last_stamp = stamp
        position, _, attitude = self.script.pose(stamp / 1e9)
        self.publisher.publish(fill_pose_stamped(self.publisher.new(), stamp, VIRTUAL_FRAME,
                                                 position, attitude))


main = main_for(Operator)
