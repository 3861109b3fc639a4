"""Controlled descent: the allocator's own wrench when the controller has gone silent.

Pure core (no rclpy). :func:`descent_wrench` maps the measured state to a wrench
[u1 (N), tau_x, tau_y, tau_z (N m)] that

* levels the vehicle: a PD loop on the tilt (the angle between body z and world z, about the
  axis that rotates body z back up) and on the roll and pitch rates; yaw is not held, only its
  rate is damped;
* descends at ``speed`` [m/s] with a proportional loop on the vertical speed around the hover
  thrust m g (divided by cos(tilt), the cosine floored at ``min_cos_tilt``, so a tilted vehicle
  does not sink faster); within ``flare_height`` [m] of the ground the wanted sink rate falls
  linearly toward ``touchdown_speed`` [m/s], so the touchdown is gentle;
* says ``landed`` once z < ``landed_height`` and |vz| < ``landed_speed``: the caller then
  stops the motors (and should keep them stopped).

There is no horizontal position hold: the vehicle keeps whatever horizontal velocity it had,
slowed by drag, because the controller that knew the reference is gone; the descent only has
to be level and slow. The loops are stateless (no integrator, no derivative of the speed), so
the function needs nothing but the current state; the vertical speed settles within a few
cm/s of ``speed`` (drag and model error against a gain of ``vertical_gain``).

Gains are angular accelerations and vertical accelerations (the inertia and mass of the
vehicle multiply them), so they carry over to other vehicles of similar size.
"""
from collections import namedtuple
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, rotation_matrix
from qt_control.law import Override


@dataclass(frozen=True)
class DescentGains:
    speed: float = 0.5             # [m/s] sink rate of the descent
    touchdown_speed: float = 0.2   # [m/s] sink rate reached at the ground (flare)
    flare_height: float = 0.4      # [m] height below which the sink rate falls to touchdown
    vertical_gain: float = 6.0     # [1/s] vertical acceleration per m/s of speed error
    attitude_kp: float = 144.0     # [1/s^2] angular acceleration per rad of tilt (wn 12 rad/s)
    attitude_kd: float = 21.6      # [1/s] per rad/s of roll / pitch rate (damping 0.9)
    yaw_rate_kd: float = 5.0       # [1/s] per rad/s of yaw rate
    min_cos_tilt: float = 0.7      # floor of the thrust's tilt compensation
    max_thrust_ratio: float = 1.6  # largest thrust, in units of m g
    landed_height: float = 0.03    # [m] below this height ...
    landed_speed: float = 0.1      # [m/s] ... and slower than this vertically: landed

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'descent gain {name} = {value!r} must be a finite number >= 0')
        if not 0 < self.min_cos_tilt <= 1:
            raise ValueError(f'min_cos_tilt = {self.min_cos_tilt} must be in (0, 1]')


Descent = namedtuple('Descent', [
    'wrench',        # [N, N m, N m, N m] thrust and body torques; zeros once landed
    'landed',        # True: on the ground, stop the motors
    'speed_wanted',  # [m/s] the vertical speed the loop asks for (negative: down)
    'tilt',          # [rad] current tilt
])


def sink_rate(height, gains):
    """Wanted sink rate [m/s, > 0] at ``height`` [m]: ``speed``, slowed in the flare."""
    if gains.flare_height <= 0 or height >= gains.flare_height:
        return gains.speed
    fraction = max(0.0, height) / gains.flare_height
    slow = min(gains.touchdown_speed, gains.speed)
    return slow + (gains.speed - slow) * fraction


def descent_wrench(state, vehicle, gains=DescentGains()):
    """The :class:`Descent` for ``state`` (a qt_common.state.VehicleState) of ``vehicle``.

    Every number of the result is finite for a finite state; a non-finite state gives the
    level hover-minus wrench m g (1 - 0.1) with zero torques (a blind, slow sink).
    """
    values = (*state.position, *state.velocity, *state.quaternion, *state.angular_velocity)
    weight = vehicle.mass * GRAVITY
    if not all(math.isfinite(v) for v in values):
        return Descent((0.9 * weight, 0.0, 0.0, 0.0), False, -gains.speed, math.nan)
    z, vz = state.position[2], state.velocity[2]
    if z < gains.landed_height and abs(vz) < gains.landed_speed:
        return Descent((0.0, 0.0, 0.0, 0.0), True, 0.0, _tilt(state.quaternion)[0])
    tilt, (torque_x, torque_y, torque_z) = level_torques(state.quaternion,
                                                         state.angular_velocity, vehicle, gains)
    wanted = -sink_rate(z, gains)
    accel = gains.vertical_gain * (wanted - vz)
    cos_tilt = max(gains.min_cos_tilt, math.cos(tilt))
    thrust = vehicle.mass * (GRAVITY + accel) / cos_tilt
    thrust = min(gains.max_thrust_ratio * weight, max(0.0, thrust))
    return Descent((thrust, torque_x, torque_y, torque_z), False, wanted, tilt)


def level_torques(quaternion, angular_velocity, vehicle, gains):
    """(tilt [rad], torques [N m]) of the PD loop that levels the vehicle: on the tilt about
    the axis that rotates body z back up, on the roll and pitch rates; the yaw rate damped."""
    tilt, axis_x, axis_y = _tilt(quaternion)
    p, q, r = angular_velocity
    ixx, iyy, izz = vehicle.inertia
    return tilt, (ixx * (gains.attitude_kp * tilt * axis_x - gains.attitude_kd * p),
                  iyy * (gains.attitude_kp * tilt * axis_y - gains.attitude_kd * q),
                  izz * (-gains.yaw_rate_kd * r))


class ImuDescent:
    """A descent without position (odom lost), on the IMU alone, as PX4 lands without a
    position estimate: level (:func:`level_torques` on the IMU's attitude and rates) and a
    vertical speed loop on the speed integrated from the specific force (rotated to the world
    with the IMU's attitude, gravity removed; it drifts with the accelerometer's bias). Landed
    once that speed, after it reached half the sink ``speed`` (the vehicle was descending),
    came back to about zero (the impact stops it) with the rates near zero for ``hold``
    seconds, after at least ``min_descent`` seconds: the caller then stops the motors. Also
    landed, on the same conditions of time, sinking and rates, when the ground carries the
    vehicle: the measured specific force stays within ``ground_force`` of g while the thrust
    commanded is at least ``ground_margin`` [m/s^2 per unit mass] below the weight (in the air
    that thrust would sink it). This catches a touchdown whose impact the integrated speed
    missed (IMU samples lost at the impact in real time left it at +0.27 m/s: the motors went
    on at 65 % of hover on the ground). A vehicle that never sank (its commands were not
    applied, as on an overloaded machine in real time) is not taken for landed.
    """

    def __init__(self, vehicle, speed=0.3, gains=DescentGains(), still_speed=0.1,
                 still_rate=0.3, hold=0.5, min_descent=1.0, ground_force=0.5,
                 ground_margin=2.5):
        self.vehicle, self.speed, self.gains = vehicle, speed, gains
        self.still_speed, self.still_rate = still_speed, still_rate
        self.hold, self.min_descent = hold, min_descent
        self.ground_force, self.ground_margin = ground_force, ground_margin
        self.vertical_speed = 0.0   # [m/s] integrated since the descent began (from hover)
        self.landed = False
        self._sank = False          # the speed reached half the sink speed at least once
        self._thrust = vehicle.mass * GRAVITY  # [N] the thrust of the last command
        self._elapsed = self._still = 0.0

    def update(self, dt, quaternion, specific_force, angular_velocity):
        """One IMU sample ``dt`` [s] after the last: the wrench (u1 [N], tau [N m])."""
        R = rotation_matrix(quaternion)
        vertical = sum(R[2][i] * specific_force[i] for i in range(3)) - GRAVITY
        self.vertical_speed += vertical * dt
        self._elapsed += dt
        self._sank = self._sank or self.vertical_speed < -0.5 * self.speed
        force = math.sqrt(sum(f * f for f in specific_force))
        carried = (abs(force - GRAVITY) < self.ground_force and
                   self._thrust / self.vehicle.mass < GRAVITY - self.ground_margin)
        still = (self._sank and (abs(self.vertical_speed) < self.still_speed or carried)
                 and max(abs(w) for w in angular_velocity) < self.still_rate)
        self._still = self._still + dt if still else 0.0
        if self._elapsed > self.min_descent and self._still >= self.hold:
            self.landed = True
        if self.landed:
            return (0.0, 0.0, 0.0, 0.0)
        gains, mass = self.gains, self.vehicle.mass
        tilt, torques = level_torques(quaternion, angular_velocity, self.vehicle, gains)
        accel = gains.vertical_gain * (-self.speed - self.vertical_speed)
        thrust = mass * (GRAVITY + accel) / max(gains.min_cos_tilt, math.cos(tilt))
        thrust = min(gains.max_thrust_ratio * mass * GRAVITY, max(0.0, thrust))
        self._thrust = thrust
        return (thrust, *torques)


def _tilt(quaternion):
    """(tilt [rad], unit axis x, y in the body frame that rotates body z back to world z)."""
    R = rotation_matrix(quaternion)
    gx, gy, gz = R[2][0], R[2][1], R[2][2]   # world z in the body frame (R^T e3)
    # body z x (R^T e3) = (-gy, gx, 0): the rotation axis from body z toward world z
    ax, ay = -gy, gx
    norm = math.hypot(ax, ay)
    tilt = math.atan2(norm, gz)
    if norm < 1e-12:
        # level (no axis needed) or upside down (any horizontal axis will do)
        return tilt, (1.0 if gz < 0 else 0.0), 0.0
    return tilt, ax / norm, ay / norm


def landing_override(start, position, velocity, gains=DescentGains()):
    """The :class:`qt_control.law.Override` a control law flies to land straight down over
    ``start``'s x, y [m] (the controller's landing once its reference is lost).

    The set-point's height follows the measured ``position`` and its vertical feed-forward is
    -:func:`sink_rate`, so the law tracks the sink rate of the descent above (``speed``, then
    the flare to ``touchdown_speed``) instead of a ramp it would lag; the motors stop once
    z < ``landed_height`` and |vz| < ``landed_speed``.
    """
    z, vz = position[2], velocity[2]
    landed = z < gains.landed_height and abs(vz) < gains.landed_speed
    sink = 0.0 if landed else sink_rate(z, gains)
    return Override((start[0], start[1], z), (0.0, 0.0, -sink), False, 0.0, landed)
