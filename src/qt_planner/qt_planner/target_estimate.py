"""World-frame estimate of the ground target seen by the downward camera, and its prediction.

The tracker (qt_vision) gives the target's centroid in the image (4.21); the camera geometry
(:meth:`qt_common.camera.DownwardCamera.point_on_plane`) puts it on the target's plane
relative to the vehicle, and with the vehicle's odometry added that is a measured position of
the target in the world, filtered here by a constant-acceleration Kalman filter per horizontal
axis (white jerk of density ``jerk_noise``). The raw centroid is used, not the tracker's
pixel-space Kalman estimate: in the image the target's motion and the vehicle's are mixed, in
the world they are not, and the first frames' image rates (the filter starting from rest) would
start the target off at the vehicle's speed. A measurement more than ``gate`` standard
deviations from the prediction is refused (a false detection); ``max_refused`` refusals in a
row start the filter afresh from the measurement.
The target's heading and turn rate come from the filtered velocity v and acceleration a:

    psi = atan2(v_y, v_x),   omega = (v_x a_y - v_y a_x) / |v|^2        (|v| >= min_speed)

and the prediction (:class:`TurningTarget`) is a coordinated turn, speed and turn rate held,
so that the thesis's vector-field circles ((4.23)-(4.32)) are predicted as circles, not as
their tangents. This is not in the thesis: it lets the MPC replanner of section 4.1 follow a
target that is seen only through the camera (section 4.2's setting).

A target not seen for ``coast_time`` is predicted to stand where the coasting ended; seen again
after that, the filter starts afresh (its old velocity is stale).
"""
from dataclasses import dataclass
import math

import numpy as np

from qt_planner.paths import PathPoint


@dataclass(frozen=True)
class TargetEstimateParams:
    """Noise model and limits of :class:`TargetEstimator`."""

    position_noise: float = 0.02  # [m] std of a measured position (pixel noise, attitude)
    initial_speed: float = 1.0    # [m/s] std of the velocity when the filter starts
    jerk_noise: float = 0.5       # [m^2/s^5] density of the target's white jerk
    min_speed: float = 0.1        # [m/s] below it the heading is held and omega = 0
    max_speed: float = 3.0        # [m/s] bound on the predicted speed
    max_turn_rate: float = 2.0    # [rad/s] bound on the predicted omega
    coast_time: float = 1.0       # [s] the prediction runs on this long without the target
    gate: float = 5.0             # [std] a measurement further from the prediction is refused
    max_refused: int = 10         # refusals in a row that start the filter afresh

    def __post_init__(self):
        for name in ('position_noise', 'initial_speed', 'jerk_noise', 'min_speed', 'max_speed',
                     'max_turn_rate', 'coast_time', 'gate', 'max_refused'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'target estimate {name} = {value!r} must be a number > 0')


class TurningTarget:
    """The target predicted as a coordinated turn from its estimate at ``t0`` [s]: position
    (x, y) [m], velocity (x, y) [m/s], heading [rad] and turn rate omega [rad/s] held; ``z``
    [m] is the height the prediction is given at (the target's plane plus an offset).
    ``at(t)`` gives a :class:`qt_planner.paths.PathPoint`, so the MPC chases it like a path."""

    def __init__(self, t0, position, velocity, heading, turn_rate, z):
        self.t0 = float(t0)
        self.position = tuple(float(v) for v in position)
        self.velocity = tuple(float(v) for v in velocity)
        self.heading, self.turn_rate, self.z = float(heading), float(turn_rate), float(z)

    def at(self, t):
        tau = t - self.t0
        (x, y), (vx, vy), w = self.position, self.velocity, self.turn_rate
        c, s = math.cos(w * tau), math.sin(w * tau)
        if abs(w * tau) < 1e-9:
            dx, dy = vx * tau, vy * tau
        else:  # the integral of R(w s) v over [0, tau]
            dx = (s * vx - (1.0 - c) * vy) / w
            dy = ((1.0 - c) * vx + s * vy) / w
        velocity = (c * vx - s * vy, s * vx + c * vy)
        return PathPoint((x + dx, y + dy, self.z), (*velocity, 0.0),
                         (-w * velocity[1], w * velocity[0], 0.0),
                         self.heading + w * tau, w)


def _transition(dt):
    return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def _process_noise(dt, q):
    return q * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                         [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                         [dt ** 3 / 6, dt ** 2 / 2, dt]])


class TargetEstimator:
    """Kalman estimate of the target in the world from the camera's tracks (module docstring).

    Call :meth:`update` with the vehicle's state and each new track; :meth:`prediction` gives
    the :class:`TurningTarget` at any later time, or None before the target was first seen.
    """

    def __init__(self, camera, params=TargetEstimateParams(), heading=0.0):
        self.camera = camera
        self.params = params
        self.initial_heading = float(heading)  # [rad] until the target is seen moving
        self.reset()

    def reset(self):
        self.stamp = None        # [ns] of the last measurement taken
        self.x = None            # (2, 3): [position, velocity, acceleration] per axis
        self.p = None            # (2, 3, 3) covariances
        self.heading = self.initial_heading
        self.detections = 0      # measurements taken
        self.refused = 0         # measurements refused in a row

    @property
    def acquired(self):
        """True once the target was seen (and not reset)."""
        return self.stamp is not None

    def measure(self, state, track):
        """The target's measured (x, y) [m] in the world from the raw centroid, or None."""
        if not (track.detected and math.isfinite(track.raw_u) and math.isfinite(track.raw_v)):
            return None
        seen = self.camera.point_on_plane(state, (track.raw_u, track.raw_v), (0.0, 0.0))
        if seen is None:
            return None
        (dx, dy), _ = seen
        measured = (state.position[0] + dx, state.position[1] + dy)
        return measured if all(math.isfinite(v) for v in measured) else None

    def update(self, state, track):
        """Fold in one :class:`qt_common.camera.ImageTrack` seen from ``state`` (the vehicle at
        the image's time); True when it measured the target."""
        measured = self.measure(state, track)
        if measured is None:
            return False
        p = self.params
        if self.stamp is None or (track.stamp - self.stamp) * 1e-9 > p.coast_time:
            self._start(measured)
        else:
            dt = max(0.0, (track.stamp - self.stamp) * 1e-9)
            f, q = _transition(dt), _process_noise(dt, p.jerk_noise)
            x = self.x @ f.T
            cov = f @ self.p @ f.T + q
            innovation = np.asarray(measured) - x[:, 0]
            s = cov[:, 0, 0] + p.position_noise ** 2
            if not np.all(np.abs(innovation) <= p.gate * np.sqrt(s)):  # NaN: refused too
                self.refused += 1
                if self.refused < p.max_refused:
                    return False
                self._start(measured)
            else:
                gain = cov[:, :, 0] / s[:, None]
                self.x = x + gain * innovation[:, None]
                self.p = cov - gain[:, :, None] * cov[:, None, 0, :]
                self.refused = 0
        self.stamp = track.stamp
        self.detections += 1
        speed = math.hypot(self.x[0, 1], self.x[1, 1])
        if speed >= p.min_speed:
            self.heading = math.atan2(self.x[1, 1], self.x[0, 1])
        return True

    def _start(self, position):
        p = self.params
        self.x = np.array([[position[0], 0.0, 0.0], [position[1], 0.0, 0.0]])
        self.p = np.array([np.diag([p.position_noise ** 2, p.initial_speed ** 2, 1.0])] * 2)
        self.refused = 0

    def turn_rate(self):
        """omega [rad/s] of the estimate (0 below min_speed), bounded by max_turn_rate."""
        (_, vx, ax), (_, vy, ay) = self.x
        speed2 = vx * vx + vy * vy
        if speed2 < self.params.min_speed ** 2:
            return 0.0
        bound = self.params.max_turn_rate
        return max(-bound, min(bound, (vx * ay - vy * ax) / speed2))

    def prediction(self, stamp, offset=(0.0, 0.0, 0.0)):
        """The :class:`TurningTarget` to plan on at ``stamp`` [ns], shifted by ``offset`` [m]
        from the target's top (None before the first detection). Up to coast_time after the
        last measurement it turns on over the whole horizon (a prediction ahead of a target
        seen a moment ago); later, the target stands where the coasting ended."""
        if self.stamp is None:
            return None
        t0 = self.stamp * 1e-9
        z = self.camera.target_height + offset[2]
        position = (self.x[0, 0] + offset[0], self.x[1, 0] + offset[1])
        velocity = self.x[:, 1]
        speed = math.hypot(*velocity)
        if speed > self.params.max_speed:
            velocity = velocity * (self.params.max_speed / speed)
        turning = TurningTarget(t0, position, velocity, self.heading, self.turn_rate(), z)
        coast_end = t0 + self.params.coast_time
        if stamp * 1e-9 <= coast_end:
            return turning
        end = turning.at(coast_end)
        return TurningTarget(coast_end, end.position[:2], (0.0, 0.0), end.yaw, 0.0, z)
