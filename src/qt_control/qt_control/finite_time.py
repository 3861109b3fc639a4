"""Finite-time convergence with sliding-mode control, thesis section 3.3, with the ERRATA fixes.

Trajectory generator, (3.101)-(3.107): per horizontal axis, rho = x_c - x_T and
Sigma = rho - mu(t), with mu(t) = (t - t_bar)^3 (c0 + c1 t + c2 t^2) for t < t_bar, 0 after
(3.101)/(3.102), c0 = -rho(0)/t_bar^3, c1 = 3 c0/t_bar, c2 = 6 c0/t_bar^2 (ERRATA; the
printed c2 = (3 c1 t_bar - 3 c0)/t_bar^2 is the same number). mu is the minimum-jerk quintic
from rho(0) to 0, so sup |mu'''| = 60 |rho(0)| / t_bar^3 (at t = 0 and t_bar). The third-order
sliding law (3.103)/(3.104) (Levant's nested 3-sliding controller; (3.106) lost its dots)

    x_c''' = -alpha sign(Sigma'' + 2 (|Sigma'|^3 + |Sigma|^2)^(1/6)
                                 * sign(Sigma' + |Sigma|^(2/3) sign Sigma))

with alpha = 0 at t = 0 (3.105) keeps Sigma = 0 from Sigma(0) = Sigma'(0) = Sigma''(0) = 0,
hence x_c = x_T for t >= t_bar, if alpha is large enough. ERRATA's alpha > sup |mu'''| is
necessary but not sufficient: the law's fixed coefficients (1 and 2) make it homogeneous under
the dilation (Sigma, Sigma', Sigma'', t) -> (k^3, k^2, k, k) with alpha fixed, not under a
change of amplitude, and with alpha = 2 sup |mu'''| a 1 m move in 5 s diverges
(tests/test_laws_advanced.py shows it). Here alpha = max(trajectory_alpha,
trajectory_alpha_factor * sup |mu'''|) per axis: an absolute floor (with 10 m/s^3, moves from
1 cm to 10 m in 5 s stay within 3 mm of the quintic at 500 Hz and end on the target within
2 mm) and the ERRATA condition by construction.
z_c = z_T (constant altitude, as in the thesis). The jerk is held over a control period and
integrated exactly.

Sliding-mode control, (3.108)-(3.122), with the REP-103 signs of ERRATA:
T = delta + r, delta = (x_c'', y_c'', g), r_i = -Kp_i e_i1 - Kd_i e_i2 (e = xi - xi_c), in
the frame of the constant heading psi_c (the reference yaw; psi_c = 0 in the thesis), then

    theta_c = atan(T_x / T_z),  phi_c = atan(-T_y cos(theta_c) / T_z),
    u1 = m T_z / (cos(theta_c) cos(phi_c))                                        (3.109)

((3.111)/(3.112) are written for the (2.12) signs). Their rates and accelerations ((3.113)
re-derived) use T' and T'' with e_2' and e_2'' from the model xi'' = u1 R e3/m - g e3 and its
derivative; the generator's jerk x_c''' enters T' (smooth it: trajectory_smoothing, ERRATA
"T' contains sign(.)") and its snap is taken as 0 in T''. Attitude, per angle j (phi, theta,
psi): S = e - chi(t) (3.119), chi of (3.115)-(3.118) with amplitude c and time t*,
S'' = e'' - chi'' (ERRATA), and the law (3.120)-(3.122) with the sign of (3.120) corrected
to -alpha:

    eta_j'' = eta_cj'' + chi'' - kp_j S - kd_j S' - alpha_j sign(S' + |S|^(1/2) sign S)

mapped to the body torque exactly (b_j^-1 and f_bar_j of (3.114), which the thesis leaves
undefined, become :func:`qt_control.hyperbolic.torque_for_euler_acceleration`).
``sign_smoothing`` > 0 replaces sign(s) by tanh(s / sign_smoothing), as the thesis did in
flight ("the well-known chattering", Figure 3.23); 0 keeps sign.

Gains, thesis Table 3.6 (t_bar = 5 s), adapted to our plant:

* kp_j, kd_j of theta, phi, psi (50/2.5, 100/4, 100/4) do not appear in (3.120)-(3.122); read
  here as a linear part added to the sliding law, on angle accelerations [1/s^2, 1/s]. kp kept,
  kd raised to 10, 14, 14 (the table's kd give zeta 0.18-0.2 with our 30-40 ms motors).
* alpha_phi = alpha_theta = alpha_psi = 3 [rad/s^2]: kept.
* x, y: kp 0.8, kd 0.2 -> 4.0, 3.0. The table's give omega_n 0.9 rad/s and zeta 0.11: in the
  section 3.3.3 flight the vehicle falls 0.8 m behind x_c, is 0.65 m from the target at t_bar
  and still 0.15 m off, oscillating, at 12 s; with 4.0, 3.0 it is 7 cm off at t_bar and 6 mm at
  t_bar + 1 s. z: kp 1.7, kd 0.7 -> 4.0, 3.2 (the table's zeta 0.27 overshoots a 1 m step by
  40 % in the linear loop; now zeta 0.8).
* c = 0.0002 [rad] (the x, y column of the table) is read as the amplitude of chi (3.116);
  t* is not given: t* = t_bar / 2.
* trajectory_alpha = 10 m/s^3, trajectory_alpha_factor = 2 (the thesis's alpha is only
  "sufficiently large"; Table 3.6's alpha = 3 sits in the attitude columns).
* The tanh smoothing is on by default, as in flight: width 0.5 in the generator's switching
  argument (x_c stays within 0.5 mm of the exact quintic on the 4 m of section 3.3.3; with sign
  the generator's jerk jumps by +-alpha every step and, through T', the total variation of the
  roll and pitch torques over that flight grows 70 times), 0.5 rad/s in the attitude law (with
  sign, alpha_psi J_z alone swings the rotors by about 20 % of their hover thrust and the
  vehicle settles 3 cm above its set-point). Set both to 0 for the printed sign laws.
"""
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, euler_from_quaternion, quaternion_from_euler
from qt_common.conventions import euler_rates, rotation_matrix
from qt_control.hyperbolic import DesiredAttitude, torque_for_euler_acceleration
from qt_control.law import ControlOutput
from qt_control.linear_feedback import wrap_angle


def _sign(value):
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def switching(value, smoothing):
    """sign(value), or tanh(value / smoothing) when ``smoothing`` > 0 (the flight variant)."""
    return math.tanh(value / smoothing) if smoothing > 0.0 else _sign(value)


def quintic_mu(rho0, t_bar, t):
    """(mu, mu', mu'', mu''') of (3.101) at ``t`` [s], c0 = -rho0/t_bar^3, c1 = 3 c0/t_bar,
    c2 = 6 c0/t_bar^2; all zero for t >= t_bar."""
    if t >= t_bar:
        return 0.0, 0.0, 0.0, 0.0
    c0 = -rho0 / t_bar ** 3
    c1, c2 = 3.0 * c0 / t_bar, 6.0 * c0 / t_bar ** 2
    d = t - t_bar
    poly, dpoly = c0 + c1 * t + c2 * t * t, c1 + 2.0 * c2 * t
    return (d ** 3 * poly,
            d ** 3 * dpoly + 3.0 * d * d * poly,
            2.0 * c2 * d ** 3 + 6.0 * d * d * dpoly + 6.0 * d * poly,
            18.0 * c2 * d * d + 18.0 * d * dpoly + 6.0 * poly)


def sliding_jerk_3_103(sigma, dsigma, ddsigma, alpha, smoothing=0.0):
    """x_c''' of (3.103) [m/s^3] for Sigma, Sigma', Sigma'' (nested 3-sliding law)."""
    inner = dsigma + abs(sigma) ** (2.0 / 3.0) * _sign(sigma)
    weight = 2.0 * (abs(dsigma) ** 3 + sigma * sigma) ** (1.0 / 6.0)
    return -alpha * switching(ddsigma + weight * _sign(inner), smoothing)


class FiniteTimeTrajectory:
    """x_c(t), y_c(t) of (3.101)-(3.107) from ``start`` toward ``target`` in ``t_bar`` [s].

    ``start`` and ``target`` are (x, y) [m]. Per axis alpha = max(``alpha``, ``alpha_factor``
    * sup |mu'''|) [m/s^3] with ``alpha_factor`` > 1; ``smoothing`` > 0 uses tanh in (3.103).
    """

    def __init__(self, start, target, t_bar, alpha=10.0, alpha_factor=2.0, smoothing=0.0,
                 start_velocity=(0.0, 0.0), start_acceleration=(0.0, 0.0)):
        if not (math.isfinite(t_bar) and t_bar > 0):
            raise ValueError(f't_bar = {t_bar} must be > 0 [s]')
        if not (math.isfinite(alpha_factor) and alpha_factor > 1.0):
            raise ValueError(f'alpha_factor = {alpha_factor} must be > 1 (alpha > sup|mu"\'|)')
        self.t_bar = float(t_bar)
        self.target = tuple(float(v) for v in target)
        self.smoothing = float(smoothing)
        self.time = 0.0
        self.axes = [[float(p), float(v), float(a)]
                     for p, v, a in zip(start, start_velocity, start_acceleration)]
        self.rho0 = [p - x for p, x in zip(start, self.target)]
        self.sup_jerk = [60.0 * abs(r) / self.t_bar ** 3 for r in self.rho0]
        if not (math.isfinite(alpha) and alpha >= 0):
            raise ValueError(f'alpha = {alpha} must be finite and >= 0 [m/s^3]')
        self.alpha = [max(alpha, alpha_factor * s) for s in self.sup_jerk]
        self.jerk = [0.0, 0.0]  # alpha = 0 at t = 0 (3.105)

    def sample(self):
        """((x_c, y_c), velocity, acceleration, jerk) now."""
        return (tuple(a[0] for a in self.axes), tuple(a[1] for a in self.axes),
                tuple(a[2] for a in self.axes), tuple(self.jerk))

    def step(self, dt):
        """Advance by ``dt`` [s] holding the jerk of (3.103), then compute the next jerk."""
        if not dt > 0.0:
            return
        for axis, jerk in zip(self.axes, self.jerk):
            p, v, a = axis
            axis[0] = p + dt * (v + dt * (a / 2.0 + dt * jerk / 6.0))
            axis[1] = v + dt * (a + dt * jerk / 2.0)
            axis[2] = a + dt * jerk
        self.time += dt
        for i, axis in enumerate(self.axes):
            mu, dmu, ddmu, _ = quintic_mu(self.rho0[i], self.t_bar, self.time)
            self.jerk[i] = sliding_jerk_3_103(axis[0] - self.target[i] - mu, axis[1] - dmu,
                                              axis[2] - ddmu, self.alpha[i], self.smoothing)


def chi_3_115(t, amplitude, t_star):
    """(chi, chi', chi'') of (3.115)-(3.118) [rad, rad/s, rad/s^2]: mu(t) = c (exp(-sin^3(pi t
    / t*)) - 1) for 0 < t < t*, else 0."""
    if not 0.0 < t < t_star:
        return 0.0, 0.0, 0.0
    w = math.pi / t_star
    s, c = math.sin(w * t), math.cos(w * t)
    e = math.exp(-s ** 3)
    ds = -3.0 * s * s * c * w                                 # d/dt (-sin^3)
    dds = -3.0 * w * w * (2.0 * s * c * c - s ** 3)           # d^2/dt^2 (-sin^3)
    return amplitude * (e - 1.0), amplitude * e * ds, amplitude * e * (dds + ds * ds)


def _triple(name, values, positive=True):
    if len(values) != 3 or not all(math.isfinite(v) and (v > 0 if positive else v >= 0)
                                   for v in values):
        raise ValueError(f'finite_time {name} = {values} must be three finite numbers '
                         f'{"> 0" if positive else ">= 0"}')


@dataclass(frozen=True)
class FiniteTimeGains:
    """Gains of (3.101)-(3.122); see the module docstring for sources and changes."""

    convergence_time: float = 5.0                 # [s] t_bar
    trajectory_alpha: float = 10.0                # [m/s^3] floor of alpha in (3.103)
    trajectory_alpha_factor: float = 2.0          # [1] alpha >= factor * sup|mu'''| (> 1)
    trajectory_smoothing: float = 0.5             # tanh width in (3.103) (its argument's units)
    position_kp: tuple = (4.0, 4.0, 4.0)          # [1/s^2] Kp_x, Kp_y, Kp_z of r1, r2, r3
    position_kd: tuple = (3.0, 3.0, 3.2)          # [1/s] Kd
    attitude_kp: tuple = (100.0, 50.0, 100.0)     # [1/s^2] phi, theta, psi (Table 3.6 kp)
    attitude_kd: tuple = (14.0, 10.0, 14.0)       # [1/s] (Table 3.6 kd: 4, 2.5, 4)
    attitude_alpha: tuple = (3.0, 3.0, 3.0)       # [rad/s^2] alpha of (3.120)-(3.122)
    sign_smoothing: float = 0.5                   # [rad/s] tanh width in (3.120); 0: sign
    chi_amplitude: float = 0.0002                 # [rad] c of (3.116)
    chi_time: float = 2.5                         # [s] t* of (3.115), < t_bar
    internal_trajectory: bool = True              # generate x_c toward reference.position
    retarget_distance: float = 0.1                # [m] target move that restarts x_c
    min_vertical_acceleration: float = 2.0        # [m/s^2] safety floor of T_z (added)

    def check(self):
        if not (math.isfinite(self.convergence_time) and self.convergence_time > 0):
            raise ValueError(f'convergence_time = {self.convergence_time} must be > 0 [s]')
        if not (math.isfinite(self.trajectory_alpha_factor) and self.trajectory_alpha_factor > 1):
            raise ValueError(f'trajectory_alpha_factor = {self.trajectory_alpha_factor} must '
                             f'be > 1: alpha must exceed sup|mu\'\'\'| (ERRATA (3.101)-(3.107))')
        for name in ('position_kp', 'position_kd', 'attitude_kp', 'attitude_kd'):
            _triple(name, getattr(self, name))
        _triple('attitude_alpha', self.attitude_alpha, positive=False)
        for name in ('trajectory_alpha', 'trajectory_smoothing', 'sign_smoothing',
                     'chi_amplitude', 'retarget_distance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'finite_time {name} = {value} must be finite and >= 0')
        if not (math.isfinite(self.chi_time) and 0 < self.chi_time < self.convergence_time):
            raise ValueError(f'chi_time t* = {self.chi_time} must be in (0, t_bar) [s]')
        if not (math.isfinite(self.min_vertical_acceleration)
                and 0 < self.min_vertical_acceleration < GRAVITY):
            raise ValueError('min_vertical_acceleration must be in (0, g) [m/s^2]')


def _atan2_derivatives(n, dn, ddn, d, dd, ddd):
    """atan2(n, d) and its first two time derivatives."""
    s = n * n + d * d
    num = dn * d - n * dd
    ds = 2.0 * (n * dn + d * dd)
    return math.atan2(n, d), num / s, ((ddn * d - n * ddd) * s - num * ds) / (s * s)


class FiniteTimeSlidingMode:
    """The finite-time law of section 3.3: generator (3.101)-(3.107) and SMC (3.108)-(3.122).

    ``reference.position`` is the target xi_T (internal_trajectory, the default) or, with
    internal_trajectory False, the trajectory xi_c itself (with its velocity and acceleration).
    The generator starts at the first update from the vehicle's position and restarts when the
    target moves by more than retarget_distance. Time comes from ``state.stamp``.
    """

    name = 'finite_time'

    def __init__(self, vehicle, gains=FiniteTimeGains()):
        gains.check()
        self.mass = vehicle.mass
        self.inertia = tuple(vehicle.inertia)
        self.gains = gains
        self.reset()

    def reset(self):
        """Forget the trajectory: the next update starts a new one from the vehicle."""
        self.trajectory = None
        self.initial_velocity = (0.0, 0.0)  # [m/s] the generator's start, x and y
        self.start_stamp = None
        self.last_stamp = None
        self.desired = None  # DesiredAttitude of the last update

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): the generator starts anew at
        the vehicle's position and horizontal velocity."""
        self.reset()
        self.initial_velocity = tuple(state.velocity[:2])

    def _trajectory_reference(self, state, target):
        """(position, velocity, acceleration, jerk) of xi_c, world frame, z_c = z_T."""
        gains = self.gains
        traj = self.trajectory
        if traj is None or math.dist(traj.target, target[:2]) > gains.retarget_distance:
            if traj is None:
                start, velocity = state.position[:2], self.initial_velocity
                acceleration = (0.0, 0.0)
            else:
                start, velocity, acceleration, _ = traj.sample()
            self.trajectory = traj = FiniteTimeTrajectory(
                start, target[:2], gains.convergence_time, gains.trajectory_alpha,
                gains.trajectory_alpha_factor, gains.trajectory_smoothing, velocity, acceleration)
            self.start_stamp = state.stamp
        elif state.stamp > self.last_stamp:
            traj.step((state.stamp - self.last_stamp) * 1e-9)
        (x, y), (vx, vy), (ax, ay), (jx, jy) = traj.sample()
        return (x, y, target[2]), (vx, vy, 0.0), (ax, ay, 0.0), (jx, jy, 0.0)

    def update(self, state, reference):
        """u1 [N], tau [N m] and the desired attitude for ``state`` and ``reference``."""
        gains = self.gains
        m = self.mass
        if gains.internal_trajectory:
            pos_c, vel_c, acc_c, jerk_c = self._trajectory_reference(state, reference.position)
        else:
            pos_c, vel_c, acc_c = reference.position, reference.velocity, reference.acceleration
            jerk_c = (0.0, 0.0, 0.0)
            if self.start_stamp is None:
                self.start_stamp = state.stamp
        self.last_stamp = state.stamp
        t = (state.stamp - self.start_stamp) * 1e-9
        yaw_c = reference.yaw
        c, s = math.cos(yaw_c), math.sin(yaw_c)

        def heading(v):  # Rz(psi_c)^T v
            return (c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])

        e1 = heading([p - r for p, r in zip(state.position, pos_c)])
        e2 = heading([v - r for v, r in zip(state.velocity, vel_c)])
        delta = heading(acc_c)
        jerk = heading(jerk_c)
        kp, kd = gains.position_kp, gains.position_kd
        tx = delta[0] - kp[0] * e1[0] - kd[0] * e2[0]
        ty = delta[1] - kp[1] * e1[1] - kd[1] * e2[1]
        tz = max(GRAVITY + delta[2] - kp[2] * e1[2] - kd[2] * e2[2],
                 gains.min_vertical_acceleration)
        theta_c = math.atan2(tx, tz)
        ct, st = math.cos(theta_c), math.sin(theta_c)
        phi_c = math.atan2(-ty * ct, tz)
        cp = math.cos(phi_c)
        thrust = m * tz / (ct * cp)                                           # (3.109)
        # e2' from the model xi'' = u1 R e3 / m - g e3, T' (3.113 re-derived).
        r = rotation_matrix(state.quaternion)
        p, q, _ = state.angular_velocity
        f = thrust / m
        acc = heading((f * r[0][2], f * r[1][2], f * r[2][2] - GRAVITY))
        de2 = [acc[i] - delta[i] for i in range(3)]
        dtx = jerk[0] - kp[0] * e2[0] - kd[0] * de2[0]
        dty = jerk[1] - kp[1] * e2[1] - kd[1] * de2[1]
        dtz = jerk[2] - kp[2] * e2[2] - kd[2] * de2[2]
        # First derivatives of theta_c and phi_c, then u1' and the model jerk for T''.
        dtheta = (dtx * tz - tx * dtz) / (tx * tx + tz * tz)
        n, dn = -ty * ct, -dty * ct + ty * st * dtheta
        dphi = (dn * tz - n * dtz) / (n * n + tz * tz)
        df = (dtz + tz * (st / ct * dtheta + math.tan(phi_c) * dphi)) / (ct * cp)
        jerk_w = [df * r[i][2] + f * (q * r[i][0] - p * r[i][1]) for i in range(3)]
        dde2 = [v - j for v, j in zip(heading(jerk_w), jerk)]                # snap_c = 0
        ddtx = -kp[0] * de2[0] - kd[0] * dde2[0]
        ddty = -kp[1] * de2[1] - kd[1] * dde2[1]
        ddtz = -kp[2] * de2[2] - kd[2] * dde2[2]
        _, _, atheta = _atan2_derivatives(tx, dtx, ddtx, tz, dtz, ddtz)
        ddn = -ddty * ct + 2.0 * dty * st * dtheta + ty * (ct * dtheta * dtheta + st * atheta)
        _, _, aphi = _atan2_derivatives(n, dn, ddn, tz, dtz, ddtz)
        self.desired = DesiredAttitude((tx, ty, tz), phi_c, theta_c, yaw_c, dphi, dtheta)
        # Sliding-mode attitude (3.119)-(3.122), sign of (3.120) corrected.
        chi, dchi, ddchi = chi_3_115(t, gains.chi_amplitude, gains.chi_time)
        angles = euler_from_quaternion(state.quaternion)
        rates = euler_rates(angles, state.angular_velocity)
        errors = (angles[0] - phi_c, angles[1] - theta_c, wrap_angle(angles[2] - yaw_c))
        error_rates = (rates[0] - dphi, rates[1] - dtheta, rates[2])
        desired_acc = (aphi, atheta, 0.0)
        acceleration = []
        for j in range(3):
            sliding = errors[j] - chi
            dsliding = error_rates[j] - dchi
            surface = dsliding + math.sqrt(abs(sliding)) * _sign(sliding)
            acceleration.append(desired_acc[j] + ddchi - gains.attitude_kp[j] * sliding
                                - gains.attitude_kd[j] * dsliding
                                - gains.attitude_alpha[j]
                                * switching(surface, gains.sign_smoothing))
        tau = torque_for_euler_acceleration(angles, rates, state.angular_velocity,
                                            acceleration, self.inertia)
        return ControlOutput(thrust, tau, quaternion_from_euler(phi_c, theta_c, yaw_c))
