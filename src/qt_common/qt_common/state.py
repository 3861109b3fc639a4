"""The vehicle state as plain data, and its one mapping to and from nav_msgs/Odometry.

On the wire (REP-105) the pose is in ``map`` and the twist in ``base_link``: linear velocity
and angular velocity in the body frame. The cores use the world-frame velocity.
"""
from collections import namedtuple
import math

from qt_common.conventions import BODY_FRAME, WORLD_FRAME, ns_to_stamp, quaternion_from_ros
from qt_common.conventions import quaternion_to_ros, rotation_matrix, stamp_to_ns

VehicleState = namedtuple('VehicleState', [
    'stamp',             # [ns] time of the measurement
    'position',          # [m] (x, y, z) in map
    'velocity',          # [m/s] (vx, vy, vz) in map
    'quaternion',        # (w, x, y, z), body to map
    'angular_velocity',  # [rad/s] (p, q, r) in base_link
])


def _rotate(matrix, v):
    return tuple(matrix[i][0] * v[0] + matrix[i][1] * v[1] + matrix[i][2] * v[2] for i in range(3))


def _rotate_transposed(matrix, v):
    return tuple(matrix[0][i] * v[0] + matrix[1][i] * v[1] + matrix[2][i] * v[2] for i in range(3))


def state_from_odometry(msg):
    """A :class:`VehicleState` from a nav_msgs/Odometry (twist in the child frame)."""
    pose, twist = msg.pose.pose, msg.twist.twist
    q = quaternion_from_ros(pose.orientation)
    norm = math.sqrt(sum(c * c for c in q))
    if not norm > 0:
        raise ValueError('odometry orientation is not a rotation')
    q = tuple(c / norm for c in q)
    body_velocity = (twist.linear.x, twist.linear.y, twist.linear.z)
    return VehicleState(
        stamp=stamp_to_ns(msg.header.stamp),
        position=(pose.position.x, pose.position.y, pose.position.z),
        velocity=_rotate(rotation_matrix(q), body_velocity),
        quaternion=q,
        angular_velocity=(twist.angular.x, twist.angular.y, twist.angular.z))


def fill_odometry(msg, state, child_frame=BODY_FRAME):
    """Write ``state`` into a nav_msgs/Odometry ``msg`` (twist in the child frame), return it."""
    ns_to_stamp(state.stamp, msg.header.stamp)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = child_frame
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(c) for c in state.position)
    quaternion_to_ros(state.quaternion, msg.pose.pose.orientation)
    v = _rotate_transposed(rotation_matrix(state.quaternion), state.velocity)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(c) for c in v)
    ang.x, ang.y, ang.z = (float(c) for c in state.angular_velocity)
    return msg


def fill_pose_stamped(msg, stamp, frame_id, position, quaternion):
    """Write a pose into a geometry_msgs/PoseStamped ``msg`` (``stamp`` [ns], ``quaternion``
    (w, x, y, z)), return it."""
    ns_to_stamp(stamp, msg.header.stamp)
    msg.header.frame_id = frame_id
    p = msg.pose.position
    p.x, p.y, p.z = (float(c) for c in position)
    quaternion_to_ros(quaternion, msg.pose.orientation)
    return msg


def is_finite_state(state):
    """True when every number of ``state`` is finite."""
    return all(math.isfinite(c) for part in state[1:] for c in part)


def reference_from_setpoint(msg):
    """Position, velocity, acceleration, yaw, yaw rate and jerk of a qt_msgs/TrajectorySetpoint
    (the field order of ``qt_control.law.Reference``).

    NaN means "not controlled" (see the message): NaN feed-forward terms become zero. A
    non-finite position or yaw makes the setpoint unusable: ValueError.
    """
    def vector(v, required):
        values = (v.x, v.y, v.z)
        if all(math.isfinite(c) for c in values):
            return values
        if required:
            raise ValueError(f'setpoint position {values} is not finite')
        return tuple(c if math.isfinite(c) else 0.0 for c in values)

    if not math.isfinite(msg.yaw):
        raise ValueError(f'setpoint yaw {msg.yaw} is not finite')
    yaw_rate = msg.yaw_rate if math.isfinite(msg.yaw_rate) else 0.0
    return (vector(msg.position, True), vector(msg.velocity, False),
            vector(msg.acceleration, False), msg.yaw, yaw_rate, vector(msg.jerk, False))
