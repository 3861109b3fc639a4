"""Virtual fully actuated hyperbolic bounded control (HSC) of the thesis, section 3.1.4.

Translation, (3.39)-(3.48): the virtual input

    U = m (-sigma1(K1 p1 + K2 p2) - sigma2(K2 p2) + g e3 + a_d)        (3.48)

with sigma_i(s) = sigma_bar_i tanh(s) per axis, p1 = xi - xi_d, p2 = xi' - xi_d' (3.46), is the
thrust vector u1 R_d e3 (3.39); u1 = |U| (3.44). ERRATA (3.39)/(3.40): R_d(1,1) is
C_theta C_psi and the model is m xi'' = u1 R e3 - m g e3 (not (2.12)).

Desired angles, (3.42)/(3.43) as corrected in ERRATA for REP-103: with U_b = Rz(psi_d)^T U,
theta_d = atan2(U_bx, U_bz) and phi_d = atan2(-U_by, sqrt(U_bx^2 + U_bz^2)). Their rates are
(3.76) with phi_d' negated, U' the corrected derivative of ERRATA, p2' (and p2'' for the
angle accelerations) from the model xi'' = u1 R e3 / m - g e3.

Frames of the saturations (a change, written down): the x-y saturations act in the heading
frame of psi_d (p1, p2 and a_d rotated by Rz(psi_d)^T). At psi_d = 0, the thesis's only case
("psi_d = 0" before (3.42)), this is (3.48) exactly; at any other heading it keeps the bounds
below exact. The feed-forward a_d = xi_d'' is clamped per axis to +-max_reference_acceleration
(ERRATA: "add max |xi_d''| to each bound"), so the bounds hold for every state *and* every
reference. The reference carries no jerk: xi_d''' = 0 in U'.

Bound conditions, (3.60)-(3.72) as corrected in ERRATA, with a = max_reference_acceleration:

    sigma13 + sigma23 + a < g                                                    (3.61)
    (s11 + s21 + a)^2 + (s12 + s22 + a)^2 + (s13 + s23 + g + a)^2 <= (u1_max/m)^2 (3.62)
    tan(theta_bar_d) >= (s11 + s21 + a) / (g - s13 - s23 - a)                     (3.63)
    tan(phi_bar_d)   >= (s12 + s22 + a) / (g - s13 - s23 - a)                     (3.72)

(s_ij = sigma_bar_ij: i the function, j the axis). Then |theta_d| <= theta_bar_d,
|phi_d| <= phi_bar_d and u1 <= u1_max for every state: |U_bx| <= m (s11 + s21 + a) and
U_bz >= m (g - s13 - s23 - a) > 0; for the roll, sqrt(U_bx^2 + U_bz^2) >= U_bz. The thesis's
own chain (3.64)-(3.72) goes the wrong way (it bounds the denominator from above).
Stability (3.57), applied per axis (the closed loop (3.47)-(3.48) is decoupled for diagonal
K1, K2): 2 k1_j > nu_j k2_j^2 with nu_j = sigma_bar_2j (tanh(k x) <= k x). Read across axes as
printed, 2 lambda_min(K2) > lambda_max(K2) would refuse Table 3.1's own K2 = diag(3, 0.55) (in
the reading below) and ours; the per-axis form is what the proof needs.

Attitude, (3.74)-(3.75) with the J eta_d'' feed-forward of ERRATA:
eta'' = eta_d'' - K1_att (eta - eta_d) - K2_att (eta' - eta_d') for eta = (phi, theta, psi), the
yaw with psi_d and the reference yaw rate (the thesis's eta has only theta and phi), mapped to
the body torque exactly by :func:`torque_for_euler_acceleration` ((2.13)/(2.15), ERRATA:
"use (2.13)/(2.15) directly"). (3.77): K2_att^2 > 4 K1_att (real poles), checked.

Gains, thesis Table 3.1 (simulation column; the table's rows are ambiguous, read here as
sigma_1x = 0.5, sigma_1z = 0.1, sigma_2x = 0.5, sigma_2z = 0.35, k_1x = 5, k_1z = 0.9,
k_2x = 3, k_2z = 0.55), adapted to our plant:

* x and y (the thesis flies a PVTOL in the x-z plane; y takes the x values): kept,
  sigma_bar = 0.5 + 0.5 m/s^2, k1 = 5, k2 = 3 (small-signal omega_n 1.6 rad/s, zeta 0.95).
* z: sigma_bar = (0.1, 0.35) -> (1.0, 1.0) m/s^2 and k = (0.9, 0.55) -> (2.0, 1.0): the table
  gives 0.45 m/s^2 of vertical authority and an altitude loop of omega_n 0.3 rad/s, zeta 0.41
  (2 % settling in about 30 s, for every take-off). Adapted: omega_n 1.4 rad/s, zeta 0.71.
* Design bounds (not in Table 3.1): theta_bar_d = phi_bar_d = 10 deg, a = 0.3 m/s^2, u1_max =
  80 % of the rotors' total thrust. With them theta_d stays within atan(1.3/7.5) = 9.8 deg.
* Attitude (not in the thesis): K1_att = 60, 60, 9 [1/s^2], K2_att = 16, 16, 6.5 [1/s]:
  roll/pitch poles -6 and -10 rad/s, yaw -2 and -4.5.
"""
from collections import namedtuple
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, euler_from_quaternion, euler_rates
from qt_common.conventions import quaternion_from_euler
from qt_common.conventions import rotation_matrix
from qt_control.law import ControlOutput
from qt_control.linear_feedback import wrap_angle


DesiredAttitude = namedtuple('DesiredAttitude', [
    'thrust_vector',  # U_b (HSC, [N]) or T_b (finite time, [m/s^2]) in the heading frame
    'roll',           # [rad] phi_d
    'pitch',          # [rad] theta_d
    'yaw',            # [rad] psi_d
    'roll_rate',      # [rad/s] phi_d'
    'pitch_rate',     # [rad/s] theta_d'
])


# ---------------------------------------------------------------- Euler-angle attitude helpers
def torque_for_euler_acceleration(angles, angle_rates, rates, angle_acceleration, inertia):
    """Body torque [N m] that gives the ZYX angle accelerations ``angle_acceleration``.

    Omega' = W_v eta'' + W_v' eta', tau = J Omega' + Omega x J Omega (the rigid body (2.16) with
    (2.13)/(2.15) written in body coordinates). ``inertia`` = (Jx, Jy, Jz) [kg m^2].
    """
    phi, theta = angles[0], angles[1]
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    dphi, dtheta, dpsi = angle_rates
    aphi, atheta, apsi = angle_acceleration
    p, q, r = rates
    jx, jy, jz = inertia
    dp = aphi - st * apsi - ct * dtheta * dpsi
    dq = (cp * atheta + sp * ct * apsi - sp * dphi * dtheta + cp * ct * dphi * dpsi
          - sp * st * dtheta * dpsi)
    dr = (-sp * atheta + cp * ct * apsi - cp * dphi * dtheta - sp * ct * dphi * dpsi
          - cp * st * dtheta * dpsi)
    return (jx * dp + (jz - jy) * q * r, jy * dq + (jx - jz) * r * p, jz * dr + (jy - jx) * p * q)


def angles_from_thrust_vector(u, du, ddu):
    """theta_d, phi_d (3.42)/(3.43) of U_b (heading frame), corrected for REP-103 (ERRATA),
    with their first (3.76, phi_d' negated) and second derivatives from U_b', U_b''.

    Returns ((theta, theta', theta''), (phi, phi', phi'')) [rad, rad/s, rad/s^2].
    """
    ux, uy, uz = u
    dx, dy, dz = du
    ax, ay, az = ddu
    # theta_d = atan2(U_x, U_z)
    d = ux * ux + uz * uz
    num = dx * uz - ux * dz
    dd = 2.0 * (ux * dx + uz * dz)
    theta = math.atan2(ux, uz)
    dtheta = num / d
    atheta = ((ax * uz - ux * az) * d - num * dd) / (d * d)
    # phi_d = atan2(-U_y, h), h = sqrt(U_x^2 + U_z^2)
    h = math.sqrt(d)
    dh = 0.5 * dd / h
    ah = (dx * dx + ux * ax + dz * dz + uz * az - dh * dh) / h
    n = uy * uy + d
    num = -dy * h + uy * dh
    dn = 2.0 * (uy * dy) + dd
    phi = math.atan2(-uy, h)
    dphi = num / n
    aphi = ((-ay * h + uy * ah) * n - num * dn) / (n * n)
    return (theta, dtheta, atheta), (phi, dphi, aphi)


def _positive(name, values):
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f'hyperbolic {name} = {values} must be finite and > 0')


@dataclass(frozen=True)
class HyperbolicGains:
    """Gains and design bounds of (3.48) and (3.75); per axis (x, y, z) or (roll, pitch, yaw).

    See the module docstring for the sources and the changes from Table 3.1.
    """

    sigma1: tuple = (0.5, 0.5, 1.0)          # [m/s^2] sigma_bar_1 of (3.48)
    sigma2: tuple = (0.5, 0.5, 1.0)          # [m/s^2] sigma_bar_2 of (3.48)
    k1: tuple = (5.0, 5.0, 2.0)              # [1/m] K1 of (3.48)
    k2: tuple = (3.0, 3.0, 1.0)              # [s/m] K2 of (3.48)
    attitude_k1: tuple = (60.0, 60.0, 9.0)   # [1/s^2] K1 of (3.75) (roll, pitch, yaw)
    attitude_k2: tuple = (16.0, 16.0, 6.5)   # [1/s] K2 of (3.75)
    max_pitch: float = math.radians(10.0)    # [rad] theta_bar_d, the design bound
    max_roll: float = math.radians(10.0)     # [rad] phi_bar_d
    max_reference_acceleration: float = 0.3  # [m/s^2] clamp of xi_d'' per axis
    thrust_fraction: float = 0.8             # [1] u1_max / total rotor thrust
    angle_acceleration_feedforward: bool = True  # J eta_d'' of ERRATA (3.75)

    def check(self, mass=None, max_thrust=None):
        """Raise ValueError unless the gains meet (3.57), (3.77) and the bounds (3.61)-(3.72).

        With ``mass`` [kg] and ``max_thrust`` (u1_max [N]) also the thrust bound (3.62).
        """
        for name in ('sigma1', 'sigma2', 'k1', 'k2', 'attitude_k1', 'attitude_k2'):
            values = getattr(self, name)
            if len(values) != 3:
                raise ValueError(f'hyperbolic {name} needs three values, got {values}')
            _positive(name, values)
        for j, axis in enumerate('xyz'):  # (3.57) per axis, nu_j = sigma_bar_2j
            if not 2.0 * self.k1[j] > self.sigma2[j] * self.k2[j] ** 2:
                raise ValueError(f'hyperbolic gains on {axis} violate (3.57): need 2 k1 > '
                                 f'sigma2 k2^2, got 2*{self.k1[j]} <= {self.sigma2[j]}*'
                                 f'{self.k2[j]}^2')
        for j, axis in enumerate(('roll', 'pitch', 'yaw')):  # (3.77)
            if not self.attitude_k2[j] ** 2 > 4.0 * self.attitude_k1[j]:
                raise ValueError(f'hyperbolic attitude gains on {axis} violate (3.77): need '
                                 f'K2^2 > 4 K1, got {self.attitude_k2[j]}^2 <= '
                                 f'4*{self.attitude_k1[j]}')
        a = self.max_reference_acceleration
        if not (math.isfinite(a) and a >= 0):
            raise ValueError(f'max_reference_acceleration = {a} must be finite and >= 0')
        for name in ('max_pitch', 'max_roll'):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < math.pi / 2):
                raise ValueError(f'{name} = {value} must be in (0, pi/2) [rad]')
        if not (math.isfinite(self.thrust_fraction) and 0.0 < self.thrust_fraction <= 1.0):
            raise ValueError(f'thrust_fraction = {self.thrust_fraction} must be in (0, 1]')
        vertical = GRAVITY - self.sigma1[2] - self.sigma2[2] - a
        if not vertical > 0.0:
            raise ValueError(f'hyperbolic bounds violate (3.61): sigma13 + sigma23 + '
                             f'max_reference_acceleration = {GRAVITY - vertical:.3f} must be '
                             f'< g = {GRAVITY} m/s^2')
        for name, j, bound in (('max_pitch', 0, self.max_pitch), ('max_roll', 1, self.max_roll)):
            need = (self.sigma1[j] + self.sigma2[j] + a) / vertical
            if math.tan(bound) < need:
                raise ValueError(f'hyperbolic bounds violate (3.63)/(3.72): tan({name}) = '
                                 f'{math.tan(bound):.4f} < (s1{j + 1} + s2{j + 1} + a)/'
                                 f'(g - s13 - s23 - a) = {need:.4f}; raise {name} to '
                                 f'{math.degrees(math.atan(need)):.2f} deg or lower the sigmas')
        if mass is not None and max_thrust is not None:
            need = mass * math.sqrt((self.sigma1[0] + self.sigma2[0] + a) ** 2
                                    + (self.sigma1[1] + self.sigma2[1] + a) ** 2
                                    + (self.sigma1[2] + self.sigma2[2] + GRAVITY + a) ** 2)
            if need > max_thrust:
                raise ValueError(f'hyperbolic bounds violate (3.62): the largest |U| is '
                                 f'{need:.3f} N > u1_max = {max_thrust:.3f} N')

    def pitch_bound(self):
        """The largest |theta_d| [rad] the law can ask for (<= max_pitch once checked)."""
        a = self.max_reference_acceleration
        return math.atan((self.sigma1[0] + self.sigma2[0] + a)
                         / (GRAVITY - self.sigma1[2] - self.sigma2[2] - a))

    def roll_bound(self):
        """The largest |phi_d| [rad] the law can ask for (<= max_roll once checked)."""
        a = self.max_reference_acceleration
        return math.atan((self.sigma1[1] + self.sigma2[1] + a)
                         / (GRAVITY - self.sigma1[2] - self.sigma2[2] - a))


def _clamp(value, limit):
    return limit if value > limit else (-limit if value < -limit else value)


class HyperbolicSaturation:
    """HSC: the bounded virtual control (3.48), desired angles (3.42)/(3.43), attitude (3.75)."""

    name = 'hyperbolic'

    def __init__(self, vehicle, gains=HyperbolicGains()):
        self.max_thrust = gains.thrust_fraction * 4.0 * vehicle.max_rotor_thrust
        gains.check(vehicle.mass, self.max_thrust)
        self.mass = vehicle.mass
        self.inertia = tuple(vehicle.inertia)
        self.gains = gains
        self.desired = None  # DesiredAttitude of the last update

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): memoryless, nothing to set."""

    def update(self, state, reference):
        """u1 [N], tau [N m] and q_d of HSC for ``state`` and ``reference``."""
        gains = self.gains
        m = self.mass
        yaw_d, yaw_rate_d = reference.yaw, reference.yaw_rate
        c, s = math.cos(yaw_d), math.sin(yaw_d)
        ex, ey, ez = (p - r for p, r in zip(state.position, reference.position))
        vx, vy, vz = (v - r for v, r in zip(state.velocity, reference.velocity))
        ax_w, ay_w, az_w = reference.acceleration
        # Heading frame: p1, p2, a_d rotated by Rz(psi_d)^T (module docstring).
        p1 = (c * ex + s * ey, -s * ex + c * ey, ez)
        p2 = (c * vx + s * vy, -s * vx + c * vy, vz)
        lim = gains.max_reference_acceleration
        a_d = (_clamp(c * ax_w + s * ay_w, lim), _clamp(-s * ax_w + c * ay_w, lim),
               _clamp(az_w, lim))
        # (3.48) and u1 = |U| (3.44).
        t1 = [math.tanh(gains.k1[j] * p1[j] + gains.k2[j] * p2[j]) for j in range(3)]
        t2 = [math.tanh(gains.k2[j] * p2[j]) for j in range(3)]
        u = [m * (-gains.sigma1[j] * t1[j] - gains.sigma2[j] * t2[j] + a_d[j]) for j in range(3)]
        u[2] += m * GRAVITY
        thrust = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        # p2' and p2'' from the model xi'' = u1 R e3 / m - g e3 (reference jerk 0).
        r = rotation_matrix(state.quaternion)
        p, q, _ = state.angular_velocity
        b3 = (r[0][2], r[1][2], r[2][2])
        f = thrust / m
        dp2_w = (f * b3[0] - ax_w, f * b3[1] - ay_w, f * b3[2] - GRAVITY - az_w)
        # d/dt of a heading-frame vector: Rz^T w' - psi_d' S(e3) v_b, S(e3) v = (-v_y, v_x, 0).
        dp1 = (p2[0] + yaw_rate_d * p1[1], p2[1] - yaw_rate_d * p1[0], p2[2])
        g2 = (c * dp2_w[0] + s * dp2_w[1], -s * dp2_w[0] + c * dp2_w[1], dp2_w[2])
        dp2 = (g2[0] + yaw_rate_d * p2[1], g2[1] - yaw_rate_d * p2[0], g2[2])
        da_d = (yaw_rate_d * a_d[1], -yaw_rate_d * a_d[0], 0.0)
        ds1 = [gains.k1[j] * dp1[j] + gains.k2[j] * dp2[j] for j in range(3)]
        ds2 = [gains.k2[j] * dp2[j] for j in range(3)]
        sech1 = [1.0 - t * t for t in t1]
        sech2 = [1.0 - t * t for t in t2]
        # U' (ERRATA, corrected form after (3.76)).
        du = [m * (-gains.sigma1[j] * sech1[j] * ds1[j] - gains.sigma2[j] * sech2[j] * ds2[j]
                   + da_d[j]) for j in range(3)]
        if gains.angle_acceleration_feedforward:
            # U'' from p2'' = xi''' = (u1' R e3 + u1 R (Omega x e3)) / m, Omega x e3 = (q, -p, 0).
            df = (u[0] * du[0] + u[1] * du[1] + u[2] * du[2]) / (thrust * m)
            jerk = [df * b3[i] + f * (q * r[i][0] - p * r[i][1]) for i in range(3)]
            h2 = (c * jerk[0] + s * jerk[1], -s * jerk[0] + c * jerk[1], jerk[2])
            ddp1 = (dp2[0] + yaw_rate_d * dp1[1], dp2[1] - yaw_rate_d * dp1[0], dp2[2])
            ddp2 = (h2[0] + yaw_rate_d * (g2[1] + dp2[1]), h2[1] - yaw_rate_d * (g2[0] + dp2[0]),
                    h2[2])
            dda_d = (yaw_rate_d * da_d[1], -yaw_rate_d * da_d[0], 0.0)
            ddu = [m * (-gains.sigma1[j] * sech1[j] * (gains.k1[j] * ddp1[j] + gains.k2[j] * ddp2[j]
                                                    - 2.0 * t1[j] * ds1[j] * ds1[j])
                        - gains.sigma2[j] * sech2[j] * (gains.k2[j] * ddp2[j]
                                                    - 2.0 * t2[j] * ds2[j] * ds2[j])
                        + dda_d[j]) for j in range(3)]
        else:
            ddu = (0.0, 0.0, 0.0)
        (theta_d, dtheta_d, atheta_d), (phi_d, dphi_d, aphi_d) = \
            angles_from_thrust_vector(u, du, ddu)
        if not gains.angle_acceleration_feedforward:
            atheta_d = aphi_d = 0.0
        self.desired = DesiredAttitude(tuple(u), phi_d, theta_d, yaw_d, dphi_d, dtheta_d)
        # Attitude (3.75) with the J eta_d'' feed-forward.
        angles = euler_from_quaternion(state.quaternion)
        rates = euler_rates(angles, state.angular_velocity)
        k1, k2 = gains.attitude_k1, gains.attitude_k2
        acceleration = (
            aphi_d - k1[0] * (angles[0] - phi_d) - k2[0] * (rates[0] - dphi_d),
            atheta_d - k1[1] * (angles[1] - theta_d) - k2[1] * (rates[1] - dtheta_d),
            -k1[2] * wrap_angle(angles[2] - yaw_d) - k2[2] * (rates[2] - yaw_rate_d))
        tau = torque_for_euler_acceleration(angles, rates, state.angular_velocity,
                                            acceleration, self.inertia)
        return ControlOutput(thrust, tau, quaternion_from_euler(phi_d, theta_d, yaw_d))
