"""The ``teleop`` node: DrEAM teleoperation (section 4.3, (4.33)-(4.40)).

It takes the operator's virtual drone on ``operator/pose`` (geometry_msgs/PoseStamped in the
virtual frame: from a VR system, a joystick driver, ``./qt teleop`` or the scripted
``operator`` node), bounds it in the virtual scene ``scene`` (4.40), maps it into the real frame
with ``q_real_from_virtual`` ((4.37) by default) as (4.38), and publishes the result on
``reference`` (qt_msgs/TrajectorySetpoint, stamped as the pose): the position, the velocity of
the bounded virtual drone (from consecutive poses, mapped: the feed-forward of (4.36); at most
``max_speed``), the heading of its mapped attitude and its rate (at most ``max_yaw_rate``).
The controller's quaternion law flies it ((4.33)-(4.36) are (2.60) and (3.80)-(3.97) with
this reference; ``reference_period_steps`` = the operator's period). Each
``phantom_period_steps`` control steps of ``odom`` it publishes the phantom drone, the real
drone mapped into the virtual frame ((4.39), corrected in docs/ERRATA.md), on
``operator/phantom`` for the operator's display (100 Hz at 500 Hz). A virtual drone outside
the scene is logged once per excursion; a pose or odometry that is not finite or has no unit
quaternion is refused with an error (for a refused pose the last reference is sent again,
at rest, with the pose's stamp: a lockstep controller waits for one).
"""
import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import WORLD_FRAME, ns_to_stamp, quaternion_from_ros, stamp_to_ns
from qt_common.geofence import ClampedSetpoints, Geofence, excursion_message
from qt_common.lockstep import step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_vector
from qt_common.state import fill_pose_stamped
from qt_msgs.msg import TrajectorySetpoint
from qt_planner.dream import Q_REAL_FROM_VIRTUAL, Teleoperation
from qt_planner.nodes.operator import VIRTUAL_FRAME

SCENE = (-2.0, 0.0, -2.0, 2.0, 2.5, 2.0)  # [m] x_v, y_v, z_v low, then high (y_v is up)


class Teleop(Node):
    """Operator's pose in, real reference out; real odometry in, phantom out."""

    def __init__(self):
        super().__init__('teleop')
        scene = declare_vector(self, 'scene', SCENE, 'virtual scene box (4.40): x_v1, y_v1, '
                               'z_v1, x_v2, y_v2, z_v2 (virtual frame)', 'm')
        mapping = declare_vector(self, 'q_real_from_virtual', Q_REAL_FROM_VIRTUAL,
                                 'q_r<-v of (4.37), w, x, y, z')
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        self.max_speed = declare(self, 'max_speed', 3.0, 'largest velocity fed forward (a '
                                 'hand moves the virtual drone; a jump is not a speed)', 'm/s',
                                 0.0, 100.0)
        self.max_yaw_rate = declare(self, 'max_yaw_rate', 3.0, 'largest heading rate fed '
                                    'forward', 'rad/s', 0.0, 100.0)
        self.phantom_period = declare(self, 'phantom_period_steps', 5,
                                      'publish the phantom every this many control steps',
                                      'steps', 1, 10000)
        try:
            self.core = Teleoperation(Geofence.from_flat(scene), mapping)
        except ValueError as error:
            raise ParameterError(f'teleop: {error}')
        self.step_ns = step_period_ns(control_rate)
        # (stamp [ns], bounded virtual position, real heading, real position) of the last pose
        self.previous = None
        self.clamped = ClampedSetpoints(self.core.scene)
        self.last_phantom = None
        self.reference_pub = wire.Publisher(self, TrajectorySetpoint, 'reference', qos.LIVELY)
        self.phantom_pub = wire.Publisher(self, PoseStamped, 'operator/phantom', qos.LOCKSTEP)
        wire.create_subscription(self, PoseStamped, 'operator/pose', self.on_pose, qos.LOCKSTEP)
        wire.create_subscription(self, Odometry, 'odom', self.on_odom, qos.LOCKSTEP)

    def on_pose(self, pose):
        stamp = stamp_to_ns(pose.header.stamp)
        p = pose.pose.position
        virtual = (p.x, p.y, p.z)
        attitude = quaternion_from_ros(pose.pose.orientation)
        if not self.valid('operator/pose', virtual, attitude):
            if self.previous is not None:  # the controller waits for this step's reference
                self.publish(stamp, self.previous[3], (0.0, 0.0, 0.0), self.previous[2], 0.0)
            return
        bounded, change = self.clamped.clamp(virtual)
        message = excursion_message(change, stamp, virtual, bounded)
        if message:
            self.get_logger().warn(f'the virtual drone: {message}')
        position, heading = self.core.map(bounded, attitude)
        velocity, yaw_rate = (0.0, 0.0, 0.0), 0.0
        if self.previous is not None and stamp > self.previous[0]:
            dt = (stamp - self.previous[0]) / 1e9
            velocity = self.core.velocity(tuple((a - b) / dt
                                                for a, b in zip(bounded, self.previous[1])))
            speed = math.hypot(*velocity)
            if speed > self.max_speed:
                velocity = tuple(v * self.max_speed / speed for v in velocity)
            yaw_rate = math.remainder(heading - self.previous[2], 2 * math.pi) / dt
            yaw_rate = max(-self.max_yaw_rate, min(self.max_yaw_rate, yaw_rate))
        self.previous = (stamp, bounded, heading, position)
        self.publish(stamp, position, velocity, heading, yaw_rate)

    def publish(self, stamp, position, velocity, heading, yaw_rate):
        """The reference stamped ``stamp`` [ns] (real frame)."""
        msg = self.reference_pub.new()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = WORLD_FRAME
        msg.position.x, msg.position.y, msg.position.z = position
        msg.velocity.x, msg.velocity.y, msg.velocity.z = velocity
        msg.yaw, msg.yaw_rate = heading, yaw_rate
        self.reference_pub.publish(msg)

    def valid(self, topic, position, attitude):
        """Whether a pose is finite, within the scene's reach and has a unit quaternion;
        logs the refusal (once a second)."""
        if all(map(math.isfinite, position + attitude)) and max(map(abs, position)) < 1e6 \
                and abs(math.hypot(*attitude) - 1.0) < 1e-3:
            return True
        self.get_logger().error(f'{topic} refused: not a finite pose (within 1e6 m) with a '
                                f'unit quaternion ({position}, {attitude})',
                                throttle_duration_sec=1.0)
        return False

    def on_odom(self, odom):
        stamp = stamp_to_ns(odom.header.stamp)
        if stamp == self.last_phantom or round(stamp / self.step_ns) % self.phantom_period:
            return
        self.last_phantom = stamp
        p = odom.pose.pose.position
        real, attitude = (p.x, p.y, p.z), quaternion_from_ros(odom.pose.pose.orientation)
        if not self.valid('odom', real, attitude):
            return
        position, attitude = self.core.phantom(real, attitude)
        self.phantom_pub.publish(fill_pose_stamped(self.phantom_pub.new(), stamp, VIRTUAL_FRAME,
                                                   position, attitude))


main = main_for(Teleop)
