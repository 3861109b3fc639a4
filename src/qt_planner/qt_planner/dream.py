"""DrEAM teleoperation (section 4.3): the virtual drone's pose mapped onto the real frame, and
the real drone shown back to the operator as the phantom. Pure core of the ``teleop`` node and
the scripted operator.

The virtual scene (Unity-like: y up) and the real frame (map, ENU: z up) differ by
q_{r<-v} = 1/2 + i/2 + j/2 + k/2 (4.37), a rotation of 120 deg about (1, 1, 1): a virtual
(x_v, y_v, z_v) is the real (z_v, x_v, y_v), as the thesis states. The operator's virtual drone
is first bounded in the scene's box (4.40) (qt_common.geofence, the implementation the
reference generators use), then its position becomes the real set-point (4.38)
xi_d = q_{r<-v} (x) xi_v (x) q_{r<-v}^*, and its attitude, of which only the heading is flown,
q_{r<-v} (x) q_v (x) q_{r<-v}^* (the thesis: "[cos(q_2v/2), 0, 0, ...]", a yaw about the real z).
The phantom is (4.39) with the real drone's odometry as its input: xi_p = q_{v<-r} (x) xi (x)
q_{v<-r}^*, q_p = q_{v<-r} (x) q (x) q_{v<-r}^*, q_{v<-r} = q_{r<-v}^*. As printed, (4.39) maps
xi_v and q_v, the virtual drone itself, which would show the operator nothing of the real one
(docs/ERRATA.md).
"""
import math

from qt_common.conventions import quaternion_multiply
from qt_common.geofence import Geofence

Q_REAL_FROM_VIRTUAL = (0.5, 0.5, 0.5, 0.5)  # (4.37), (w, x, y, z)


def conjugate(q):
    w, x, y, z = q
    return (w, -x, -y, -z)


def transform(q, p):
    """q (x) p (x) q^*: the quaternion ``p`` (w, x, y, z) seen through the unit ``q``."""
    return quaternion_multiply(quaternion_multiply(q, p), conjugate(q))


def rotate(q, v):
    """q (x) v (x) q^* of a vector ``v`` by the unit quaternion ``q`` (w, x, y, z)."""
    return transform(q, (0.0, *v))[1:]


def check_mapping(q):
    """``q`` as a unit quaternion tuple; ValueError unless four finite values of norm 1."""
    q = tuple(float(v) for v in q)
    if len(q) != 4 or not all(map(math.isfinite, q)) or abs(math.hypot(*q) - 1.0) > 1e-6:
        raise ValueError(f'q_r<-v must be a unit quaternion (w, x, y, z), got {q}')
    return q


def yaw_of(q):
    """The heading [rad] of a (w, x, y, z) attitude about the real z (ZYX yaw)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class Teleoperation:
    """The operator's virtual drone to the real set-point, the real drone to the phantom."""

    def __init__(self, scene, q_real_from_virtual=Q_REAL_FROM_VIRTUAL):
        """``scene``: the virtual scene's box (4.40), a :class:`Geofence` in virtual
        coordinates [m]; ``q_real_from_virtual``: q_{r<-v} of (4.37)."""
        self.scene = scene
        self.q = check_mapping(q_real_from_virtual)

    def bound(self, virtual_position):
        """(the virtual drone's position kept in the scene (4.40), whether it was outside)."""
        return self.scene.clamp(virtual_position)

    def setpoint(self, virtual_position, virtual_attitude):
        """(real position [m] (4.38), real heading [rad], whether the virtual drone was bounded)
        of the virtual drone's pose, bounded first (4.40)."""
        bounded, outside = self.bound(virtual_position)
        return (*self.map(bounded, virtual_attitude), outside)

    def map(self, virtual_position, virtual_attitude):
        """(real position [m] (4.38), real heading [rad]) of a virtual pose, as it is."""
        return rotate(self.q, virtual_position), yaw_of(transform(self.q, virtual_attitude))

    def velocity(self, virtual_velocity):
        """The virtual drone's velocity in the real frame [m/s] (the feed-forward of (4.36))."""
        return rotate(self.q, virtual_velocity)

    def phantom(self, real_position, real_attitude):
        """(position, attitude) of the phantom drone in the virtual frame: (4.39) applied to
        the real drone's odometry (ERRATA)."""
        q = conjugate(self.q)
        return rotate(q, real_position), transform(q, real_attitude)

    def real_box(self):
        """The scene's box in the real frame (an axis-aligned box when q_{r<-v} permutes the
        axes, as (4.37) does): where the bounded vehicle is sent."""
        corners = [rotate(self.q, (x, y, z)) for x in (self.scene.low[0], self.scene.high[0])
                   for y in (self.scene.low[1], self.scene.high[1])
                   for z in (self.scene.low[2], self.scene.high[2])]
        return Geofence([min(c[i] for c in corners) for i in range(3)],
                        [max(c[i] for c in corners) for i in range(3)])


def virtual_attitude(heading, q_real_from_virtual=Q_REAL_FROM_VIRTUAL):
    """The virtual drone's attitude that maps onto the real heading ``heading`` [rad] about the
    real z, level: q_{r<-v}^* (x) q_z (x) q_{r<-v} (a turn about the virtual up axis, y_v under
    (4.37))."""
    q = q_real_from_virtual
    yaw = (math.cos(heading / 2.0), 0.0, 0.0, math.sin(heading / 2.0))
    return transform(conjugate(q), yaw)


class ScriptedOperator:
    """An operator who carries the virtual drone through timed waypoints (virtual frame),
    smoothly (a quintic in time between consecutive ones: at rest at each), turning it so
    that its front points at ``target`` (virtual) the whole time, as the task of Fig. 4.24
    asks."""

    def __init__(self, waypoints, target, q_real_from_virtual=Q_REAL_FROM_VIRTUAL):
        """``waypoints``: [(t [s], x_v, y_v, z_v [m])], times increasing from 0;
        ``target``: (x_v, y_v, z_v) [m]."""
        rows = [tuple(float(v) for v in row) for row in waypoints]
        if not rows or any(len(row) != 4 or not all(map(math.isfinite, row)) for row in rows):
            raise ValueError(f'waypoints are rows of t, x_v, y_v, z_v (finite), got {waypoints}')
        times = [row[0] for row in rows]
        if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f'waypoint times {times} must start at 0 and increase')
        target = tuple(float(v) for v in target)
        if len(target) != 3 or not all(map(math.isfinite, target)):
            raise ValueError(f'the target is x_v, y_v, z_v (finite), got {target}')
        self.rows, self.target = rows, target
        self.q = check_mapping(q_real_from_virtual)

    def position(self, t):
        """(position, velocity) of the virtual drone at ``t`` [s]."""
        rows = self.rows
        if t >= rows[-1][0]:
            return rows[-1][1:], (0.0, 0.0, 0.0)
        if t <= 0.0:
            return rows[0][1:], (0.0, 0.0, 0.0)
        k = max(i for i, row in enumerate(rows) if row[0] <= t)
        (t0, *a), (t1, *b) = rows[k], rows[k + 1]
        s = (t - t0) / (t1 - t0)
        shape = s ** 3 * (10 - 15 * s + 6 * s * s)
        rate = 30 * s * s * (1 - s) ** 2 / (t1 - t0)
        return (tuple(p + (q - p) * shape for p, q in zip(a, b)),
                tuple((q - p) * rate for p, q in zip(a, b)))

    def pose(self, t):
        """(position, velocity, attitude (w, x, y, z)) of the virtual drone at ``t`` [s]: its
        front (the body x axis, real frame) turned toward the target."""
        position, velocity = self.position(t)
        here, there = rotate(self.q, position), rotate(self.q, self.target)
        bearing = math.atan2(there[1] - here[1], there[0] - here[0])  # real frame
        return position, velocity, virtual_attitude(bearing, self.q)


# key -> (real-frame displacement in steps (x, y, z), turn in steps): ``./qt teleop``
KEYS = {'w': ((1, 0, 0), 0), 's': ((-1, 0, 0), 0), 'a': ((0, 1, 0), 0), 'd': ((0, -1, 0), 0),
        'r': ((0, 0, 1), 0), 'f': ((0, 0, -1), 0), 'q': ((0, 0, 0), 1), 'e': ((0, 0, 0), -1)}


class KeyboardOperator:
    """The virtual drone moved by keys (:data:`KEYS`, named in the real frame so that a person
    at the keyboard need not think in the virtual one), kept in the scene (4.40)."""

    def __init__(self, teleoperation, start, heading=0.0, step=0.1, turn=math.radians(10.0)):
        """``start``: the real position [m] to begin at; ``step`` [m] and ``turn`` [rad] per
        key press."""
        self.teleoperation, self.step, self.turn = teleoperation, step, turn
        q = conjugate(teleoperation.q)
        self.position, _ = teleoperation.bound(rotate(q, start))  # virtual
        self.heading = heading  # [rad] real

    def press(self, key):
        """Move or turn the virtual drone for ``key``; False for a key that does nothing."""
        if key not in KEYS:
            return False
        move, turn = KEYS[key]
        delta = rotate(conjugate(self.teleoperation.q), [m * self.step for m in move])
        self.position, _ = self.teleoperation.bound(
            tuple(p + d for p, d in zip(self.position, delta)))
        self.heading = math.remainder(self.heading + turn * self.turn, 2 * math.pi)
        return True

    def pose(self):
        """(virtual position [m], virtual attitude (w, x, y, z)) to publish."""
        return self.position, virtual_attitude(self.heading, self.teleoperation.q)
