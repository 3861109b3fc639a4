"""Quaternion backstepping control of the thesis, section 3.2, with the ERRATA fixes.

Position, (3.80)-(3.83): the virtual input U [m/s^2] is a desired *acceleration* (g included)
that makes the translational error dynamics (2.54) stable; the body z axis is turned onto
mu = U/|U| (3.82) by the desired quaternion q_d = q_t (x) q_z (2.60), and the thrust is
u1 = m U . (R e3) (ERRATA (3.81): the printed u1 = |U|/m divides where it should multiply).

Attitude, (3.84)-(3.98): the backstepping on Z1 = [1 - |q_e0|, q_e] (3.84), q_e = q_d* (x) q,
with the identity M^T(q_e) Z1 = sgn(q_e0) q_e of ERRATA, gives (3.92) and (3.97) as

    Omega_v     = -K1 sgn(q_e0) q_e                                   (3.92)
    dOmega_v/dt = -1/2 K1 sgn(q_e0) (q_e0 I + S(q_e)) Omega
    tau         = Omega x J Omega + J dOmega_v/dt - K2 (Omega - Omega_v) - 1/2 sgn(q_e0) q_e  (3.97)

with sgn(0) = +1. Along q' = +1/2 q (x) [0, Omega] (ERRATA (2.51)) and
V_T = 1/2 Z1^T Z1 + 1/2 Z2^T J Z2 this gives dV_T/dt = -1/2 K1 |q_e|^2 - Z2^T K2 Z2 (3.98).
The torque is invariant under q_d -> -q_d. By default the law regulates (the thesis's case,
dq_d/dt -> 0 in (3.86)): no desired-rate feed-forward. With ``rate_feed_forward`` (beyond the
thesis, off in the preset) it tracks q_d's own rate Omega_d, taken from the reference's jerk as
for the se3 law (:func:`qt_control.kinematics.flat_rates`): Omega_v = Omega_d - K1 sgn(q_e0) q_e,
q_e moving with Omega - Omega_d; on a circle the attitude then no longer lags the turning thrust
direction (docs/SCENARIOS.md, "Peer comparison"). The printed (3.99) is *not* this law (wrong skew
rows, q in place of q_e, the damping sign, no J dOmega_v/dt); :func:`printed_torque_3_99`
keeps it for the tests that show it fails.

Desired quaternion, (2.55)-(2.60) and (3.83) as corrected in ERRATA: with v = e3,
q_t = normalize([1 + mu_z, -mu_y, mu_x, 0]) is the shortest rotation taking e3 to mu in the
active convention (v_W = q (x) v_B (x) q*), with q_t0 >= 0. The printed (3.83)
(:func:`printed_desired_quaternion_3_83`) is not unit, asks for about twice the tilt and tilts
the wrong way. q_z = [cos(psi_d/2), 0, 0, sin(psi_d/2)].

Continuity rule of q_d (stated once, used by every law here): q_d and -q_d are the same
attitude; the law publishes the one in the hemisphere of the previous q_d
(q_d . q_d_previous >= 0), and the first one with q_d0 >= 0. psi_d may wrap at +-pi (q_z then
changes sign): the published q_d stays continuous through any number of yaw turns.

Gains, thesis Table 3.5 (AR.Drone 2.0 in Fl-AIR), adapted to our plant (SI units):

* alpha1 = 0.1, alpha2 = 0.8 on x, y, z: kept. (3.80) is U_i = a_d,i - 2 e'_i -
  (1 + alpha1/alpha2) e_i: omega_n = 1.06 rad/s, zeta = 0.94.
* K1 ("L1" in the table, "L_1y" in (3.99)) = 30, 30, 10 [1/s]: kept.
* K2 = 0.2 on every axis -> (0.022, 0.030, 0.040) [N m s/rad]. In SI units 0.2 N m s/rad is
  90 1/s of damping on the AR.Drone's roll inertia (2.2e-3 kg m^2), three times the motors'
  30 ms lag; the table's numbers act on Fl-AIR's normalized torque. The adapted K2 place the
  small-angle roll/pitch poles of (3.97) at about -12.5 +- 10j (omega_n 16 rad/s, zeta 0.8),
  yaw at omega_n 10 rad/s. On another vehicle K2 and the 1/2 of (3.97) (both in N m, the only
  terms not already multiplied by J) scale by J / ``tuned_inertia`` per axis, so that these
  poles stay where they are on the AR.Drone (added; exactly today's gains on ardrone2).
* Added safety limits (not in the thesis, inactive in its experiments): U_z >= 2 m/s^2 keeps
  mu away from the singular -e3 (ERRATA (2.56)-(2.59): require U_z > 0), and the tilt of mu is
  limited to 40 deg by scaling the horizontal part of U.
"""
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, quaternion_multiply, rotation_matrix
from qt_control.kinematics import body_rates, flat_rates
from qt_control.law import ControlOutput


def sgn(value):
    """sgn with sgn(0) = +1, as (3.97) needs (ERRATA)."""
    return 1.0 if value >= 0.0 else -1.0


def _positive_triple(name, values):
    if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f'{name} = {values} must be three finite numbers > 0')


@dataclass(frozen=True)
class QuaternionBacksteppingGains:
    """Gains of (3.80) and (3.97), per axis (x, y, z); see the module docstring for sources."""

    alpha1: tuple = (0.1, 0.1, 0.1)        # [1] alpha_i1 of (3.80), Table 3.5
    alpha2: tuple = (0.8, 0.8, 0.8)        # [1] alpha_i2 of (3.80), Table 3.5
    k1: tuple = (30.0, 30.0, 10.0)         # [1/s] K1 of (3.92), Table 3.5 "L1"
    k2: tuple = (0.022, 0.030, 0.040)      # [N m s/rad] K2 of (3.97), adapted (Table 3.5: 0.2)
    # [kg m^2] the inertia K2 and (3.97)'s 1/2 were set for (ardrone2's); another vehicle's
    # scales both per axis by J / tuned_inertia, so its attitude poles stay (added)
    tuned_inertia: tuple = (2.2376e-3, 2.9852e-3, 4.8037e-3)
    max_tilt: float = math.radians(40.0)   # [rad] safety limit on the tilt of mu (added)
    min_vertical_acceleration: float = 2.0  # [m/s^2] safety floor of U_z (added)
    rate_feed_forward: bool = False        # track q_d's rate from the reference's jerk (added)

    def check(self):
        for name in ('alpha1', 'alpha2', 'k1', 'k2', 'tuned_inertia'):
            _positive_triple(f'quaternion_backstepping {name}', getattr(self, name))
        if not (math.isfinite(self.max_tilt) and 0.0 < self.max_tilt < math.pi / 2):
            raise ValueError(f'max_tilt = {self.max_tilt} must be in (0, pi/2) [rad]')
        if not (math.isfinite(self.min_vertical_acceleration)
                and 0.0 < self.min_vertical_acceleration < GRAVITY):
            raise ValueError(f'min_vertical_acceleration = {self.min_vertical_acceleration} '
                             f'must be in (0, g) [m/s^2] (U_z > 0, ERRATA (2.56)-(2.59))')


# ---------------------------------------------------------------- position (3.80)-(3.83)
def position_control_3_80(error, error_rate, acceleration_d, alpha1, alpha2):
    """U of (3.80) [m/s^2], world frame, g included on z.

    Per axis, e1 = x - x_d, the virtual input x2_v = x2_d - e1 and e2 = x2 - x2_v give
    U = -e2 + dx2_v/dt - (alpha1/alpha2) e1 = a_d - 2 e1' - (1 + alpha1/alpha2) e1.
    ``error`` [m], ``error_rate`` [m/s] and ``acceleration_d`` [m/s^2] are 3-sequences.
    """
    u = [a - 2.0 * d - (1.0 + k1 / k2) * e
         for e, d, a, k1, k2 in zip(error, error_rate, acceleration_d, alpha1, alpha2)]
    u[2] += GRAVITY
    return u


def limit_thrust_direction(u, max_tilt, min_vertical):
    """U with U_z >= ``min_vertical`` and the tilt of U within ``max_tilt`` (safety, added)."""
    ux, uy, uz = u
    if uz < min_vertical:
        uz = min_vertical
    horizontal = math.hypot(ux, uy)
    limit = uz * math.tan(max_tilt)
    if horizontal > limit:
        ux, uy = ux * limit / horizontal, uy * limit / horizontal
    return [ux, uy, uz]


def thrust_3_81(mass, u, quaternion):
    """u1 [N] of (3.81) as corrected in ERRATA: m U . (R e3), U [m/s^2] (not |U|/m)."""
    r = rotation_matrix(quaternion)
    return mass * (u[0] * r[0][2] + u[1] * r[1][2] + u[2] * r[2][2])


def tilt_quaternion_2_59(mu):
    """q_t of (2.56)-(2.59), corrected (ERRATA): the shortest rotation e3 -> unit ``mu``.

    q_t = normalize([1 + mu_z, -mu_y, mu_x, 0]) (axis e3 x mu, half angle), q_t0 >= 0.
    Singular at mu = -e3 (ValueError); keep U_z > 0.
    """
    w, x, y = 1.0 + mu[2], -mu[1], mu[0]
    norm = math.sqrt(w * w + x * x + y * y)
    if not norm > 1e-9:
        raise ValueError(f'mu = {tuple(mu)} points straight down: q_t is undefined')
    return (w / norm, x / norm, y / norm, 0.0)


def printed_desired_quaternion_3_83(mu):
    """q_d of (3.83) exactly as printed (for the tests): q_d0 = sqrt((1 + v.mu)/2),
    q_vec = sqrt((1 + v.mu)/2) S(mu) v with v = e3. Not unit, about twice the tilt, and the
    axis mu x e3 tilts body z away from mu under v_W = q (x) v_B (x) q* (ERRATA)."""
    half = math.sqrt((1.0 + mu[2]) / 2.0)
    # S(mu) v = mu x e3 = (mu_y, -mu_x, 0)
    return (half, half * mu[1], -half * mu[0], 0.0)


def desired_quaternion_2_60(mu, yaw, previous=None):
    """q_d = q_t (x) q_z of (2.60) [(w, x, y, z)], continuous with ``previous``.

    q_z = [cos(yaw/2), 0, 0, sin(yaw/2)]. Of q_d and -q_d this returns the one with
    q_d . previous >= 0, or with q_d0 >= 0 when there is no previous one (module docstring).
    """
    q = quaternion_multiply(tilt_quaternion_2_59(mu),
                            (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)))
    if previous is None:
        flip = q[0] < 0.0
    else:
        flip = sum(a * b for a, b in zip(q, previous)) < 0.0
    return (-q[0], -q[1], -q[2], -q[3]) if flip else q


# ---------------------------------------------------------------- attitude (3.84)-(3.99)
def attitude_error(q_d, q):
    """q_e = q_d* (x) q (3.84), both (w, x, y, z)."""
    return quaternion_multiply((q_d[0], -q_d[1], -q_d[2], -q_d[3]), q)


def torque_3_97(q_e, rates, inertia, k1, k2, rates_d=(0.0, 0.0, 0.0), weight=(0.5, 0.5, 0.5)):
    """tau [N m] of (3.97) as corrected in ERRATA (see the module docstring).

    ``q_e`` = q_d* (x) q, ``rates`` Omega [rad/s] in base_link, ``inertia`` (Jx, Jy, Jz)
    [kg m^2], ``k1`` [1/s] and ``k2`` [N m s/rad] per axis. ``rates_d``: q_d's own rate in
    base_link (beyond the thesis, which regulates: zero); the virtual rate (3.92) becomes
    Omega_d - K1 sgn(q_e0) q_e and q_e moves with Omega - Omega_d (dOmega_d/dt taken as 0).
    ``weight`` [N m]: the coefficient of sgn(q_e0) q_e, 1/2 in (3.97) (the weight of
    1/2 Z1^T Z1 in V_T; any positive weight keeps (3.98) negative).
    """
    s = 1.0 if q_e[0] >= 0.0 else -1.0
    e0, ex, ey, ez = q_e
    p, q, r = rates
    jx, jy, jz = inertia
    dp, dq, dr = p - rates_d[0], q - rates_d[1], r - rates_d[2]
    # Omega_v (3.92) and its derivative along dq_e/dt = 1/2 q_e (x) [0, Omega - Omega_d].
    vx = -k1[0] * s * ex + rates_d[0]
    vy = -k1[1] * s * ey + rates_d[1]
    vz = -k1[2] * s * ez + rates_d[2]
    hx = 0.5 * s * (e0 * dp + ey * dr - ez * dq)
    hy = 0.5 * s * (e0 * dq + ez * dp - ex * dr)
    hz = 0.5 * s * (e0 * dr + ex * dq - ey * dp)
    return ((jz - jy) * q * r - jx * k1[0] * hx - k2[0] * (p - vx) - weight[0] * s * ex,
            (jx - jz) * r * p - jy * k1[1] * hy - k2[1] * (q - vy) - weight[1] * s * ey,
            (jy - jx) * p * q - jz * k1[2] * hz - k2[2] * (r - vz) - weight[2] * s * ez)


def printed_torque_3_99(q, q_e, rates, inertia, k1, k2):
    """tau of (3.99) exactly as printed (for the tests that show it fails; ERRATA (3.99)).

    Skew rows [0, -Ox, 0], [Oz, 0, -Ox], [-Oy, Ox, 0]; the matrix and the vector use the
    vehicle's q where q_e is meant; the damping is -K2 (Omega - K1 M^T Z1 / 2); no J dOmega_v/dt.
    """
    ox, oy, oz = rates
    jx, jy, jz = inertia
    lx, ly, lz = jx * ox, jy * oy, jz * oz
    gyro = (-ox * ly, oz * lx - ox * lz, -oy * lx + ox * ly)
    s = sgn(q_e[0])
    q0, q1, q2, q3 = q
    z0 = 1.0 - abs(q_e[0])
    m_z = (0.5 * (s * q_e[1] * z0 + q0 * q1 - q3 * q2 + q2 * q3),
           0.5 * (s * q_e[2] * z0 + q3 * q1 + q0 * q2 - q1 * q3),
           0.5 * (s * q_e[3] * z0 - q2 * q1 + q1 * q2 + q0 * q3))
    return tuple(gyro[i] - k2[i] * (rates[i] - k1[i] * m_z[i]) - m_z[i] for i in range(3))


# ---------------------------------------------------------------- the cascade
class QuaternionCascade:
    """U [m/s^2] -> (u1, tau, q_d): (3.81)-(3.83) and (3.97), shared with :mod:`ibvs`.

    Keeps the previous q_d for the continuity rule of the module docstring.
    """

    def __init__(self, vehicle, gains):
        self.mass = vehicle.mass
        self.inertia = tuple(vehicle.inertia)
        scale = [j / t for j, t in zip(self.inertia, gains.tuned_inertia)]  # 1.0 on ardrone2
        self.k2 = tuple(k * c for k, c in zip(gains.k2, scale))
        self.weight = tuple(0.5 * c for c in scale)
        self.gains = gains
        self.previous = None

    def reset(self, previous=None):
        """Make the next q_d continuous with ``previous`` (w, x, y, z); None: q_d0 >= 0."""
        self.previous = None if previous is None else tuple(previous)

    def output(self, state, u, yaw, jerk=None, yaw_rate=0.0):
        """ControlOutput for the virtual input ``u`` [m/s^2] and desired heading ``yaw`` [rad];
        with ``jerk`` [m/s^3] (the reference's, rate_feed_forward) and ``yaw_rate`` [rad/s],
        q_d's rate is fed forward (:func:`qt_control.kinematics.flat_rates`)."""
        g = self.gains
        u = limit_thrust_direction(u, g.max_tilt, g.min_vertical_acceleration)
        norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        mu = (u[0] / norm, u[1] / norm, u[2] / norm)
        q_d = desired_quaternion_2_60(mu, yaw, self.previous)
        self.previous = q_d
        rates_d = (0.0, 0.0, 0.0)
        if jerk is not None:
            r_d = rotation_matrix(q_d)
            rates_d = body_rates(rotation_matrix(state.quaternion), r_d,
                                 flat_rates(r_d, [self.mass * c for c in u], jerk, yaw_rate,
                                            self.mass))
        tau = torque_3_97(attitude_error(q_d, state.quaternion), state.angular_velocity,
                          self.inertia, g.k1, self.k2, rates_d, self.weight)
        thrust = max(0.0, thrust_3_81(self.mass, u, state.quaternion))
        return ControlOutput(thrust, tau, q_d)


class QuaternionBackstepping:
    """The quaternion backstepping law of section 3.2: (3.80)-(3.83) with (3.97), corrected."""

    name = 'quaternion_backstepping'

    def __init__(self, vehicle, gains=QuaternionBacksteppingGains()):
        gains.check()
        self.gains = gains
        self.cascade = QuaternionCascade(vehicle, gains)

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): q_d continues ``desired``."""
        self.cascade.reset(desired)

    def virtual_input(self, state, reference):
        """U of (3.80) [m/s^2] for ``state`` and ``reference`` (before the safety limits)."""
        error = [p - r for p, r in zip(state.position, reference.position)]
        rate = [v - r for v, r in zip(state.velocity, reference.velocity)]
        return position_control_3_80(error, rate, reference.acceleration,
                                     self.gains.alpha1, self.gains.alpha2)

    def update(self, state, reference):
        """u1 [N], tau [N m] and q_d for ``state`` (VehicleState) and ``reference`` (Reference)."""
        jerk = reference.jerk if self.gains.rate_feed_forward else None
        return self.cascade.output(state, self.virtual_input(state, reference), reference.yaw,
                                   jerk, reference.yaw_rate)
