"""Linear MPC trajectory replanner of thesis section 4.1, (4.1)-(4.20), as corrected in ERRATA.

The controlled model (4.1) is the thesis's: the closed loop of the vehicle and its controller
linearized at hover, A(K, g), B(K, I), so that the MPC plans the *references* the controller
is given and foresees how the controller will follow them (Fig. 4.1). With qt_control's
``linear_feedback`` gains, per horizontal axis (a = g tilt is the horizontal acceleration: x'' =
g theta, y'' = -g phi at hover)

    xi'' = a,   a'' = ka (a_r - a) - da a',   a_r = kp (xi_r - xi) + kd (xi_r' - xi'),

and for z: z'' = kp_z (z_r - z) + kd_z (z_r' - z'). The state is x = [xi (3), xi' (3), a_x, a_y,
a_x', a_y'] (the thesis's 12 states less yaw, which the references do not move, with the tilt
expressed as acceleration); C selects P = [xi, xi'] (ERRATA). The model is discretized exactly
(zero-order hold over the sample time dt). ``gains_attitude=None`` leaves the attitude loop out
(state P alone); flown on the real cascade, that reduced model's plans are unstable with Table
4.1's weights (``tests/test_mpc.py``), so the attitude loop is in by default.

The input is the controller's reference P_r = [xi_r, xi_r']. Its two halves enter the closed
loop only through kp xi_r + kd xi_r': left both free, as the thesis's six-input P_r is, the
direction (kd, -kp) of every axis does nothing to the output, Theta loses half its rank, only R
makes H invertible, and because only increments are weighted the velocity reference drifts
without bound whenever the vehicle must keep moving (the tests show both). So, as the thesis's
own sentence "using the x, y, z position as the control trajectory input" has it, the MPC
optimizes the position reference xi_r, and the velocity reference is the desired path's
velocity, a known feed-forward over the horizon (the term Gamma V below).

Prediction over the window H_w <= i <= H_p (steps), H_u moves (inputs held afterwards):

    P(k) = Psi x(k) + Upsilon xi_r(k-1) + Theta dU(k) + Gamma V(k)        (4.3), ERRATA
    eps(k) = P_d(k) - Psi x(k) - Upsilon xi_r(k-1) - Gamma V(k)           (4.4)
    J = ||Theta dU - eps||_Q^2 + ||dU||_R^2                                (4.5)
    dU_opt = H^-1 Theta^T Q eps,  H = Theta^T Q Theta + R                  (4.10), (4.19)

solved as the least-squares problem [S_Q Theta; S_R] dU = [S_Q eps; 0] (4.18)/(4.20) by a QR
factorization done once (the gain is constant; only eps changes, (4.20)). Receding horizon:
the first move is applied, xi_r(k) = xi_r(k-1) + dU(k|k), and kept for the next step.

The desired trajectory P_d is the thesis's straight line from the current position to the goal
at a given speed, discretized over the horizon; toward a moving target, the line runs to the
target's constant-velocity prediction and follows it once it is caught. A path (section 4.1.1's
helix; anything with ``at(t)`` giving position and velocity, such as qt_planner.paths) is
followed the same way, with the path itself, sampled at the horizon's times, as the prediction:
where the vehicle is on the path, P_d is the path; knocked off it, P_d is the line back to it at
``speed`` (which must exceed the path's speed for the line to catch up).

Beyond the thesis (its future work): a constrained variant with bounds on the predicted
velocity, on the acceleration (the model's at the sample times and the tilt the controller
commands) and a box geofence (4.40) on the predicted positions (and on the position
references), solved as a QP with qpsolvers/piqp. If a step's QP is infeasible (a receding
horizon does not guarantee the next problem is), the state bounds are relaxed by the least
amount that makes it feasible and the plan is flagged ``feasible=False``.

Presets: :data:`TABLE_4_1` (the default) and :data:`FLIGHT` (R raised for the real vehicle).

No ROS import: the ``replanner`` node wraps :class:`MpcPlanner`.
"""
from collections import namedtuple
from dataclasses import dataclass
import math
import numbers
import time

import numpy as np
from scipy.linalg import expm, solve_triangular

from qt_common.conventions import GRAVITY, rotation_matrix

AXES = 3
OUTPUTS = 2 * AXES  # P = [x, y, z, vx, vy, vz]

Setpoint = namedtuple('Setpoint', [
    'time',          # [s]
    'position',      # [m] (x, y, z) position reference for the controller
    'velocity',      # [m/s] velocity reference
    'acceleration',  # [m/s^2] the modelled vehicle's acceleration now (see Plan)
])

Target = namedtuple('Target', [
    'position',  # [m] (x, y, z) now
    'velocity',  # [m/s] (vx, vy, vz), assumed constant over the horizon
])


@dataclass(frozen=True)
class Plan:
    """One replanning step: the references over the horizon and the predicted trajectory.

    Row j of ``positions`` and ``velocities`` is the reference for the interval [times[j],
    times[j] + dt), j = 0 .. H_p - 1 (moves after H_u - 1 are held). Row j of
    ``accelerations`` is the modelled vehicle's acceleration at times[j] (x, y: g tilt, a state
    of the model; z: what the altitude loop commands): the model's controller takes no
    acceleration feed-forward, so a law that adds one is not the modelled loop.
    ``commanded_accelerations`` is what the controller asks for on each interval at its start,
    kp (xi_r - xi) + kd (xi_r' - xi') (x, y: g times the tilt it commands). Row i of the
    ``predicted_*`` arrays is the modelled vehicle at ``predicted_times[i]`` = t + (i + 1) dt;
    ``desired_*`` is P_d, the line (or the target chase), at the same times.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    commanded_accelerations: np.ndarray
    predicted_times: np.ndarray
    predicted_positions: np.ndarray
    predicted_velocities: np.ndarray
    desired_positions: np.ndarray
    desired_velocities: np.ndarray
    goal: tuple        # [m] the goal, the target position (with offset) or the path's point now
    constrained: bool  # solved as the constrained QP
    feasible: bool     # False: the QP was infeasible and its state bounds were softened
    solve_time: float  # [s] wall time of the solve (QR product or QP)

    @property
    def setpoint(self):
        """The first reference, the one to apply now."""
        return Setpoint(float(self.times[0]), tuple(float(v) for v in self.positions[0]),
                        tuple(float(v) for v in self.velocities[0]),
                        tuple(float(v) for v in self.accelerations[0]))


def _bound(name, value):
    """A per-axis bound (3 positive floats) from a number or 3 numbers; None stays None."""
    if value is None:
        return None
    try:
        values = np.broadcast_to(np.asarray(value, dtype=float), (AXES,))
    except ValueError:
        values = None
    if values is None or not np.all(np.isfinite(values)) or not np.all(values > 0):
        raise ValueError(f'{name} must be a positive finite number or 3 of them, got {value!r}')
    return tuple(float(v) for v in values)


def _gain_pair(name, value):
    try:
        kp, kd = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f'MPC model {name} must be (kp, kd), got {value!r}') from None
    if not (math.isfinite(kp) and math.isfinite(kd) and kp > 0 and kd > 0):
        raise ValueError(f'MPC model {name} = ({kp}, {kd}) must be finite and > 0')
    return (kp, kd)


@dataclass(frozen=True)
class MpcParams:
    """Horizons, weights, the controlled model and the bounds. Defaults: Table 4.1.

    Table 4.1 gives Q = 0.1, R = 0.0002, H_p = 10, H_u = 3 (taken as Q = 0.1 I on P = [xi, xi']
    at every step of the window, R = 0.0002 I on every move); it gives neither H_w (1 here, the
    whole horizon) nor the sample time (0.1 s here: a 1 s look-ahead). Its controller gains
    (kp = 0.23, kd = 0.13) act on Fl-AIR's normalized inputs; the model uses the SI gains of
    our controller instead (qt_control linear_feedback defaults: xy (2.25, 2.4), z (4.0, 3.2),
    roll_pitch (64, 12)); pass the controller's own gains when they differ.
    """

    dt: float = 0.1                  # [s] sample time = replanning period
    hp: int = 10                     # H_p prediction horizon [steps]
    hu: int = 3                      # H_u control horizon [steps]
    hw: int = 1                      # H_w first step of the window that is weighted
    q_position: float = 0.1          # Q on the position error [1/m^2]
    q_velocity: float = 0.1          # Q on the velocity error [s^2/m^2]
    r: float = 0.0002                # R on the position-reference moves [1/m^2]
    gains_xy: tuple = (2.25, 2.4)    # (kp [1/s^2], kd [1/s]) of the modelled controller, x and y
    gains_z: tuple = (4.0, 3.2)      # (kp, kd) for z
    gains_attitude: object = (64.0, 12.0)  # (ka, da) roll/pitch loop; None: leave it out
    speed: float = 1.0               # [m/s] speed of the straight-line reference
    constrained: bool = False        # solve the QP with the bounds below
    max_velocity: object = None      # [m/s] |predicted velocity| per axis (number or 3)
    max_acceleration: object = None  # [m/s^2] per axis, on |acceleration| and |commanded|
    geofence: object = None          # ((x1, y1, z1), (x2, y2, z2)) box (4.40) [m]
    target_offset: tuple = (0.0, 0.0, 0.0)  # [m] added to a target's position (e.g. height)

    def __post_init__(self):
        for name in ('dt', 'q_position', 'q_velocity', 'r', 'speed'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f'MPC parameter {name} must be a finite number, got {value!r}')
        if not (self.dt > 0 and self.r > 0 and self.speed > 0):
            raise ValueError(f'MPC parameters dt, r and speed must be > 0 (R > 0 makes the '
                             f'Hessian (4.11) positive definite), got dt={self.dt}, r={self.r}, '
                             f'speed={self.speed}')
        if self.q_position < 0 or self.q_velocity < 0 or self.q_position + self.q_velocity == 0:
            raise ValueError('MPC weights q_position, q_velocity must be >= 0 and not both 0')
        for name in ('hp', 'hu', 'hw'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f'MPC horizon {name} must be an integer >= 1, got {value!r}')
            object.__setattr__(self, name, int(value))
        if not self.hu <= self.hp or not self.hw <= self.hp:
            raise ValueError(f'MPC horizons need H_u <= H_p and H_w <= H_p, got '
                             f'H_p={self.hp}, H_u={self.hu}, H_w={self.hw}')
        for name in ('gains_xy', 'gains_z'):
            object.__setattr__(self, name, _gain_pair(name, getattr(self, name)))
        if self.gains_attitude is not None:
            object.__setattr__(self, 'gains_attitude',
                               _gain_pair('gains_attitude', self.gains_attitude))
        object.__setattr__(self, 'max_velocity', _bound('max_velocity', self.max_velocity))
        object.__setattr__(self, 'max_acceleration',
                           _bound('max_acceleration', self.max_acceleration))
        if self.geofence is not None:
            try:
                fence = np.asarray(self.geofence, dtype=float)
            except (TypeError, ValueError):
                fence = np.zeros(0)
            if fence.shape != (2, AXES) or not np.all(np.isfinite(fence)) \
                    or not np.all(fence[0] < fence[1]):
                raise ValueError(f'geofence must be ((x1, y1, z1), (x2, y2, z2)) with finite '
                                 f'x1 < x2, y1 < y2, z1 < z2, got {self.geofence!r}')
            object.__setattr__(self, 'geofence',
                               (tuple(float(v) for v in fence[0]),
                                tuple(float(v) for v in fence[1])))
        offset = np.asarray(self.target_offset, dtype=float)
        if offset.shape != (AXES,) or not np.all(np.isfinite(offset)):
            raise ValueError(f'target_offset must be 3 finite numbers, got {self.target_offset!r}')
        object.__setattr__(self, 'target_offset', tuple(float(v) for v in offset))
        if self.constrained and self.max_velocity is None and self.max_acceleration is None \
                and self.geofence is None:
            raise ValueError('a constrained MPC needs max_velocity, max_acceleration or geofence')


TABLE_4_1 = MpcParams()  # the thesis's preset (Table 4.1), completed as documented above
# Table 4.1 with R raised 100x, for flying: Table 4.1's R (in Fl-AIR's normalized units) makes
# the plans ask for more tilt than the AR.Drone has (it flips in qt_sim with linear_feedback);
# with R = 0.02 it reaches a step goal without overshoot and follows a 1 m/s target within
# 0.15 m (tests/test_mpc.py flies it). The constrained variant with an acceleration bound also
# tames Table 4.1's weights.
FLIGHT = MpcParams(r=0.02)
PRESETS = {'table_4_1': TABLE_4_1, 'flight': FLIGHT}


# -- the controlled model and its prediction matrices ----------------------------------------

def closed_loop_model(dt, gains_xy=(2.25, 2.4), gains_z=(4.0, 3.2), gains_attitude=(64.0, 12.0)):
    """(A, B, C) of (4.1): x(k+1) = A x(k) + B P_r(k), P = C x, exact zero-order hold over dt.

    P_r = [x_r, y_r, z_r, vx_r, vy_r, vz_r]. With ``gains_attitude`` = (ka, da), x = [x, y, z,
    vx, vy, vz, ax, ay, ax', ay'] (10 states); with None, x = P (6 states, the attitude loop
    taken as instantaneous: xi'' = kp (xi_r - xi) + kd (xi_r' - xi') on every axis).
    """
    kp = np.array([gains_xy[0], gains_xy[0], gains_z[0]], dtype=float)
    kd = np.array([gains_xy[1], gains_xy[1], gains_z[1]], dtype=float)
    n = OUTPUTS if gains_attitude is None else OUTPUTS + 4
    a = np.zeros((n, n))
    b = np.zeros((n, OUTPUTS))
    a[:AXES, AXES:OUTPUTS] = np.eye(AXES)
    if gains_attitude is None:
        horizontal = range(AXES)
    else:
        ka, da = gains_attitude
        horizontal = [2]  # z alone is commanded directly (thrust)
        for i in range(2):
            acc, rate = OUTPUTS + i, OUTPUTS + 2 + i
            a[AXES + i, acc] = 1.0          # v' = a
            a[acc, rate] = 1.0              # a' = a'
            # a'' = ka (kp (xi_r - xi) + kd (v_r - v) - a) - da a'
            a[rate, i], a[rate, AXES + i] = -ka * kp[i], -ka * kd[i]
            a[rate, acc], a[rate, rate] = -ka, -da
            b[rate, i], b[rate, AXES + i] = ka * kp[i], ka * kd[i]
    for i in horizontal:
        a[AXES + i, i], a[AXES + i, AXES + i] = -kp[i], -kd[i]
        b[AXES + i, i], b[AXES + i, AXES + i] = kp[i], kd[i]
    m = np.zeros((n + OUTPUTS, n + OUTPUTS))
    m[:n, :n], m[:n, n:] = a * dt, b * dt
    e = expm(m)
    c = np.zeros((OUTPUTS, n))
    c[:, :OUTPUTS] = np.eye(OUTPUTS)
    return e[:n, :n], e[:n, n:], c


def acceleration_map(gains_xy=(2.25, 2.4), gains_z=(4.0, 3.2), gains_attitude=(64.0, 12.0),
                     commanded=False):
    """(Ca, Da, Dv) with a = Ca x + Da xi_r + Dv xi_r' at an instant: the model's acceleration
    (x, y: the tilt states; z: commanded), or with ``commanded`` what the controller asks for,
    a_r = kp (xi_r - xi) + kd (xi_r' - xi') on every axis (the tilt it commands, times g)."""
    kp = np.array([gains_xy[0], gains_xy[0], gains_z[0]], dtype=float)
    kd = np.array([gains_xy[1], gains_xy[1], gains_z[1]], dtype=float)
    n = OUTPUTS if gains_attitude is None else OUTPUTS + 4
    ca, da, dv = np.zeros((AXES, n)), np.zeros((AXES, AXES)), np.zeros((AXES, AXES))
    by_controller = range(AXES) if gains_attitude is None or commanded else [2]
    for i in by_controller:
        ca[i, i], ca[i, AXES + i] = -kp[i], -kd[i]
        da[i, i], dv[i, i] = kp[i], kd[i]
    if gains_attitude is not None and not commanded:
        ca[0, OUTPUTS], ca[1, OUTPUTS + 1] = 1.0, 1.0
    return ca, da, dv


def prediction_matrices(a, b, c, hp, hu, hw=1):
    """Psi, Upsilon, Theta of (4.3) (with ERRATA's Upsilon u(k-1)) for steps H_w .. H_p.

    For x(k+1) = A x(k) + B u(k), y = C x, u(k+j) = u(k-1) + sum_{m <= min(j, H_u-1)} du(k+m):
    [y(k+H_w); ...; y(k+H_p)] = Psi x(k) + Upsilon u(k-1) + Theta [du(k); ...; du(k+H_u-1)].
    """
    a, b, c = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (a, b, c))
    n, m = b.shape
    p = c.shape[0]
    powers = [np.eye(n)]
    for _ in range(hp):
        powers.append(powers[-1] @ a)
    sums = [np.zeros((n, m))]  # sums[i] = sum_{l < i} A^l B: response to a held unit step
    for i in range(hp):
        sums.append(sums[-1] + powers[i] @ b)
    rows = range(hw, hp + 1)
    psi = np.vstack([c @ powers[i] for i in rows])
    upsilon = np.vstack([c @ sums[i] for i in rows])
    theta = np.zeros((p * len(rows), m * hu))
    for r, i in enumerate(rows):
        for j in range(min(i, hu)):
            theta[r * p:(r + 1) * p, j * m:(j + 1) * m] = c @ sums[i - j]
    return psi, upsilon, theta


def feedforward_matrix(a, b, c, hp, hw=1):
    """Gamma: [y(k+H_w); ...; y(k+H_p)] += Gamma [v(k); ...; v(k+H_p-1)] for a known input v
    that enters through B and is not held (a new value every step)."""
    a, b, c = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (a, b, c))
    n, m = b.shape
    p = c.shape[0]
    impulse = [c @ b]  # impulse[l] = C A^l B
    power = np.eye(n)
    for _ in range(hp):
        power = power @ a
        impulse.append(c @ power @ b)
    rows = range(hw, hp + 1)
    gamma = np.zeros((p * len(rows), m * hp))
    for r, i in enumerate(rows):
        for j in range(i):
            gamma[r * p:(r + 1) * p, j * m:(j + 1) * m] = impulse[i - 1 - j]
    return gamma


def weight_matrices(q_step, r_step, hp, hu, hw=1):
    """Q = diag(Q(H_w) .. Q(H_p)) and R = diag(R(0) .. R(H_u-1)) of (4.2), constant blocks."""
    q_step, r_step = np.atleast_2d(q_step), np.atleast_2d(r_step)
    return np.kron(np.eye(hp - hw + 1), q_step), np.kron(np.eye(hu), r_step)


# -- the unconstrained solution --------------------------------------------------------------

def matrix_square_root(w):
    """S with S^T S = W for a symmetric W >= 0 (exact square roots of a diagonal W)."""
    w = np.asarray(w, dtype=float)
    if not np.any(w - np.diag(np.diag(w))):
        if np.any(np.diag(w) < 0):
            raise ValueError('a weight matrix must be positive semi-definite')
        return np.diag(np.sqrt(np.diag(w)))
    try:
        return np.linalg.cholesky(w).T
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh((w + w.T) / 2)
        if values.min() < -1e-12 * max(1.0, abs(values.max())):
            raise ValueError('a weight matrix must be positive semi-definite') from None
        return (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def stacked_system(theta, q, r):
    """The left-hand side [S_Q Theta; S_R] of (4.18), and S_Q."""
    s_q = matrix_square_root(q)
    return np.vstack([s_q @ theta, matrix_square_root(r)]), s_q


def solve_qr(theta, q, r, eps):
    """dU_opt of (4.18)/(4.20): least squares [S_Q Theta; S_R] dU = [S_Q eps; 0] by QR."""
    lhs, s_q = stacked_system(theta, q, r)
    rhs = np.concatenate([s_q @ np.asarray(eps, dtype=float), np.zeros(lhs.shape[0] - len(s_q))])
    q_factor, r_factor = np.linalg.qr(lhs)  # reduced: lhs has full column rank since R > 0
    return solve_triangular(r_factor, q_factor.T @ rhs)


def solve_normal(theta, q, r, eps):
    """dU_opt of (4.10), 1/2 H^-1 G with G = 2 Theta^T Q eps, H = Theta^T Q Theta + R: the normal
    equations, which square the condition number (for the tests; use :func:`solve_qr`)."""
    h = theta.T @ q @ theta + r
    g = 2.0 * theta.T @ q @ np.asarray(eps, dtype=float)
    return 0.5 * np.linalg.solve(h, g)


def qr_gain(theta, q, r):
    """K with dU_opt = K eps, from one QR factorization of (4.18); K[:m] is (4.19)/(4.20)."""
    lhs, s_q = stacked_system(theta, q, r)
    q_factor, r_factor = np.linalg.qr(lhs)
    return solve_triangular(r_factor, q_factor[:s_q.shape[0]].T @ s_q)


# -- desired trajectories --------------------------------------------------------------------

def chase_reference(position, points, end_velocities, speed, dt):
    """The straight line from ``position`` toward ``points[i]`` (the point to be at, at step
    i + 1), travelled at ``speed``; where a point is within reach the line ends on it with
    ``end_velocities[i]``. Returns (positions, velocities), one row per step 1 .. H_p."""
    position = np.asarray(position, dtype=float)
    points = np.asarray(points, dtype=float)
    offsets = points - position
    distance = np.linalg.norm(offsets, axis=1)
    reach = speed * dt * np.arange(1, len(points) + 1)
    caught = distance <= reach
    scale = np.where(caught, 1.0, reach / np.where(caught, 1.0, distance))
    positions = position + offsets * scale[:, None]
    direction = offsets / np.where(distance > 0, distance, 1.0)[:, None]
    velocities = np.where(caught[:, None], end_velocities, speed * direction)
    return positions, velocities


def line_reference(position, goal, speed, dt, hp):
    """The thesis's reference: the line from ``position`` to ``goal`` at ``speed``, at steps
    1 .. H_p, velocity ``speed`` along it until the goal, zero there."""
    goal = np.broadcast_to(np.asarray(goal, dtype=float), (hp, AXES))
    return chase_reference(position, goal, np.zeros((hp, AXES)), speed, dt)


def target_reference(position, target_position, target_velocity, speed, dt, hp, fence=None):
    """The line toward a target predicted at constant velocity, then the target itself: the
    target at steps 1 .. H_p is p + v i dt (clipped into the geofence ``fence`` if given)."""
    steps = dt * np.arange(1, hp + 1)[:, None]
    points = np.asarray(target_position, float) + steps * np.asarray(target_velocity, float)
    velocities = np.broadcast_to(np.asarray(target_velocity, float), (hp, AXES))
    return predicted_reference(position, points, velocities, speed, dt, fence)


def path_reference(position, path, t, speed, dt, hp, fence=None):
    """The line toward a path sampled at the prediction times t + i dt, i = 1 .. H_p, then the
    path itself: :func:`target_reference` with the path as the target's prediction. ``path``
    has ``at(t)`` returning an object with ``position`` and ``velocity`` (qt_planner.paths)."""
    samples = [path.at(t + dt * i) for i in range(1, hp + 1)]
    points = np.array([s.position for s in samples], dtype=float).reshape(hp, AXES)
    velocities = np.array([s.velocity for s in samples], dtype=float).reshape(hp, AXES)
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(velocities))):
        raise ValueError(f'MPC: the path is not finite over the horizon from t = {t} s')
    return predicted_reference(position, points, velocities, speed, dt, fence)


def predicted_reference(position, points, velocities, speed, dt, fence=None):
    """:func:`chase_reference` toward predicted ``points`` (step 1 .. H_p) with their
    ``velocities``, the points clipped into the geofence ``fence`` if given."""
    points = np.array(points, dtype=float)
    velocities = np.array(velocities, dtype=float)
    if fence is not None:
        lo, hi = np.asarray(fence[0]), np.asarray(fence[1])
        outside = (points < lo) | (points > hi)
        points = np.clip(points, lo, hi)
        velocities[outside] = 0.0  # the prediction waits on the fence
    return chase_reference(position, points, velocities, speed, dt)


# -- the planner -----------------------------------------------------------------------------

def _finite_vector(name, value, length=AXES):
    vector = np.asarray(value, dtype=float).reshape(-1)
    if vector.shape != (length,) or not np.all(np.isfinite(vector)):
        raise ValueError(f'MPC: the vehicle state\'s {name} must be {length} finite numbers, '
                         f'got {value!r}')
    return vector


def tilt_acceleration(quaternion, angular_velocity):
    """(a_xy, a_xy'): the horizontal acceleration g tilt of an attitude holding altitude,
    g (b3_x, b3_y) / b3_z with b3 the body z axis in the world, and its rate from the body
    rates (b3' = q b1 - p b2). At hover, yaw 0: a_x = g theta, a_y = -g phi."""
    rotation = np.array(rotation_matrix(tuple(float(v) for v in quaternion)))
    p, q, _ = (float(v) for v in angular_velocity)
    b1, b2, b3 = rotation[:, 0], rotation[:, 1], rotation[:, 2]
    rate = q * b1 - p * b2
    if not b3[2] > 0.1:
        raise ValueError('MPC: the vehicle is not upright (tilt above 84 degrees)')
    acc = GRAVITY * b3[:2] / b3[2]
    return acc, GRAVITY * (rate[:2] * b3[2] - b3[:2] * rate[2]) / b3[2] ** 2


class MpcPlanner:
    """Receding-horizon replanner: ``plan(t, state, goal)`` or ``plan(t, state, target=...)``.

    Call it once per sample time ``params.dt``; it assumes the first reference of each plan is
    applied until the next call. A goal or target that is not finite or lies outside the
    geofence raises ValueError and changes nothing: ``last_plan`` and the goal stay the last
    valid ones, and ``plan(t, state)`` without a goal keeps replanning toward them.
    """

    # piqp's Ruiz preconditioner stalls on these small dense problems (many near-parallel rows:
    # the same bound at neighbouring steps); without it piqp converges in ~10 iterations
    QP_SETTINGS = dict(solver='piqp', eps_abs=1e-9, eps_rel=1e-9, preconditioner_iter=0)
    QP_TOLERANCE = 1e-7  # [m, m/s, m/s^2] accepted violation of a bound by the QP's solution

    def __init__(self, params=TABLE_4_1):
        self.params = p = params
        self.a, b, self.c = closed_loop_model(p.dt, p.gains_xy, p.gains_z, p.gains_attitude)
        self.n = n = self.a.shape[0]
        b_position, b_velocity = b[:, :AXES], b[:, AXES:]
        # full-state predictions, steps 1 .. H_p (for the plan and the bounds)
        eye = np.eye(n)
        self.psi_x, self.upsilon_x, self.theta_x = prediction_matrices(self.a, b_position, eye,
                                                                       p.hp, p.hu)
        self.gamma_x = feedforward_matrix(self.a, b_velocity, eye, p.hp)
        # the thesis's matrices: P = C x over the window H_w .. H_p
        rows = np.concatenate([i * n + np.arange(OUTPUTS) for i in range(p.hw - 1, p.hp)])
        self.window_rows = rows
        self.psi, self.upsilon = self.psi_x[rows], self.upsilon_x[rows]
        self.theta, self.gamma = self.theta_x[rows], self.gamma_x[rows]
        q_step = np.diag([p.q_position] * AXES + [p.q_velocity] * AXES)
        self.q, self.r = weight_matrices(q_step, p.r * np.eye(AXES), p.hp, p.hu, p.hw)
        self.gain = qr_gain(self.theta, self.q, self.r)         # dU = K eps  (4.20)
        self.hessian = self.theta.T @ self.q @ self.theta + self.r  # H of (4.8), for the QP
        self.theta_q = self.theta.T @ self.q
        # xi_r(k+j) = xi_r(k-1) + M_j dU, j = 0 .. H_p - 1 (held after H_u - 1)
        self.moves = np.kron(np.tril(np.ones((p.hp, p.hu))), np.eye(AXES))
        self._build_bound_maps()
        self.reference = None           # xi_r(k-1), the last applied position reference
        self.velocity_reference = None  # xi_r'(k-1)
        self.goal = None                # ('goal', point), ('target', Target) or ('path', path)
        self.last_plan = None
        self._predicted_next = None     # the last plan's state at t + dt

    def _build_bound_maps(self):
        """Linear maps of dU for the predicted velocities, accelerations and positions, and the
        constant left-hand side G of the constrained variant's G dU <= h."""
        p, n = self.params, self.n
        self.pos_rows = np.concatenate([i * n + np.arange(AXES) for i in range(p.hp)])
        self.vel_rows = self.pos_rows + AXES
        eye = np.eye(p.hp)
        # the state at the start of interval j: x(k) for j = 0, prediction j - 1 after
        shifted = np.vstack([np.zeros((n, self.theta_x.shape[1])), self.theta_x[:-n]])

        def stacked(commanded):
            ca, da, dv = acceleration_map(p.gains_xy, p.gains_z, p.gains_attitude, commanded)
            maps = (np.kron(eye, ca), np.kron(eye, da), np.kron(eye, dv))
            return maps + (maps[0] @ shifted + maps[1] @ self.moves,)

        self.acc_maps = [stacked(False)]  # the plan's accelerations
        if p.gains_attitude is not None:
            self.acc_maps.append(stacked(True))  # and the tilt the controller commands
        blocks, groups = [], []
        if p.max_velocity is not None:
            blocks.append(self.theta_x[self.vel_rows])
            groups.append(('velocity', np.tile(p.max_velocity, p.hp), None, True))
        if p.max_acceleration is not None:
            limit = np.tile(p.max_acceleration, p.hp)
            for index, maps in enumerate(self.acc_maps):
                # rows the moves cannot change (x, y now: the current tilt) are left out, and
                # z of the commanded map (the same rows as the model's)
                keep = np.any(maps[3] != 0.0, axis=1)
                if index:
                    keep &= np.arange(len(keep)) % AXES != 2
                movable = np.flatnonzero(keep)
                blocks.append(maps[3][movable])
                groups.append((('acceleration', index, movable), limit[movable], None, True))
        if p.geofence is not None:
            blocks.append(self.theta_x[self.pos_rows])
            groups.append(('geofence', np.tile(p.geofence[1], p.hp),
                           np.tile(p.geofence[0], p.hp), True))
            blocks.append(self.moves[:AXES * p.hu])
            groups.append(('reference geofence', np.tile(p.geofence[1], p.hu),
                           np.tile(p.geofence[0], p.hu), False))
        self.bound_groups = groups
        if blocks:
            self.bound_matrix = np.vstack([m for block in blocks for m in (block, -block)])
            self.soft_rows = np.concatenate([np.full(2 * len(g[1]), g[3]) for g in groups])
        else:
            self.bound_matrix = np.zeros((0, AXES * p.hu))
            self.soft_rows = np.zeros(0, dtype=bool)

    def reset(self):
        """Forget the last reference, goal and plan."""
        self.reference = self.velocity_reference = self.goal = self.last_plan = None
        self._predicted_next = None

    # -- inputs --------------------------------------------------------------------------

    def _inside(self, point):
        fence = self.params.geofence
        return fence is None or bool(np.all(point >= fence[0]) and np.all(point <= fence[1]))

    def _check_goal(self, goal):
        try:
            point = np.asarray(goal, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            point = np.zeros(0)
        if point.shape != (AXES,) or not np.all(np.isfinite(point)):
            raise ValueError(f'MPC: goal {goal!r} rejected: it must be 3 finite numbers '
                             f'(x, y, z) [m]; keeping the last valid plan')
        if not self._inside(point):
            raise ValueError(f'MPC: goal {tuple(float(v) for v in point)} rejected: outside '
                             f'the geofence {self.params.geofence}; keeping the last valid plan')
        return ('goal', point)

    def _check_target(self, target):
        try:
            position, velocity = target
            position = np.asarray(position, dtype=float).reshape(-1)
            velocity = np.asarray(velocity, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            position = velocity = np.zeros(0)
        if position.shape != (AXES,) or velocity.shape != (AXES,) \
                or not np.all(np.isfinite(position)) or not np.all(np.isfinite(velocity)):
            raise ValueError(f'MPC: target {target!r} rejected: its position and velocity must '
                             f'be 3 finite numbers each; keeping the last valid plan')
        aim = position + np.asarray(self.params.target_offset)
        if not self._inside(aim):
            raise ValueError(f'MPC: target {tuple(float(v) for v in aim)} (with offset) '
                             f'rejected: outside the geofence {self.params.geofence}; keeping '
                             f'the last valid plan')
        return ('target', Target(aim, velocity))

    def model_state(self, state):
        """The model's state x from ``state``: a VehicleState-like object (position, velocity,
        quaternion, angular_velocity; the tilt states from the attitude), a (position,
        velocity, acceleration, jerk) tuple (x, y parts of the last two used), or a (position,
        velocity) pair (tilt states from the last plan's prediction, zero at first)."""
        n = self.n
        extra = None
        if hasattr(state, 'position') and hasattr(state, 'velocity'):
            position, velocity = state.position, state.velocity
            if n > OUTPUTS and hasattr(state, 'quaternion') \
                    and hasattr(state, 'angular_velocity'):
                acc, rate = tilt_acceleration(
                    _finite_vector('quaternion', state.quaternion, 4),
                    _finite_vector('angular velocity', state.angular_velocity))
                extra = np.concatenate([acc, rate])
        else:
            try:
                parts = list(state)
            except TypeError:
                parts = []
            if len(parts) not in (2, 4):
                raise ValueError('MPC: the vehicle state must be a VehicleState, (position, '
                                 'velocity) or (position, velocity, acceleration, jerk)')
            position, velocity = parts[:2]
            if len(parts) == 4:
                acc = _finite_vector('acceleration', parts[2])
                jerk = _finite_vector('jerk', parts[3])
                extra = np.concatenate([acc[:2], jerk[:2]])
        x = np.zeros(n)
        x[:AXES] = _finite_vector('position', position)
        x[AXES:OUTPUTS] = _finite_vector('velocity', velocity)
        if n > OUTPUTS:
            if extra is None and self._predicted_next is not None:
                extra = self._predicted_next[OUTPUTS:]
            if extra is not None:
                x[OUTPUTS:] = extra
        return x

    def _check_path(self, t, path):
        try:
            point = np.asarray(path.at(t).position, dtype=float).reshape(-1)
        except (TypeError, ValueError, AttributeError) as error:
            raise ValueError(f'MPC: path {path!r} rejected: at({t}) gives no position '
                             f'({error}); keeping the last valid plan') from None
        if point.shape != (AXES,) or not np.all(np.isfinite(point)):
            raise ValueError(f'MPC: path rejected: its point at t = {t} s must be 3 finite '
                             f'numbers, got {point}; keeping the last valid plan')
        if not self._inside(point):
            raise ValueError(f'MPC: path rejected: its point {tuple(float(v) for v in point)} '
                             f'at t = {t} s is outside the geofence {self.params.geofence}; '
                             f'keeping the last valid plan')
        return ('path', path)

    def _desired(self, t, position, goal):
        p = self.params
        kind, value = goal
        if kind == 'goal':
            return line_reference(position, value, p.speed, p.dt, p.hp)
        if kind == 'path':
            return path_reference(position, value, t, p.speed, p.dt, p.hp, p.geofence)
        return target_reference(position, value.position, value.velocity, p.speed, p.dt, p.hp,
                                p.geofence)

    # -- planning ------------------------------------------------------------------------

    def plan(self, t, state, goal=None, *, target=None):
        """Replan at time ``t`` [s] from ``state`` (see :meth:`model_state`) toward ``goal``
        (x, y, z) or ``target`` (a :class:`Target` or (position, velocity), or a path: an
        object with ``at(t)``, followed as sampled at the horizon's times, no target offset);
        with neither, toward the last valid one. Returns a :class:`Plan` and applies its first
        move."""
        if goal is not None and target is not None:
            raise ValueError('MPC: give a goal or a target, not both')
        if isinstance(t, bool) or not isinstance(t, numbers.Real) or not math.isfinite(t):
            raise ValueError(f'MPC: time {t!r} must be a finite number [s]')
        if goal is not None:
            new_goal = self._check_goal(goal)
        elif target is not None and hasattr(target, 'at'):
            new_goal = self._check_path(t, target)
        elif target is not None:
            new_goal = self._check_target(target)
        elif self.goal is not None:
            new_goal = self._check_path(t, self.goal[1]) if self.goal[0] == 'path' \
                else self.goal
        else:
            raise ValueError('MPC: no goal or target yet')
        x = self.model_state(state)
        position, velocity = x[:AXES], x[AXES:OUTPUTS]
        p = self.params
        fence = p.geofence
        reference = self.reference
        if reference is None:  # first step: the controller was holding where the vehicle is
            reference = position if fence is None else np.clip(position, fence[0], fence[1])
        desired_pos, desired_vel = self._desired(t, position, new_goal)
        # the velocity reference: the path's velocity over each interval, held after H_u - 1
        # like the whole input P_r = [xi_r, xi_r'] (a jump of it later in the horizon would be
        # an acceleration step of kd dv that the held position reference could not offset);
        # constrained, it is clipped to the velocity bound and changes by at most a_max dt a step
        v_ff = desired_vel.copy()
        if p.constrained:
            if p.max_velocity is not None:
                v_ff = np.clip(v_ff, -np.asarray(p.max_velocity), p.max_velocity)
            if p.max_acceleration is not None:
                step = np.asarray(p.max_acceleration) * p.dt
                previous = velocity if self.velocity_reference is None \
                    else self.velocity_reference
                for j in range(p.hu):
                    previous = v_ff[j] = previous + np.clip(v_ff[j] - previous, -step, step)
        v_ff[p.hu:] = v_ff[p.hu - 1]
        v_stack = v_ff.reshape(-1)
        free_x = self.psi_x @ x + self.upsilon_x @ reference + self.gamma_x @ v_stack
        desired = np.hstack([desired_pos, desired_vel])[p.hw - 1:].reshape(-1)
        eps = desired - free_x[self.window_rows]  # (4.4): P_d - Psi x - Upsilon u - Gamma V
        start = time.perf_counter()
        feasible = True
        if p.constrained:
            moves, feasible = self._solve_qp(x, reference, v_stack, free_x, eps)
        else:
            moves = self.gain @ eps
        solve_time = time.perf_counter() - start
        predicted = (free_x + self.theta_x @ moves).reshape(p.hp, self.n)
        ref_stack = np.tile(reference, p.hp) + self.moves @ moves
        starts = np.concatenate([x, predicted[:-1].reshape(-1)])
        acc, commanded = (
            (maps[0] @ starts + maps[1] @ ref_stack + maps[2] @ v_stack).reshape(p.hp, AXES)
            for maps in (self.acc_maps[0], self.acc_maps[-1]))
        references = ref_stack.reshape(p.hp, AXES)
        plan = Plan(
            times=t + p.dt * np.arange(p.hp),
            positions=references, velocities=v_ff, accelerations=acc,
            commanded_accelerations=commanded,
            predicted_times=t + p.dt * np.arange(1, p.hp + 1),
            predicted_positions=predicted[:, :AXES],
            predicted_velocities=predicted[:, AXES:OUTPUTS],
            desired_positions=desired_pos, desired_velocities=desired_vel,
            goal=tuple(float(v) for v in (new_goal[1] if new_goal[0] == 'goal' else
                                          new_goal[1].at(t).position if new_goal[0] == 'path'
                                          else new_goal[1].position)),
            constrained=p.constrained, feasible=feasible, solve_time=solve_time)
        self.reference = references[0].copy()  # receding horizon: P_r(k) = P_r(k-1) + dU(k|k)
        self.velocity_reference = v_ff[0].copy()
        self._predicted_next = predicted[0].copy()
        self.goal = new_goal
        self.last_plan = plan
        return plan

    # -- the constrained QP ----------------------------------------------------------------

    def bound_rows(self, x, reference, v_stack, free_x):
        """(G, h) with G dU <= h for every bound of the constrained variant at this step."""
        p = self.params
        bounds = []
        for name, upper, lower, _ in self.bound_groups:
            if name == 'velocity':
                base = free_x[self.vel_rows]
            elif name[0] == 'acceleration':
                maps, movable = self.acc_maps[name[1]], name[2]
                starts = np.concatenate([x, free_x[:-self.n]])
                base = (maps[0] @ starts + maps[1] @ np.tile(reference, p.hp)
                        + maps[2] @ v_stack)[movable]
            elif name == 'geofence':
                base = free_x[self.pos_rows]
            else:
                base = np.tile(reference, p.hu)
            if lower is None:
                lower = -upper
            bounds.extend([upper - base, base - lower])
        return self.bound_matrix, np.concatenate(bounds)

    def _solve_qp(self, x, reference, v_stack, free_x, eps):
        """min dU^T H dU - 2 dU^T Theta^T Q eps subject to the bounds, by qpsolvers/piqp; if that
        is infeasible, the state bounds are softened (the references' geofence stays hard)."""
        from qpsolvers import solve_qp
        g, h = self.bound_rows(x, reference, v_stack, free_x)
        self.last_bounds = (g, h)  # for inspection (the tests check infeasibility with an LP)
        hessian = 2.0 * self.hessian
        linear = -2.0 * self.theta_q @ eps
        solution = solve_qp(hessian, linear, g, h, **self.QP_SETTINGS)
        if solution is not None and np.all(g @ solution <= h + self.QP_TOLERANCE):
            return solution, True
        # infeasible: first the least violation of the state bounds (one slack s_i >= 0 per
        # row, min sum s + small s^2; the references' geofence stays hard), then the best plan
        # within the bounds relaxed by just that much
        n, rows = len(linear), np.flatnonzero(self.soft_rows)
        m = len(rows)
        small = 1e-6 * hessian
        big_h = np.zeros((n + m, n + m))
        big_h[:n, :n], big_h[n:, n:] = small, 1e-3 * np.eye(m)
        big_q = np.concatenate([np.zeros(n), np.ones(m)])
        relax = np.zeros((len(h), m))
        relax[rows, np.arange(m)] = -1.0
        big_g = np.vstack([np.hstack([g, relax]), np.hstack([np.zeros((m, n)), -np.eye(m)])])
        big_b = np.concatenate([h, np.zeros(m)])
        least = solve_qp(big_h, big_q, big_g, big_b, **self.QP_SETTINGS)
        if least is None:  # cannot happen with the references kept inside the fence
            raise RuntimeError('MPC: no plan keeps the position references in the geofence')
        relaxed = h.copy()
        relaxed[rows] += np.maximum(least[n:], 0.0) + self.QP_TOLERANCE
        solution = solve_qp(hessian, linear, g, relaxed, **self.QP_SETTINGS)
        return (least[:n] if solution is None else solution), False
