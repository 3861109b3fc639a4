"""Classical altitude and yaw control of the thesis, (3.1)-(3.6), and the Euler-angle error state
shared by the chapter 3 laws (backstepping, nested saturation) that use it for z and psi.

Altitude, (3.1) with tracking terms (ERRATA, Chapter 3, "(3.1) fine; for tracking add z''_d
and z'_d"):

.. math:: u_1 = \\frac{m (g + r_1)}{\\cos\\theta \\cos\\phi}, \\quad
          r_1 = \\ddot z_d - k_1 (z - z_d) - k_2 (\\dot z - \\dot z_d)

so that z'' = r1 exactly on the rigid body (2.16): the vertical loop is linear.

Horizontal chain, (3.2)/(3.3) re-derived for our frame (REP-103, R e3 of (2.8), not the
R^T e3 of (2.12)) and with the ERRATA fix "(r1 + m g)" -> m (r1 + g). At psi = 0:

.. math:: \\ddot x = (g + r_1) \\tan\\theta, \\qquad
          \\ddot y = -(g + r_1) \\frac{\\tan\\phi}{\\cos\\theta}

(the thesis prints x'' = -(r1 + mg) tan(theta)/(m cos phi), y'' = (r1 + mg) tan(phi)/m: the signs
of the opposite chain and the cosine on the other axis). Near z = z_d this is (3.5) with the
chain signs ``CHAIN_SIGN_X`` = +1 (x'' = +g tan(theta)) and ``CHAIN_SIGN_Y`` = -1
(y'' = -g tan(phi)); the thesis's (3.5)/(3.6)/(3.13) have s_x = -1, s_y = +1. Every horizontal
law of :mod:`qt_control.backstepping` and :mod:`qt_control.nested_saturation` is written for a
generic chain p'' = s g tan(a), a'' = tau~, and called with these signs.

Yaw, the torque below (3.6) with tracking terms:

.. math:: \\tilde\\tau_\\psi = -a_{\\psi 1} (\\dot\\psi - \\dot\\psi_d)
          - a_{\\psi 2} (\\psi - \\psi_d)

with psi - psi_d wrapped to [-pi, pi) (the short way round); psi''_d is not in the Reference
and is taken as 0.

Angular accelerations to torques: the thesis designs on (2.12) with J = I, eta'' = tau~. We
apply tau = diag(J) tau~ (tau~ taken as the body angular acceleration, which equals eta'' up to
second-order terms near hover) and feed the laws the exact Euler rates eta' = W^-1 Omega of the
ZYX angles. Keeping tau = J tau~ linear in tau~ is what makes a bound on tau~ (nested
saturation) a bound on the torque.

Horizontal errors are taken in the reference heading's frame (as
:class:`qt_control.linear_feedback.LinearFeedback` does), so that each law is the thesis's
psi = 0 law at any constant reference yaw.
"""
from collections import namedtuple
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, euler_from_quaternion, euler_rates
from qt_common.conventions import quaternion_from_euler
from qt_control.law import ControlOutput
from qt_control.linear_feedback import wrap_angle

CHAIN_SIGN_X = +1  # [1] x'' = +g tan(theta) in REP-103 (the thesis's (3.5) has -1)
CHAIN_SIGN_Y = -1  # [1] y'' = -g tan(phi) in REP-103 (the thesis's (3.5) has +1)

# (3.1) divides by cos(theta) cos(phi), infinite at 90 degrees of tilt. The tilt compensation
# stops at cos(theta) cos(phi) = 0.5 (60 degrees for a tilt about one axis): beyond it the thrust
# stays at 2 m (g + r1), the full thrust of a vehicle with a thrust-to-weight ratio of 2. This
# guard is ours, not the thesis's; it keeps u1 finite for every attitude.
MIN_TILT_COSINE = 0.5  # [1]

EulerErrors = namedtuple('EulerErrors', [
    'x', 'y', 'z',          # [m] position - reference, x and y in the reference heading's frame
    'vx', 'vy', 'vz',       # [m/s] velocity - reference velocity, same frame
    'ax_ref', 'ay_ref', 'az_ref',  # [m/s^2] reference acceleration, same frame
    'roll', 'pitch',        # [rad] ZYX roll phi and pitch theta of the state
    'yaw',                  # [rad] psi - psi_d wrapped to [-pi, pi)
    'roll_rate', 'pitch_rate',  # [rad/s] Euler rates phi', theta'
    'yaw_rate',             # [rad/s] psi' - psi'_d
    'yaw_ref',              # [rad] psi_d
])


def euler_errors(state, reference):
    """The :class:`EulerErrors` of ``state`` (a VehicleState) to ``reference`` (a Reference)."""
    roll, pitch, yaw = euler_from_quaternion(state.quaternion)
    roll_rate, pitch_rate, yaw_rate = euler_rates((roll, pitch), state.angular_velocity)
    c, s = math.cos(reference.yaw), math.sin(reference.yaw)
    (px, py, pz), (rx, ry, rz) = state.position, reference.position
    (vx, vy, vz), (wx, wy, wz) = state.velocity, reference.velocity
    ax, ay, az = reference.acceleration
    ex, ey, evx, evy = px - rx, py - ry, vx - wx, vy - wy
    return EulerErrors(c * ex + s * ey, -s * ex + c * ey, pz - rz,
                       c * evx + s * evy, -s * evx + c * evy, vz - wz,
                       c * ax + s * ay, -s * ax + c * ay, az,
                       roll, pitch, wrap_angle(yaw - reference.yaw),
                       roll_rate, pitch_rate, yaw_rate - reference.yaw_rate, reference.yaw)


def chain_acceleration(vertical_acceleration, roll, pitch):
    """Horizontal acceleration (x'', y'') [m/s^2] under (3.1) at psi = 0: (3.2)/(3.3) for REP-103.

    ``vertical_acceleration`` is r1 [m/s^2] of (3.1). x'' = (g + r1) tan(theta),
    y'' = -(g + r1) tan(phi) / cos(theta).
    """
    g = GRAVITY + vertical_acceleration
    return g * math.tan(pitch), -g * math.tan(roll) / math.cos(pitch)


def altitude_thrust(mass, gains, e):
    """u1 [N] of (3.1) with tracking terms, for :class:`EulerErrors` ``e`` and ``mass`` [kg].

    r1 = z''_d - k1 (z - z_d) - k2 (z' - z'_d), u1 = m (g + r1) / max(cos(theta) cos(phi), 0.5).
    """
    k1, k2 = gains.z
    r1 = e.az_ref - k1 * e.z - k2 * e.vz
    tilt_cosine = max(math.cos(e.pitch) * math.cos(e.roll), MIN_TILT_COSINE)
    return mass * (GRAVITY + r1) / tilt_cosine


def yaw_acceleration(gains, e):
    """tau~_psi [rad/s^2] below (3.6), with tracking terms.

    -a_psi1 (psi' - psi'_d) - a_psi2 (psi - psi_d), the yaw error wrapped (``e.yaw``).
    """
    proportional, derivative = gains.yaw
    return -derivative * e.yaw_rate - proportional * e.yaw


def check_pairs(law, **pairs):
    """ValueError unless every named gain is a pair of finite numbers > 0."""
    for name, pair in pairs.items():
        values = tuple(pair)
        if len(values) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0
                                       for v in values):
            raise ValueError(f'{law} gains {name} = {pair!r} must be two finite numbers > 0 '
                             f'(proportional, derivative)')


@dataclass(frozen=True)
class ClassicalGains:
    """Gains of (3.1) and of the yaw torque below (3.6), (proportional, derivative) pairs.

    Table 3.1 gives none of them (only the horizontal gains of each law). The defaults are the
    z and yaw gains of the ``linear_feedback`` preset, so that the chapter 3 laws and the
    baseline compare on the same vertical and heading loops: z'' = -4 e_z - 3.2 e_z'
    (poles -1.6 +- 1.2i, no overshoot beyond 2 %), psi'' = -9 e_psi - 6 e_psi' (double pole -3).
    """

    z: tuple = (4.0, 3.2)    # (k1 [1/s^2], k2 [1/s]) of r1 in (3.1)
    yaw: tuple = (9.0, 6.0)  # (a_psi2 [1/s^2], a_psi1 [1/s])

    def check(self):
        check_pairs('classical', z=self.z, yaw=self.yaw)


class ClassicalAltitudeYaw:
    """Altitude (3.1) and yaw control below (3.6): the part of the chapter 3 laws they share.

    Not a complete law on its own: :meth:`update` gives zero roll and pitch torque (nothing
    levels the vehicle); the horizontal laws add theirs.
    """

    name = 'classical_altitude_yaw'

    def __init__(self, vehicle, gains=ClassicalGains()):
        gains.check()
        self.mass = vehicle.mass
        self.inertia_z = vehicle.inertia[2]
        self.gains = gains

    def thrust(self, e):
        """u1 [N] of (3.1) for the :class:`EulerErrors` ``e``."""
        return altitude_thrust(self.mass, self.gains, e)

    def yaw_torque(self, e):
        """tau_z = J_z tau~_psi [N m] for the :class:`EulerErrors` ``e``."""
        return self.inertia_z * yaw_acceleration(self.gains, e)

    def update(self, state, reference):
        """Thrust and yaw torque of ``state`` to ``reference``; roll and pitch torque 0."""
        e = euler_errors(state, reference)
        return ControlOutput(self.thrust(e), (0.0, 0.0, self.yaw_torque(e)),
                             quaternion_from_euler(0.0, 0.0, reference.yaw))


class ChainLaw:
    """The shape the Euler-angle laws share: (3.1) on z, the yaw law, one chain law on x and y.

    A subclass sets ``name`` and the two functions of its chain law,
    ``chain_acceleration(params, sign, e_p, e_v, acc_ref, angle, rate)`` [rad/s^2] and
    ``chain_angle(params, sign, e_p, e_v, acc_ref)`` [rad] (the tilt it asks for), and gives
    its per-chain parameters for the (x, theta) and (y, phi) chains (from gains it has
    checked) to ``__init__``.
    """

    def __init__(self, vehicle, gains, x_params, y_params):
        self.gains = gains
        self.classical = ClassicalAltitudeYaw(vehicle, ClassicalGains(gains.z, gains.yaw))
        self.inertia = vehicle.inertia
        self.x_params, self.y_params = x_params, y_params

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): memoryless, nothing to set."""

    def update(self, state, reference):
        """u1 by (3.1), tau = J (tau~_phi, tau~_theta, tau~_psi) with the chain law on x, y."""
        e = euler_errors(state, reference)
        pitch_acc = self.chain_acceleration(self.x_params, CHAIN_SIGN_X, e.x, e.vx, e.ax_ref,
                                            e.pitch, e.pitch_rate)
        roll_acc = self.chain_acceleration(self.y_params, CHAIN_SIGN_Y, e.y, e.vy, e.ay_ref,
                                           e.roll, e.roll_rate)
        jx, jy, _ = self.inertia
        desired = quaternion_from_euler(
            self.chain_angle(self.y_params, CHAIN_SIGN_Y, e.y, e.vy, e.ay_ref),
            self.chain_angle(self.x_params, CHAIN_SIGN_X, e.x, e.vx, e.ax_ref),
            e.yaw_ref)
        return ControlOutput(self.classical.thrust(e),
                             (jx * roll_acc, jy * pitch_acc, self.classical.yaw_torque(e)),
                             desired)
