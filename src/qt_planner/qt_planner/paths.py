"""Reference paths of the thesis's experiments: where the vehicle should be at time t.

Each path gives a :class:`PathPoint` (position, velocity, acceleration, yaw, yaw rate, jerk) at any
time t [s], from analytic derivatives (no finite differences). Before its ``start`` a path
holds its first point (zero velocity). Paths are read from plain dictionaries
(:func:`path_from_config`), the form a scenario's YAML gives:

* ``circle`` (section 3.2.1): radius ``radius`` around ``center`` in the horizontal plane at the
  centre's height, angular speed ``omega``, starting at angle ``phase``; with ``yaw: tangent``
  psi_d is the direction of the velocity, psi_d = phase + omega tau + pi/2 (sign of omega),
  unwrapped: more than one turn keeps growing (the laws wrap the heading error).
* ``helix`` about the world x axis, the thesis's x = t, y = a sin t, z = a cos t
  (sections 5.4.2 and 5.3): p = origin + (speed tau, a sin(omega tau), a cos(omega tau) - a),
  so that p(0) = origin; the heading is held at ``yaw``.
* ``vertical_helix`` (section 4.1.1): a circle of radius ``radius`` about the vertical line
  through ``center`` starting at angle ``phase`` (the start point is center + a (cos, sin)),
  while the height follows the piecewise-linear profile ``heights`` [[t, z], ...]
  (ascending then descending); the heading is held at ``yaw``.
"""
from collections import namedtuple
import bisect
import math

PathPoint = namedtuple('PathPoint', [
    'position',      # [m] (x, y, z) in map
    'velocity',      # [m/s]
    'acceleration',  # [m/s^2]
    'yaw',           # [rad]
    'yaw_rate',      # [rad/s]
    'jerk',          # [m/s^3]
], defaults=((0.0, 0.0, 0.0),))


def _finite(name, value, size=None):
    values = [value] if size is None else list(value)
    if (size is not None and len(values) != size) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in values):
        wanted = 'a finite number' if size is None else f'{size} finite numbers'
        raise ValueError(f'path {name} = {value!r} must be {wanted}')
    return float(value) if size is None else tuple(float(v) for v in values)


class Path:
    """A path that starts at ``start`` [s]; subclasses give :meth:`_at` for tau >= 0."""

    def __init__(self, start=0.0):
        self.start = _finite('start', start)
        if self.start < 0:
            raise ValueError(f'path start = {start} must be >= 0')

    def at(self, t):
        """The :class:`PathPoint` at time ``t`` [s] (the first point, at rest, before start)."""
        tau = t - self.start
        if tau >= 0:
            return self._at(tau)
        first = self._at(0.0)
        return PathPoint(first.position, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), first.yaw, 0.0)


class Circle(Path):
    """Circle of section 3.2.1 in the horizontal plane, psi_d along the path or fixed."""

    def __init__(self, center, radius, omega, phase=0.0, yaw='tangent', start=0.0):
        super().__init__(start)
        self.center = _finite('center', center, 3)
        self.radius = _finite('radius', radius)
        self.omega = _finite('omega', omega)
        self.phase = _finite('phase', phase)
        if not self.radius > 0 or self.omega == 0:
            raise ValueError(f'circle radius {radius} must be > 0 and omega {omega} non-zero')
        self.tangent = yaw == 'tangent'
        self.yaw = 0.0 if self.tangent else _finite('yaw', yaw)

    def _at(self, tau):
        a, w, angle = self.radius, self.omega, self.phase + self.omega * tau
        c, s = math.cos(angle), math.sin(angle)
        cx, cy, cz = self.center
        position = (cx + a * c, cy + a * s, cz)
        velocity = (-a * w * s, a * w * c, 0.0)
        acceleration = (-a * w * w * c, -a * w * w * s, 0.0)
        jerk = (a * w ** 3 * s, -a * w ** 3 * c, 0.0)
        if self.tangent:
            yaw = angle + math.copysign(math.pi / 2, w)
            return PathPoint(position, velocity, acceleration, yaw, w, jerk)
        return PathPoint(position, velocity, acceleration, self.yaw, 0.0, jerk)


class Helix(Path):
    """The thesis's helix about the x axis: x = t, y = a sin t, z = a cos t, from ``origin``."""

    def __init__(self, origin, radius, omega=1.0, speed=1.0, yaw=0.0, start=0.0):
        super().__init__(start)
        self.origin = _finite('origin', origin, 3)
        self.radius = _finite('radius', radius)
        self.omega = _finite('omega', omega)
        self.speed = _finite('speed', speed)
        self.yaw = _finite('yaw', yaw)
        if not self.radius > 0:
            raise ValueError(f'helix radius {radius} must be > 0')

    def _at(self, tau):
        a, w, angle = self.radius, self.omega, self.omega * tau
        c, s = math.cos(angle), math.sin(angle)
        x0, y0, z0 = self.origin
        position = (x0 + self.speed * tau, y0 + a * s, z0 + a * c - a)
        velocity = (self.speed, a * w * c, -a * w * s)
        acceleration = (0.0, -a * w * w * s, -a * w * w * c)
        jerk = (0.0, -a * w ** 3 * c, a * w ** 3 * s)
        return PathPoint(position, velocity, acceleration, self.yaw, 0.0, jerk)


class VerticalHelix(Path):
    """Circle about a vertical axis while the height follows a piecewise-linear profile."""

    def __init__(self, center, radius, omega, heights, phase=0.0, yaw=0.0, start=0.0):
        super().__init__(start)
        self.center = _finite('center', center, 2)
        self.radius = _finite('radius', radius)
        self.omega = _finite('omega', omega)
        self.phase = _finite('phase', phase)
        self.yaw = _finite('yaw', yaw)
        if not self.radius > 0:
            raise ValueError(f'vertical_helix radius {radius} must be > 0')
        rows = [_finite('heights row', row, 2) for row in heights]
        times = [row[0] for row in rows]
        if not rows or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f'vertical_helix heights times {times} must start at 0 (the '
                             'path start) and increase')
        self.times, self.heights = times, [row[1] for row in rows]

    def _height(self, tau):
        i = bisect.bisect_right(self.times, tau) - 1
        if i >= len(self.times) - 1:
            return self.heights[-1], 0.0
        rate = (self.heights[i + 1] - self.heights[i]) / (self.times[i + 1] - self.times[i])
        return self.heights[i] + rate * (tau - self.times[i]), rate

    def _at(self, tau):
        a, w, angle = self.radius, self.omega, self.phase + self.omega * tau
        c, s = math.cos(angle), math.sin(angle)
        z, vz = self._height(tau)
        position = (self.center[0] + a * c, self.center[1] + a * s, z)
        velocity = (-a * w * s, a * w * c, vz)
        acceleration = (-a * w * w * c, -a * w * w * s, 0.0)
        jerk = (a * w ** 3 * s, -a * w ** 3 * c, 0.0)
        return PathPoint(position, velocity, acceleration, self.yaw, 0.0, jerk)


KINDS = {'circle': Circle, 'helix': Helix, 'vertical_helix': VerticalHelix}


def path_from_config(config):
    """A path from ``{kind: circle|helix|vertical_helix, <its arguments>}``; ValueError if bad."""
    if not isinstance(config, dict) or config.get('kind') not in KINDS:
        raise ValueError(f'a path needs kind: one of {sorted(KINDS)}, got {config!r}')
    arguments = {k: v for k, v in config.items() if k != 'kind'}
    try:
        return KINDS[config['kind']](**arguments)
    except TypeError as error:
        raise ValueError(f'path {config["kind"]}: {error}')
