"""Frames, units, quaternion order, gravity and motor numbering: the one place they are defined.

World frame ``map`` is ENU, body frame ``base_link`` is FLU (REP-103/REP-105), SI units.
Rotation R maps body to world, R = Rz(psi) Ry(theta) Rx(phi) (thesis (2.8)).

Quaternions are Hamilton, active: v_world = q (x) v_body (x) q*. Inside the cores they are
tuples in the thesis's order (q0, q1, q2, q3) = (w, x, y, z); on the wire (ROS messages)
they are (x, y, z, w). Convert only with :func:`quaternion_from_ros` and
:func:`quaternion_to_ros`.

Motors follow the thesis's mixer (5.2): M1 front-left, M2 front-right, M3 rear-right,
M4 rear-left (clockwise seen from above). M1 and M3 spin counter-clockwise seen from above,
M2 and M4 clockwise (the signs of the yaw row of (5.2)).
"""
import math

GRAVITY = 9.80665  # [m/s^2] standard gravity, acting along -z of map

WORLD_FRAME = 'map'
BODY_FRAME = 'base_link'

MOTOR_COUNT = 4
MOTOR_NAMES = ('M1 front-left', 'M2 front-right', 'M3 rear-right', 'M4 rear-left')
# Rotor direction in the body x-y plane, as the angle [rad] from body x (forward), CCW positive.
MOTOR_AZIMUTH = (math.pi / 4, -math.pi / 4, -3 * math.pi / 4, 3 * math.pi / 4)
# +1: the rotor spins counter-clockwise seen from above, so its drag torque on the body is -z.
MOTOR_SPIN = (1, -1, 1, -1)


def quaternion_from_ros(q):
    """Convert a ROS quaternion message or (x, y, z, w) sequence to the core's (w, x, y, z)."""
    if hasattr(q, 'w'):
        return (q.w, q.x, q.y, q.z)
    x, y, z, w = q
    return (w, x, y, z)


def quaternion_to_ros(q, msg):
    """Write the core's (w, x, y, z) quaternion into a geometry_msgs/Quaternion ``msg``."""
    msg.w, msg.x, msg.y, msg.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return msg


def quaternion_multiply(a, b):
    """Hamilton product a (x) b of two (w, x, y, z) quaternions (2.20)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def rotation_matrix(q):
    """Body-to-world rotation matrix of a unit (w, x, y, z) quaternion, as nested tuples."""
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quaternion_from_rotation_matrix(r):
    """Unit (w, x, y, z) quaternion with w >= 0 of a rotation matrix ``r`` (nested rows), the
    inverse of :func:`rotation_matrix` (Shepperd's method: the largest of the four squares
    is taken first, so that no division is by a small number)."""
    trace = r[0][0] + r[1][1] + r[2][2]
    squares = (1 + trace, 1 + r[0][0] - r[1][1] - r[2][2], 1 - r[0][0] + r[1][1] - r[2][2],
               1 - r[0][0] - r[1][1] + r[2][2])
    k = max(range(4), key=squares.__getitem__)
    s = 2 * math.sqrt(max(squares[k], 0.0))
    if k == 0:
        q = (s / 4, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s)
    elif k == 1:
        q = ((r[2][1] - r[1][2]) / s, s / 4, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s)
    elif k == 2:
        q = ((r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, s / 4, (r[1][2] + r[2][1]) / s)
    else:
        q = ((r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, s / 4)
    return q if q[0] >= 0 else tuple(-c for c in q)


def euler_from_quaternion(q):
    """ZYX Euler angles (roll phi, pitch theta, yaw psi) [rad] of a (w, x, y, z) quaternion (3.100)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def euler_rates(angles, rates):
    """(phi', theta', psi') [rad/s] of ZYX angles ``angles`` and body rates Omega = (p, q, r).

    Inverse of Omega = W_v eta' with W_v rows [1, 0, -s_theta], [0, c_phi, s_phi c_theta],
    [0, -s_phi, c_phi c_theta] ((2.6) as corrected in ERRATA); singular at pitch = +-90 deg
    (gimbal lock), where cos(theta) is held at 1e-6 and the rates are large but finite.
    """
    phi, theta = angles[0], angles[1]
    sp, cp = math.sin(phi), math.cos(phi)
    ct = max(math.cos(theta), 1e-6)
    p, q, r = rates
    a = q * sp + r * cp
    return (p + a * math.sin(theta) / ct, q * cp - r * sp, a / ct)


def quaternion_from_euler(roll, pitch, yaw):
    """(w, x, y, z) quaternion of ZYX Euler angles [rad], R = Rz(yaw) Ry(pitch) Rx(roll) (2.8)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def stamp_to_ns(stamp):
    """Nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


MAX_STAMP_NS = (2 ** 31 - 1) * 1_000_000_000  # [ns] the last builtin_interfaces/Time second


def ns_to_stamp(ns, stamp):
    """Write ``ns`` nanoseconds into a builtin_interfaces/Time ``stamp``."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)
    return stamp
