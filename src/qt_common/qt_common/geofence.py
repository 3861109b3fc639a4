"""The geofence of thesis (4.40): a box x_b1 <= x <= x_b2, y_b1 <= y <= y_b2, z_b1 <= z <= z_b2
in map [m]. Pure core, shared by the reference generators (which clamp their set-points into
it) and the supervisor (which lands a vehicle that left it).
"""
import math


class Geofence:
    """An axis-aligned box [m]: ``low`` = (x_b1, y_b1, z_b1), ``high`` = (x_b2, y_b2, z_b2)."""

    def __init__(self, low, high):
        low, high = tuple(float(v) for v in low), tuple(float(v) for v in high)
        if len(low) != 3 or len(high) != 3 or not all(map(math.isfinite, low + high)):
            raise ValueError(f'a geofence needs three finite lower and upper bounds [m], '
                             f'got {low} and {high}')
        if not all(a < b for a, b in zip(low, high)):
            raise ValueError(f'geofence lower bounds {low} must be below the upper {high}')
        self.low, self.high = low, high

    @classmethod
    def from_flat(cls, values):
        """From [x_b1, y_b1, z_b1, x_b2, y_b2, z_b2]; None for an empty list (no fence)."""
        values = list(values)
        if not values:
            return None
        if len(values) != 6:
            raise ValueError(f'a geofence is [x1, y1, z1, x2, y2, z2] [m], got {values}')
        return cls(values[:3], values[3:])

    def clamp(self, position):
        """(the nearest point of the box to ``position``, whether it was outside) (4.40)."""
        clamped = tuple(min(max(p, a), b) for p, a, b in zip(position, self.low, self.high))
        return clamped, clamped != tuple(position)

    def distance_outside(self, position):
        """How far [m] ``position`` lies outside the box (0 inside or on it)."""
        clamped, _ = self.clamp(position)
        return math.dist(clamped, position)


class ClampedSetpoints:
    """Set-points clamped into a geofence, saying where an excursion begins and ends (so that a
    node logs it once per excursion, not once per step)."""

    def __init__(self, fence):
        self.fence = fence
        self.outside = False

    def clamp(self, position):
        """(the clamped position, 'left' | 'back' | None: this set-point begins or ends an
        excursion out of the fence)."""
        clamped, outside = self.fence.clamp(position)
        change = None
        if outside != self.outside:
            change = 'left' if outside else 'back'
            self.outside = outside
        return clamped, change


def excursion_message(change, stamp, wanted, clamped):
    """What a node logs when a set-point excursion begins or ends (``change`` from
    :meth:`ClampedSetpoints.clamp`), or None."""
    if change == 'left':
        return (f't = {stamp / 1e9:.3f} s: set-point {tuple(round(v, 3) for v in wanted)} is '
                f'outside the geofence: clamped to {tuple(round(v, 3) for v in clamped)}')
    if change == 'back':
        return f't = {stamp / 1e9:.3f} s: set-points inside the geofence again'
    return None
